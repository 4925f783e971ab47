"""Checks of the model: Pinocchio against the report's closed form, and rigid-body identities."""
