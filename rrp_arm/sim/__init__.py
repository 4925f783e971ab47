"""Integrators in continuous time and in fixed steps on batches, and the linearised open loop."""
