"""The motion to follow: the straight-line plan and the efforts along it."""
