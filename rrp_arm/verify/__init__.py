"""Checks of the model: Pinocchio against the report's closed form, rigid-body identities.

- ``checker``: ``rrp-arm check``, the comparison at random and edge states;
- ``identities``: generic identities (energy balance, skew-symmetry, ABA ∘ RNEA) on any model.
"""
