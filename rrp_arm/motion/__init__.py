"""The motion to follow: the straight-line plan and the efforts along it.

- ``plan``: A → B with quintic or cubic time scaling, exact joint rates;
- ``feedforward``: the plan's RNEA efforts and the joint-2 reaction, exact or interpolated.
"""
