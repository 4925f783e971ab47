"""Programs: the command line and the live viewer.

- ``cli``: argument parsing and exit codes (the console script is ``rrp_arm.__main__``);
- ``commands``: what each subcommand does;
- ``progress``: progress bars on a terminal;
- ``live``, ``meshcat_server``: the live meshcat viewer and its loopback server.
"""
