"""The arm's dynamics H q̈ + C q̇ + G = τ + J_Lᵀ F_e by Pinocchio, at one state or on batches (3, n).

A tip force ``f_world_ee`` [N] is in world axes, at the ``ee`` point.
"""

from __future__ import annotations

import functools
import math
import os
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrp_arm._validation import as_count, as_vector
from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ModelError, NonFiniteError, ParameterError, ShapeError

NV = 3


def _checked(**vectors: ArrayLike) -> list[np.ndarray]:
    """Each argument as a finite float vector of shape (3,), in order (errors name it)."""
    return [as_vector(value, NV, name) for name, value in vectors.items()]


def _finite(result: np.ndarray, what: str, *inputs: np.ndarray) -> np.ndarray:
    """``result``, unless finite inputs overflowed in it (huge ones): then NonFiniteError."""
    if not np.isfinite(result).all():
        given = ", ".join(str(x.tolist()) for x in inputs)
        raise NonFiniteError(f"{what} of the inputs {given} (they overflow)", result.tolist())
    return result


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
        # Made on first use: only Ḣ needs it.
        model = self.model.copy()
        model.gravity = pin.Motion.Zero()
        return model, model.createData()

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Joint-space inertia matrix H(q) [kg·m², kg·m, kg] by CRBA, shape (3, 3), symmetric."""
        q = as_vector(q, NV, "q")
        H = pin.crba(self.model, self.data, q)
        # The C++ CRBA fills only the upper triangle: mirror it rather than rely on the binding.
        return _finite(np.triu(H) + np.triu(H, 1).T, "H(q)", q)

    def mass_matrix_derivative(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Time derivative Ḣ(q, q̇) = Σ_k ∂H/∂q_k q̇_k, exact (no finite differences), (3, 3)."""
        q, qd = _checked(q=q, qd=qd)
        Hdot = np.empty((NV, NV))
        for j, e_j in enumerate(np.eye(NV)):
            # Without gravity and at rest, RNEA is H(q) a: at a = e_j its q-derivative is ∂H e_j/∂q.
            dtau_dq, _, _ = pin.computeRNEADerivatives(*self._no_gravity, q, np.zeros(NV), e_j)
            Hdot[:, j] = dtau_dq @ qd
        return _finite(Hdot, "Ḣ(q, q̇)", q, qd)

    def coriolis_matrix(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Pinocchio's C(q, q̇), for which Ḣ − 2C is skew-symmetric; C q̇ is the Coriolis effort."""
        q, qd = _checked(q=q, qd=qd)
        C = pin.computeCoriolisMatrix(self.model, self.data, q, qd).copy()
        return _finite(C, "C(q, q̇)", q, qd)

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Generalised gravity G(q) [N·m, N·m, N], shape (3,)."""
        q = as_vector(q, NV, "q")
        return _finite(pin.computeGeneralizedGravity(self.model, self.data, q).copy(), "G(q)", q)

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
        tau = pin.rnea(self.model, self.data, q, qd, qdd, *self._fext(q, f_world_ee)).copy()
        return _finite(tau, "τ", q, qd, qdd)

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, f_world_ee: ArrayLike | None = None
    ) -> np.ndarray:
        """Accelerations q̈ under efforts τ by ABA, with an optional tip force [N]."""
        q, qd, tau = _checked(q=q, qd=qd, tau=tau)
        qdd = pin.aba(self.model, self.data, q, qd, tau, *self._fext(q, f_world_ee)).copy()
        return _finite(qdd, "q̈", q, qd, tau)

    def ee_position(self, q: ArrayLike) -> np.ndarray:
        """Position of the end effector in the world, ``p_world_ee`` [m], shape (3,)."""
        q = as_vector(q, NV, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        return _finite(self.data.oMf[self.arm.ee_frame_id].translation.copy(), "p_world_ee", q)

    def ee_jacobian(self, q: ArrayLike) -> np.ndarray:
        """Linear Jacobian of the end-effector point in world axes, J_L(q), shape (3, 3)."""
        # LOCAL_WORLD_ALIGNED: the velocity of the ee point itself (WORLD's is the world origin's).
        q = as_vector(q, NV, "q")
        J = pin.computeFrameJacobian(
            self.model, self.data, q, self.arm.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return _finite(J[:3, :].copy(), "J_L(q)", q)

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
                f"its tip at q = {q} is {cf.format_point(got)}, the [arm] parameters put it at "
                f"{cf.format_point(expected)}",
            )
    model = arm.model
    for side, got, stops in (
        ("lower", model.lowerPositionLimit, Q_LOWER),
        ("upper", model.upperPositionLimit, Q_UPPER),
    ):
        if not np.allclose(got, stops, rtol=0, atol=1e-9):  # the stops the simulation enforces
            raise ModelError(
                arm.source, f"its {side} joint limits are {got.tolist()}, expected {stops.tolist()}"
            )
    hardware = {
        "effort_limit": model.effortLimit,
        "velocity_limit": model.velocityLimit,
        "damping": model.damping,
        "friction": model.friction,
    }
    for name, got in hardware.items():
        declared = np.array(getattr(params, name))
        if not np.array_equal(got, declared):
            raise ModelError(
                arm.source, f"its {name} is {got.tolist()}, [arm] {name} is {declared.tolist()}"
            )
    if payload and abs(arm.payload_mass - params.M) > 1e-12:
        raise ModelError(
            arm.source, f"its payload is {arm.payload_mass} kg, [arm] M is {params.M} kg"
        )


MAX_THREADS = 256  #: most threads (or processes) a batch may ask for


def resolve_threads(*choices: int | None) -> int:
    """The first of ``choices`` that is set and not 0, else the cores this process may run on."""
    for threads in choices:
        if threads:
            return check_threads(threads)
    try:
        return max(len(os.sched_getaffinity(0)), 1)  # the CPU affinity, which taskset may narrow
    except AttributeError:  # platforms without affinity (macOS)
        return os.cpu_count() or 1


def check_threads(threads: object) -> int:
    """Return ``threads`` if it is an integer in [1, :data:`MAX_THREADS`], else ParameterError."""
    if as_count("threads", threads, 1) > MAX_THREADS:
        raise ParameterError("threads", threads, f"an integer in [1, {MAX_THREADS}]")
    return int(threads)  # type: ignore[call-overload]


class BatchedModel:
    """One Pinocchio model on (3, n) batches of states, unchecked (its pool built on first use)."""

    def __init__(self, model: pin.Model, threads: int) -> None:
        self.model, self.data, self.threads = model, model.createData(), threads

    @functools.cached_property
    def pool(self) -> pin.ModelPool:
        """The model's Data for each thread, as Pinocchio's parallel algorithms take them."""
        return pin.ModelPool(self.model, self.threads)

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics of each column, shape (3, n)."""
        if q.shape[1] == 1:
            return pin.rnea(self.model, self.data, q[:, 0], v[:, 0], a[:, 0]).reshape(-1, 1)
        return pin.rneaInParallel(self.threads, self.pool, q, v, a)  # (3, n), n >= 2

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics of each column, shape (3, n)."""
        out = np.empty(q.shape, order="F")  # abaInParallel writes into it
        if q.shape[1] == 1:  # the world convention: what abaInParallel runs, to the bit
            w = pin.Convention.WORLD
            out[:, 0] = pin.aba(self.model, self.data, q[:, 0], v[:, 0], tau[:, 0], w)
        else:
            pin.abaInParallel(self.threads, self.pool, q, v, tau, out)
        return out


class ParallelDynamics:
    """RNEA, ABA and gravity of one arm on :func:`batches`, on :func:`check_threads` threads."""

    def __init__(self, arm: ArmModel, threads: int = 1) -> None:
        self.arm = arm
        self.threads = check_threads(threads)
        self._arm = BatchedModel(arm.model, self.threads)
        self._twice_gravity: BatchedModel | None = None  # built on first use

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics τ = H(q) a + C(q, v) v + G(q) [N·m, N·m, N], shape (3, n)."""
        return self._arm.rnea(*batches(q=q, v=v, a=a))

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics q̈ = H(q)⁻¹ (τ − C(q, v) v − G(q)), shape (3, n)."""
        return self._arm.aba(*batches(q=q, v=v, tau=tau))

    def passivity_terms(
        self, q: np.ndarray, v: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray
    ) -> np.ndarray:
        """H(q) a_ref + C(q, v) v_ref + G(q), Christoffel C, shape (3, n) (docs/adaptive.md)."""
        q, v, v_ref, a_ref = batches(q=q, v=v, v_ref=v_ref, a_ref=a_ref)
        if self._twice_gravity is None:
            model = pin.Model(self.arm.model)
            model.gravity = pin.Motion(2.0 * model.gravity.vector)
            self._twice_gravity = BatchedModel(model, self.threads)
        plus = self._twice_gravity.rnea(q, 0.5 * (v + v_ref), a_ref)
        return plus - self._arm.rnea(q, 0.5 * (v - v_ref), np.zeros_like(q))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity G(q), shape (3, n)."""
        (q,) = batches(q=q)
        return self._arm.rnea(q, np.zeros_like(q), np.zeros_like(q))


def batches(**arrays: np.ndarray) -> list[np.ndarray]:
    """The arrays as float batches of one shape (3, n), n the first one's columns.

    Raises:
        ShapeError: One is not numeric or not of that shape.
        NonFiniteError: One holds NaN or infinite values.
    """
    out: list[np.ndarray] = []
    for name, value in arrays.items():
        try:
            x = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(name, (3, -1), f"a non-numeric {type(value).__name__}") from None
        n = out[0].shape[1] if out else (x.shape[1] if x.ndim == 2 and x.shape[1] else 1)
        if x.shape != (3, n):
            raise ShapeError(name, (3, n), x.shape)
        out.append(x)
    if not math.isfinite(sum(x.sum() for x in out)):  # one cheap test; which one only then
        for name, x in zip(arrays, out, strict=True):
            if not np.isfinite(x).all():
                raise NonFiniteError(name, x)
    return out
