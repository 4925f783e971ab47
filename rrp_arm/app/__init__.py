"""Programs: the command line (``cli``, ``commands``) and the live meshcat viewer."""
