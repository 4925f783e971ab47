"""PD with gravity compensation, its gains scaled joint by joint by the nominal inertia."""

from __future__ import annotations

import numpy as np

from rrp_arm.arm.dynamics import ArmDynamics
from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.registry import register
from rrp_arm.motion.plan import StraightLinePlan


@register
class PD(Controller):
    """K_p e + K_d ė + G(q), e = q_d − q, with K_p = ω_n² H_ii and K_d = 2ζω_n H_ii at the start."""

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
