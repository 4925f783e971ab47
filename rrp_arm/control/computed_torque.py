r"""Computed torque on the nominal model, one RNEA call at the reference acceleration.

:math:`\tau = H(q)(\ddot q_d + K_d \dot e + K_p e) + C(q, \dot q)\dot q + G(q)`: for a perfect
model the error obeys ``ë + K_d ė + K_p e = 0``, with K_p = ω_n² and K_d = 2ζω_n.
"""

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
