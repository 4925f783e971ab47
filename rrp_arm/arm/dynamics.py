"""The arm's dynamics H q̈ + C q̇ + G = τ + J_Lᵀ F_e with Pinocchio, q = (θ1 [rad], θ2 [rad], d3 [m]).

A tip force ``f_world_ee`` [N] is in world axes, at the ``ee`` point.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrp_arm._validation import as_vector
from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.closed_form import format_point
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import ModelError

NV = 3


def _checked(**vectors: ArrayLike) -> list[np.ndarray]:
    """Each argument as a finite float vector of shape (3,), in order (errors name it)."""
    return [as_vector(value, NV, name) for name, value in vectors.items()]


class JointWrench(NamedTuple):
    """Force [N] and torque [N·m] a parent body exerts on its child, in the child's joint frame."""

    force: np.ndarray
    torque: np.ndarray


class ArmDynamics:
    """Pinocchio's algorithms on a loaded arm with checked inputs; not thread-safe (one Data)."""

    def __init__(self, arm: ArmModel) -> None:
        self.arm = arm
        self.model: pin.Model = arm.model
        self.data: pin.Data = arm.model.createData()
        ee = self.model.frames[arm.ee_frame_id]
        self._ee_joint: int = int(ee.parentJoint)
        self._joint_M_ee: pin.SE3 = ee.placement

    @functools.cached_property
    def _no_gravity(self) -> tuple[pin.Model, pin.Data]:
        # Made on first use: only Ḣ needs it, and controllers make an instance each.
        model = self.model.copy()
        model.gravity = pin.Motion.Zero()
        return model, model.createData()

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Joint-space inertia matrix H(q) [kg·m², kg·m, kg] by CRBA, shape (3, 3), symmetric."""
        H = pin.crba(self.model, self.data, as_vector(q, NV, "q"))
        # The C++ CRBA fills only the upper triangle: mirror it rather than rely on the binding.
        return np.triu(H) + np.triu(H, 1).T

    def mass_matrix_derivative(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Time derivative Ḣ(q, q̇) = Σ_k ∂H/∂q_k q̇_k, exact (no finite differences), (3, 3)."""
        q, qd = _checked(q=q, qd=qd)
        Hdot = np.empty((NV, NV))
        for j, e_j in enumerate(np.eye(NV)):
            # Without gravity and at rest, RNEA is H(q) a: at a = e_j its q-derivative is ∂H e_j/∂q.
            dtau_dq, _, _ = pin.computeRNEADerivatives(*self._no_gravity, q, np.zeros(NV), e_j)
            Hdot[:, j] = dtau_dq @ qd
        return Hdot

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Pinocchio's C(q, q̇), for which Ḣ − 2C is skew-symmetric; C q̇ is the Coriolis effort."""
        return pin.computeCoriolisMatrix(self.model, self.data, *_checked(q=q, qd=qd)).copy()

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Generalised gravity G(q) [N·m, N·m, N], shape (3,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, as_vector(q, NV, "q")).copy()

    def _fext(self, q: np.ndarray, f_world_ee: ArrayLike | None) -> tuple:
        """``rnea``'s and ``aba``'s trailing fext argument, if any."""
        if f_world_ee is None:
            return ()
        f_world = as_vector(f_world_ee, 3, "f_world_ee")
        pin.forwardKinematics(self.model, self.data, q)
        R_world_ee = self.data.oMi[self._ee_joint].rotation @ self._joint_M_ee.rotation
        fext = [pin.Force.Zero() for _ in range(self.model.njoints)]
        # A pure force at the ee point, moved to the joint origin, gains its moment arm there.
        fext[self._ee_joint] = self._joint_M_ee.act(pin.Force(R_world_ee.T @ f_world, np.zeros(3)))
        return (fext,)

    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, f_world_ee: ArrayLike | None = None
    ) -> np.ndarray:
        """Efforts τ = Hq̈ + Cq̇ + G − J_Lᵀ F_e by RNEA, with an optional tip force [N]."""
        q, qd, qdd = _checked(q=q, qd=qd, qdd=qdd)
        return pin.rnea(self.model, self.data, q, qd, qdd, *self._fext(q, f_world_ee)).copy()

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, f_world_ee: ArrayLike | None = None
    ) -> np.ndarray:
        """Accelerations q̈ under efforts τ by ABA, with an optional tip force [N]."""
        q, qd, tau = _checked(q=q, qd=qd, tau=tau)
        return pin.aba(self.model, self.data, q, qd, tau, *self._fext(q, f_world_ee)).copy()

    def ee_position(self, q: ArrayLike) -> np.ndarray:
        """Position of the end effector in the world, ``p_world_ee`` [m], shape (3,)."""
        pin.framesForwardKinematics(self.model, self.data, as_vector(q, NV, "q"))
        return self.data.oMf[self.arm.ee_frame_id].translation.copy()

    def ee_jacobian(self, q: ArrayLike) -> np.ndarray:
        """Linear Jacobian of the end-effector point in world axes, J_L(q), shape (3, 3)."""
        # LOCAL_WORLD_ALIGNED: the velocity of the ee point itself (WORLD's is the world origin's).
        J = pin.computeFrameJacobian(
            self.model,
            self.data,
            as_vector(q, NV, "q"),
            self.arm.ee_frame_id,
            pin.LOCAL_WORLD_ALIGNED,
        )
        return J[:3, :].copy()

    def joint_wrenches(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, f_world_ee: ArrayLike | None = None
    ) -> dict[str, JointWrench]:
        """Reaction wrench in each joint (``theta1``, ``theta2``, ``d3``) for a motion."""
        self.inverse_dynamics(q, qd, qdd, f_world_ee)
        # After RNEA, data.f[i] is the force that body parent(i) exerts on body i (0: the universe).
        joints = zip(list(self.model.names)[1:], list(self.data.f)[1:], strict=True)
        return {name: JointWrench(f.linear.copy(), f.angular.copy()) for name, f in joints}


def check_consistent(arm: ArmModel, params: ArmParameters, payload: bool = True) -> None:
    """Raise ModelError if the arm's tip or payload (if ``payload``) differs from ``params``."""
    dyn = ArmDynamics(arm)
    for q in ([0.0, 0.0, 0.0], [0.7, -0.4, 0.3], [-2.0, 1.2, 0.45]):
        expected = cf.ee_position(params, q)
        got = dyn.ee_position(q)
        if not np.allclose(got, expected, rtol=0, atol=1e-9):
            raise ModelError(
                arm.source,
                f"its tip at q = {q} is {format_point(got)}, the [arm] parameters put it at "
                f"{format_point(expected)}",
            )
    if payload and abs(arm.payload_mass - params.M) > 1e-12:
        raise ModelError(
            arm.source, f"its payload is {arm.payload_mass} kg, [arm] M is {params.M} kg"
        )
