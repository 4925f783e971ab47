"""The open loop linearised about the plan: the state-transition matrix Φ(t) of (δq, δq̇)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.model import ArmModel
from rrp_arm.motion.plan import Plan, PlanSamples
from rrp_arm.sim.pieces import solve


@dataclass(frozen=True)
class Linearisation:
    """The state-transition matrix along the plan and what follows from it.

    Attributes:
        t: Times [s], shape (T,).
        phi: Φ(t), shape (T, 6, 6), state (q, q̇).
        tip_per_dz: Predicted tip error per metre of start offset along z [m/m], shape (T, 3).
        sigma_max: Largest singular value of the position block Φ_qq(T) (joint units mixed).
        direction: Its right singular vector: the start error in q that grows most, shape (3,).
        sigma_max_task: Largest singular value of J_L(q_B) Φ_qq(T) J_L(q_A)⁻¹ [m/m].
        direction_task: The start offset of the tip (world axes) that grows most, shape (3,).
        nfev: Right-hand-side evaluations of the integration.
    """

    t: np.ndarray
    phi: np.ndarray
    tip_per_dz: np.ndarray
    sigma_max: float
    direction: np.ndarray
    sigma_max_task: float
    direction_task: np.ndarray
    nfev: int

    def growth(self, window: float) -> float:
        """How much ‖Φ‖ grows over the last ``window`` seconds of the motion [-]."""
        k = int(np.searchsorted(self.t, self.t[-1] - window - 1e-12))
        return float(np.linalg.norm(self.phi[-1]) / np.linalg.norm(self.phi[k]))

    def predicted_error_ratio(self, dz: float, length: float) -> np.ndarray:
        """Predicted error ratio e(t) for a start offset dz [m] (linear in |dz|), shape (T,)."""
        return abs(dz) * np.linalg.norm(self.tip_per_dz, axis=1) / length


def linearise(nominal: ArmModel, plan: Plan, samples: PlanSamples) -> Linearisation:
    """Φ(t) of the ``nominal`` arm under its own feed-forward on the ``samples`` grid (DOP853)."""
    model = nominal.model
    data = model.createData()
    ff_data = model.createData()

    def rhs(t: float, flat: np.ndarray) -> np.ndarray:
        q, qd, qdd = plan.joint(t)
        tau = pin.rnea(model, ff_data, q, qd, qdd)
        dqdd_dq, dqdd_dv, _ = pin.computeABADerivatives(model, data, q, qd, tau)
        A = np.block([[np.zeros((3, 3)), np.eye(3)], [dqdd_dq, dqdd_dv]])
        return (A @ flat.reshape(6, 6)).ravel()

    t = samples.t
    options = {"method": "DOP853", "rtol": 1e-10, "atol": 1e-12}
    # Restarted at the plan's breaks, where the feed-forward jumps (a time-optimal plan's).
    sol, _ = solve(rhs, float(t[0]), np.eye(6).ravel(), t, [], options, plan.breaks)
    phi = sol.y.T.reshape(-1, 6, 6)
    params = plan.params
    J_start_inv = np.linalg.inv(cf.ee_jacobian(params, samples.q[0]))
    dq0_per_dz = J_start_inv @ np.array([0.0, 0.0, 1.0])
    tip_per_dz = np.array(
        [
            cf.ee_jacobian(params, q) @ (phi_k[:3, :3] @ dq0_per_dz)
            for q, phi_k in zip(samples.q, phi, strict=True)
        ]
    )
    _, s, vt = np.linalg.svd(phi[-1][:3, :3])
    task = cf.ee_jacobian(params, samples.q[-1]) @ phi[-1][:3, :3] @ J_start_inv
    _, s_task, vt_task = np.linalg.svd(task)
    return Linearisation(
        t=t.copy(),
        phi=phi,
        tip_per_dz=tip_per_dz,
        sigma_max=float(s[0]),
        direction=_sign_fixed(vt[0]),
        sigma_max_task=float(s_task[0]),
        direction_task=_sign_fixed(vt_task[0]),
        nfev=int(sol.nfev),
    )


def _sign_fixed(v: np.ndarray) -> np.ndarray:
    """A singular vector up to sign: make its largest component positive (reproducible)."""
    return v if v[np.argmax(np.abs(v))] > 0 else -v
