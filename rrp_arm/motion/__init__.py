"""The motion to follow: the straight-line ``plan`` and the ``feedforward`` efforts along it."""
