"""Programs: the command line and the live viewer.

- ``cli``: argument parsing and exit codes (the console script is ``rrp_arm.__main__``);
- ``commands``: what each subcommand does;
- ``live``, ``meshcat_server``: the live meshcat viewer and its loopback server.
"""
