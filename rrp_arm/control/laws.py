"""The registered control laws; their order here is the order of --controller all and the tables."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from rrp_arm.arm.dynamics import ArmDynamics, ParallelDynamics
from rrp_arm.arm.model import unit_payload, with_payload
from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.registry import register
from rrp_arm.exceptions import ParameterError, ShapeError
from rrp_arm.motion.plan import Plan


@register
class OpenLoop(Controller):
    """The feed-forward efforts of the nominal arm, whatever the state (the gains are unused)."""

    name = "open-loop"
    feedback = False

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """τ_ff(t) for every column, shape (3, n) (read-only when n > 1)."""
        tau_ff = self.nominal.rnea(*ref)
        return tau_ff if tau_ff.shape == q.shape else np.broadcast_to(tau_ff, q.shape)

    def feedforward(self, t: np.ndarray, refs: np.ndarray) -> np.ndarray:
        """τ_ff at every time t [s], shape (3, m): one RNEA call for them all."""
        return self.nominal.rnea(*np.moveaxis(refs[..., 0], 0, -1))


@register
class PD(Controller):
    """K_p e + K_d ė + G(q), e = q_d − q, with K_p = ω_n² H_ii and K_d = 2ζω_n H_ii at the start."""

    name = "pd"

    def __init__(self, nominal: ParallelDynamics, plan: Plan, gains: Gains) -> None:
        super().__init__(nominal, plan, gains)
        H_diag = np.diag(ArmDynamics(nominal.arm).mass_matrix(plan.joint(0.0)[0]))
        self.kp = gains.kp * H_diag
        self.kd = gains.kd * H_diag

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """K_p e + K_d ė + G(q), shape (3, n)."""
        q_d, qd_d, _ = ref
        gravity = self.nominal.gravity(q)
        return self.kp[:, None] * (q_d - q) + self.kd[:, None] * (qd_d - qd) + gravity


@register
class ComputedTorque(Controller):
    """Computed torque: the nominal model's RNEA at the reference acceleration, and its friction."""

    name = "computed-torque"

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """H(q)(q̈_d + K_d ė + K_p e) + C(q, q̇)q̇ + G(q) + friction(q̇_d), shape (3, n)."""
        q_d, qd_d, qdd_d = ref
        a_ref = qdd_d + self.gains.kd * (qd_d - qd) + self.gains.kp * (q_d - q)
        return self.nominal.rnea(q, qd, a_ref) + self.friction_efforts(qd_d)


@register
class Adaptive(PD):
    """τ = Y_0 + M̂ y_M + friction(q̇_d) − K_D s, dM̂/dt = −γ y_Mᵀ s, M̂ ≥ 0 (docs/adaptive.md).

    Attributes:
        M_hat: The payload estimate of each column [kg], shape (n,).
    """

    name = "adaptive"
    stateful: ClassVar[bool] = True

    def __init__(self, nominal: ParallelDynamics, plan: Plan, gains: Gains) -> None:
        super().__init__(nominal, plan, gains)
        arm = nominal.arm
        self.M_nominal = arm.payload_mass
        self.free = ParallelDynamics(with_payload(arm, 0.0), nominal.threads)
        self.unit = ParallelDynamics(unit_payload(arm), nominal.threads)
        self.lam = gains.omega_n
        self.gamma: float | np.ndarray = gains.gamma
        self.reset(1)

    def column_gains(self, gamma: np.ndarray) -> None:
        """Give each column its own γ [kg²/J], shape (n,), kept across :meth:`reset`."""
        self.gamma = np.asarray(gamma, dtype=float)

    def reset(self, n: int) -> None:
        """Start ``n`` estimates at the nominal payload."""
        self.M_hat = np.full(n, self.M_nominal)
        self._t_last: float | None = None
        self._rate = np.zeros(n)  # y_Mᵀ s of the last sample, held until the next [W/kg]

    def estimates(self) -> dict[str, np.ndarray]:
        """``{"M_hat": M̂}`` [kg], shape (n,): what the sample just taken used."""
        return {"M_hat": self.M_hat.copy()}

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """Y_0 + M̂ y_M − K_D s, shape (3, n); M̂ first advanced over the last period."""
        if q.shape[1] != self.M_hat.size:
            raise ShapeError("q (reset(n) sizes the estimates)", (3, self.M_hat.size), q.shape)
        if self._t_last is not None:
            elapsed = t - self._t_last
            if elapsed < 0.0:
                raise ParameterError(
                    "t", t, f"sample times that do not go back (last {self._t_last:g} s)"
                )
            self.M_hat = np.maximum(self.M_hat - self.gamma * elapsed * self._rate, 0.0)
        q_d, qd_d, qdd_d = ref
        q_err, qd_err = q - q_d, qd - qd_d
        qd_ref = qd_d - self.lam * q_err
        qdd_ref = qdd_d - self.lam * qd_err
        s = qd - qd_ref
        y_M = self.unit.passivity_terms(q, qd, qd_ref, qdd_ref)
        tau = self.free.passivity_terms(q, qd, qd_ref, qdd_ref) + self.M_hat * y_M
        self._t_last = t
        self._rate = (y_M * s).sum(axis=0)
        return tau + self.friction_efforts(qd_d) - self.kd[:, None] * s
