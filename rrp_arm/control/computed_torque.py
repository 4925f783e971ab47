"""Computed torque on the nominal model: ë + K_d ė + K_p e = 0 for a perfect model."""

from __future__ import annotations

import numpy as np

from rrp_arm.control.base import Controller
from rrp_arm.control.registry import register


@register
class ComputedTorque(Controller):
    """Computed torque: RNEA of the nominal model at the reference acceleration."""

    name = "computed-torque"

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """H(q)(q̈_d + K_d ė + K_p e) + C(q, q̇)q̇ + G(q), shape (3, n)."""
        q_d, qd_d, qdd_d = ref
        a_ref = qdd_d + self.gains.kd * (qd_d - qd) + self.gains.kp * (q_d - q)
        return self.nominal.rnea(q, qd, a_ref)
