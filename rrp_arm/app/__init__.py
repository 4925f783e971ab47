"""Programs: the command line, the live viewer, background work.

- ``entry``: the console script (a Ctrl-C while the libraries load, too);
- ``cli``: argument parsing and exit codes;
- ``commands``: what each subcommand does;
- ``background``: the sweeps in a forked child during ``rrp-arm report``;
- ``progress``: progress bars on a terminal;
- ``live``, ``meshcat_server``: the live meshcat viewer and its loopback server.
"""
