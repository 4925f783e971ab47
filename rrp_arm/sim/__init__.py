"""Integrators: continuous time with solve_ivp, fixed-step RK4 on batches, the linearisation.

- ``result``: a simulated motion and the words for how a run ended;
- ``simulate``: DOP853 (or the report's RK45) under efforts evaluated at every solver time;
- ``fixed_step``: RK4 on a batch with sampled feedback held between samples;
- ``linearise``: Φ(t) of the open loop along the plan.
"""
