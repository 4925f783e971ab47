"""Integrators: ``simulate`` (continuous time), ``fixed_step`` (RK4 on batches), ``linearise``.

``result`` holds a simulated motion and the words for how a run ended.
"""
