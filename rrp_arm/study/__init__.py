"""Studies: the configuration, the batch engine, scenarios, sweeps, identification; plain data."""
