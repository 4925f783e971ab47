"""The open loop, what the report did: the nominal arm's RNEA along the plan."""

from __future__ import annotations

import numpy as np

from rrp_arm.control.base import Controller
from rrp_arm.control.registry import register


@register
class OpenLoop(Controller):
    """The feed-forward efforts of the nominal arm, whatever the state (the gains are unused)."""

    name = "open-loop"
    feedback = False

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """τ_ff(t) for every column, shape (3, n) (read-only)."""
        return np.broadcast_to(self.nominal.rnea(*ref), q.shape)

    def feedforward(self, t: np.ndarray, refs: np.ndarray) -> np.ndarray:
        """τ_ff at every time t [s], shape (3, m): one RNEA call for them all."""
        return self.nominal.rnea(*np.moveaxis(refs[..., 0], 0, -1))
