r"""PD with gravity compensation: :math:`\tau = K_p e + K_d \dot e + G(q)`, e = q_d − q.

With no model inverse, ω_n² and 2ζω_n are scaled by the diagonal of the nominal H at the plan's
start (:math:`K_{p,i} = \omega_n^2 H_{ii}`): the bandwidth each joint would have alone.
"""

from __future__ import annotations

import numpy as np

from rrp_arm.arm.dynamics import ArmDynamics, ParallelDynamics
from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.registry import register
from rrp_arm.motion.plan import StraightLinePlan


@register
class PD(Controller):
    """PD on the joint error, gains scaled by H's diagonal at the start, plus gravity."""

    name = "pd"

    def __init__(self, nominal: ParallelDynamics, plan: StraightLinePlan, gains: Gains) -> None:
        super().__init__(nominal, plan, gains)
        H_diag = np.diag(ArmDynamics(nominal.arm).mass_matrix(plan.joint(0.0)[0]))
        self.kp = gains.kp * H_diag
        self.kd = gains.kd * H_diag

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """K_p e + K_d ė + G(q), shape (3, n)."""
        q_d, qd_d, _ = ref
        gravity = self.nominal.gravity(q)
        return self.kp[:, None] * (q_d - q) + self.kd[:, None] * (qd_d - qd) + gravity
