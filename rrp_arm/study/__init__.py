"""Studies: configuration, the one engine, scenarios, sweeps; results as plain data.

- ``schema``, ``config``, ``config_file``: every TOML key once, the validated configuration,
  reading TOML and the commented dump;
- ``setup``: what a run's simulations share (the arm, the plan, the efforts along it);
- ``batch``, ``engine``: every simulation as a spec, run in one batch on the two integrators;
- ``scenarios``, ``run``: every scenario under every controller, and ``summary.json``'s document;
- ``sweep``: the sweeps of ``[sweep]`` and ``sweep/summary.json``'s document;
- ``identify``, ``base_parameters``, ``identify_noise``: identification from recorded motion.
"""
