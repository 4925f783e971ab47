r"""The open loop: the plan's feed-forward efforts :math:`\tau = \tau_{ff}(t)`, what the report did.

:math:`\tau_{ff}(t)` is the nominal model's RNEA at the plan's state at time t, which the
integrator hands in at every time it asks (no interpolation). The report's own method, efforts
sampled on the plan's grid and linearly interpolated, is
:func:`rrp_arm.sim.simulate.interpolated_efforts`.
"""

from __future__ import annotations

import numpy as np

from rrp_arm.control.base import Controller
from rrp_arm.control.registry import register


@register
class OpenLoop(Controller):
    """The feed-forward efforts, whatever the state.

    Args:
        nominal: The nominal arm (the one the efforts are computed for).
        plan: The plan.
        gains: Unused (no feedback).
    """

    name = "open-loop"
    feedback = False

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """τ_ff(t) for every column, shape (3, n) (read-only)."""
        return np.broadcast_to(self.nominal.rnea(*ref), q.shape)
