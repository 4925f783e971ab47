r"""Why a centimetre matters: the open loop linearised about the plan.

Along the nominal motion x*(t) = (q_d, q̇_d), under the feed-forward τ_ff(t), a small deviation
δx = (δq, δq̇) obeys

.. math:: \dot{\delta x} = A(t)\,\delta x, \qquad
          A = \begin{pmatrix} 0 & I \\
                              \partial \ddot q/\partial q & \partial \ddot q/\partial \dot q
              \end{pmatrix},

with the partial derivatives of ABA from ``pinocchio.computeABADerivatives``. Its
state-transition matrix Φ(t) (Φ̇ = AΦ, Φ(0) = I) maps a start error to the error at t:
δx(t) = Φ(t) δx(0). A start offset δz of the tip is δq(0) = J_L(q_A)⁻¹ (0, 0, δz), so the
predicted tip error grows linearly in δz: δp(t) = J_L(q_d(t)) Φ_qq(t) δq(0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.model import ArmModel
from rrp_arm.motion.plan import PlanSamples, StraightLinePlan


@dataclass(frozen=True)
class Linearisation:
    """The state-transition matrix along the plan and what follows from it.

    Attributes:
        t: Times [s], shape (T,).
        phi: Φ(t), shape (T, 6, 6), state (q, q̇).
        tip_per_dz: Predicted tip error per metre of start offset along z, δp(t)/δz, shape
            (T, 3) [m/m].
        sigma_max: Largest singular value of the position block Φ_qq(T) (joint units mixed:
            rad/rad, m/m, ...).
        direction: Its right singular vector: the start error in q that grows most, shape (3,).
        sigma_max_task: Largest singular value of J_L(q_B) Φ_qq(T) J_L(q_A)⁻¹: the worst
            amplification of a start offset of the tip into a final offset [m/m].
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


def state_matrix(model: pin.Model, data: pin.Data, q, qd, tau) -> np.ndarray:
    """A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]] at one state, from Pinocchio's ABA derivatives."""
    dqdd_dq, dqdd_dv, _ = pin.computeABADerivatives(model, data, q, qd, tau)
    nv = model.nv
    A = np.zeros((2 * nv, 2 * nv))
    A[:nv, nv:] = np.eye(nv)
    A[nv:, :nv] = dqdd_dq
    A[nv:, nv:] = dqdd_dv
    return A


def linearise(
    nominal: ArmModel,
    plan: StraightLinePlan,
    samples: PlanSamples,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> Linearisation:
    """Integrate the variational equations along the nominal plan.

    Args:
        nominal: The nominal arm, driven by its own feed-forward.
        plan: The plan.
        samples: The plan on its output grid (Φ is returned there).
        rtol: Relative tolerance of ``solve_ivp``.
        atol: Absolute tolerance.

    Returns:
        Φ(t) on the plan's grid and its worst-case growth.
    """
    model = nominal.model
    data = model.createData()
    ff_data = model.createData()

    def rhs(t: float, flat: np.ndarray) -> np.ndarray:
        q, qd, qdd = plan.joint(t)
        A = state_matrix(model, data, q, qd, pin.rnea(model, ff_data, q, qd, qdd))
        return (A @ flat.reshape(6, 6)).ravel()

    t = samples.t
    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.eye(6).ravel(), method="DOP853", t_eval=t, rtol=rtol, atol=atol
    )
    phi = sol.y.T.reshape(-1, 6, 6)
    params = plan.params
    q_start = samples.q[0]
    J_start_inv = np.linalg.inv(cf.ee_jacobian(params, q_start))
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
