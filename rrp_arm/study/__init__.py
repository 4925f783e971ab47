"""Studies: configuration, scenarios, sweeps; results as plain data, nothing written.

- ``schema``: every TOML key once (pydantic): type, bounds, unit, meaning;
- ``config``: the validated configuration and its error messages;
- ``config_file``: reading TOML, the commented dump, the README's table;
- ``scenarios``: the shared setup, start states, one scenario under one controller;
- ``run``: every scenario under every controller, and ``summary.json``'s document;
- ``batch``: many (controller, δz, M) columns on the fixed-step engine;
- ``sweep``: the sweeps of ``[sweep]`` and ``sweep/summary.json``'s document.
"""
