"""The straight line from A to B in task space, its joint states and the efforts along it."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from rrp_arm._validation import as_real
from rrp_arm.arm.closed_form import (
    LIMIT_TOL,
    ReachError,
    format_point,
    inverse_kinematics,
    limit_violation,
    singularity,
)
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import NonFiniteError, ParameterError, PlanError, UnknownNameError

MAX_GRID_STEPS = 100_000
"""Most output steps a plan is sampled at (100 s at 1 ms)."""

PROFILES: tuple[str, ...] = ("quintic", "cubic")


_MATH = SimpleNamespace(
    hypot=math.hypot, sqrt=math.sqrt, atan2=math.atan2, cos=math.cos, sin=math.sin
)
_NUMPY = SimpleNamespace(hypot=np.hypot, sqrt=np.sqrt, atan2=np.arctan2, cos=np.cos, sin=np.sin)


def time_scaling(profile: str, tau: npt.ArrayLike) -> tuple[Any, Any, Any]:
    """(s, ds/dτ, d²s/dτ²) at normalised times tau = t/T (number or array), still outside [0, 1].

    Raises:
        UnknownNameError: The profile is not one of :data:`PROFILES`.
    """
    if profile not in PROFILES:
        raise UnknownNameError("profile", profile, PROFILES)
    if np.ndim(tau) == 0:  # the continuous integrators ask one time at a time
        x = float(tau)  # type: ignore[arg-type]
        s, ds, dds = _polynomial(profile, min(max(x, 0.0), 1.0))
        return (s, 0.0, 0.0) if x < 0.0 or x > 1.0 else (s, ds, dds)
    tau = np.asarray(tau, dtype=float)
    held = (tau < 0.0) | (tau > 1.0)
    s, ds, dds = _polynomial(profile, np.clip(tau, 0.0, 1.0))
    return s, np.where(held, 0.0, ds), np.where(held, 0.0, dds)


def _polynomial(profile: str, x: Any) -> tuple[Any, Any, Any]:
    if profile == "quintic":
        return (
            x**3 * (10.0 - 15.0 * x + 6.0 * x**2),
            30.0 * x**2 * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
        )
    return x**2 * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x), 6.0 - 12.0 * x


class PlanSamples(NamedTuple):
    """The plan at times t (n,) [s], read-only: tip p, ṗ, p̈ [m, m/s, m/s²], joint q, q̇, q̈ (n, 3)."""

    t: np.ndarray
    p: np.ndarray
    pd: np.ndarray
    pdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _point(name: str, value: npt.ArrayLike) -> np.ndarray:
    try:
        point = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        point = np.empty(0)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise ParameterError(name, value, "three finite coordinates [m]")
    return point


def grid_steps(T: float, dt: float) -> int:
    """How many steps of dt [s] make T [s].

    Raises:
        ParameterError: dt is not positive or does not divide T (to 1e-9).
    """
    dt = as_real("dt", dt, "a time step > 0 [s]", gt=0.0)
    ratio = T / dt
    if ratio > MAX_GRID_STEPS:
        raise ParameterError(
            "dt", dt, f"a time step giving at most {MAX_GRID_STEPS} steps (T / dt = {ratio:.3g})"
        )
    n = round(ratio)
    if n < 1 or abs(n * dt - T) > 1e-9 * T:
        raise ParameterError("dt", dt, f"a time step that divides T = {T} s")
    return n


@dataclass(frozen=True)
class StraightLinePlan:
    """A straight line from A to B [m, world] in T [s], timed by a profile of :data:`PROFILES`.

    Raises:
        ParameterError: A or B is not three finite numbers, or T is not a positive finite number.
        UnknownNameError: The profile is not one of :data:`PROFILES`.
        PlanError: A or B is unreachable, or the path between them leaves the joint limits.
    """

    params: ArmParameters
    A: tuple[float, float, float]
    B: tuple[float, float, float]
    T: float = 2.0
    profile: str = "quintic"

    def __post_init__(self) -> None:
        """Validate, and check the whole path against the joint limits."""
        A = _point("A", self.A)
        B = _point("B", self.B)
        object.__setattr__(self, "A", tuple(float(c) for c in A))
        object.__setattr__(self, "B", tuple(float(c) for c in B))
        object.__setattr__(self, "T", as_real("T", self.T, "a duration > 0 [s]", gt=0.0))
        if self.profile not in PROFILES:
            raise UnknownNameError("profile", self.profile, PROFILES)
        if not math.hypot(*(B - A)) > 1e-9:
            raise PlanError(f"A and B are the same point {format_point(A)}: the path has no length")
        for name, point in (("A", A), ("B", B)):
            try:
                inverse_kinematics(self.params, point)
            except ReachError as exc:
                raise PlanError(
                    f"{name} = {format_point(point)} is not reachable: {exc.reason}"
                ) from None
        self._check_path()

    @functools.cached_property  # read at every output sample of every run
    def length(self) -> float:
        """Length of the path ‖B − A‖ [m]."""
        return float(np.linalg.norm(np.subtract(self.B, self.A)))

    def _check_path(self) -> None:
        s = np.linspace(0.0, 1.0, 20001)  # finer than any output grid
        points = np.asarray(self.A) + s[:, None] * np.subtract(self.B, self.A)
        with np.errstate(divide="ignore", invalid="ignore"):  # unreachable: NaN
            q = np.stack(self._joint_state(s, 0.0, 0.0, _NUMPY)[0], axis=-1)
        outside = (q < Q_LOWER - LIMIT_TOL) | (q > Q_UPPER + LIMIT_TOL)
        on_axis = np.hypot(points[:, 0], points[:, 1]) < 1e-9
        bad = ~np.all(np.isfinite(q), axis=1) | np.any(outside, axis=1) | on_axis
        if bad.any():
            k = int(np.argmax(bad))
            lo, hi = 0.0, 1.0  # s(τ) is monotonic: bisect for the time at which it is s[k]
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if time_scaling(self.profile, mid)[0] < s[k]:
                    lo = mid
                else:
                    hi = mid
            reason = singularity(self.params, points[k]) or limit_violation(q[k])
            raise PlanError(
                f"the path from A to B is not feasible at t = {hi * self.T:.4f} s, "
                f"p = {format_point(points[k])}: {reason}"
            )

    def joint(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint (q [rad, rad, m], q̇, q̈) at times t [s], each ``t.shape + (3,)``.

        Raises:
            NonFiniteError: A time is NaN or infinite.
        """
        q, qd, qdd = (np.moveaxis(x, 0, -1) for x in self._states(t))
        return q, qd, qdd

    def reference(self, t: npt.ArrayLike) -> np.ndarray:
        """The plan's (q_d, q̇_d, q̈_d) at times t [s] as (3, 1) columns, ``t.shape + (3, 3, 1)``."""
        states = self._states(t)
        if states.ndim > 2:
            states = np.ascontiguousarray(np.moveaxis(states, (0, 1), (-2, -1)))
        states = states[..., None]
        states.setflags(write=False)
        return states

    def _states(self, t: npt.ArrayLike) -> np.ndarray:
        """(q, q̇, q̈) at times t, shape ``(3, 3) + t.shape``."""
        t = np.asarray(t, dtype=float)
        one = t.ndim == 0
        if not (math.isfinite(t) if one else np.isfinite(t).all()):
            raise NonFiniteError("t", t)
        scaling = time_scaling(self.profile, float(t) / self.T if one else t / self.T)
        return np.array(self._joint_state(*scaling, _MATH if one else _NUMPY))

    def _joint_state(self, s: Any, ds: Any, dds: Any, f: SimpleNamespace) -> tuple[tuple, ...]:
        # J_L = Rz(θ1) K with K = [[0, −b, −s2], [a, 0, 0], [0, a, c2]], det K = a r, where a
        # is the tip's reach, b = z − l1 its height above joint 2 and r = d3 + l4.
        p = self.params
        T = self.T
        ax, ay, az = self.A
        dx, dy, dz = self.B[0] - ax, self.B[1] - ay, self.B[2] - az
        x, y, z = ax + s * dx, ay + s * dy, az + s * dz
        k1, k2 = ds / T, dds / T**2
        # The report's branch (a > 0, r > 0). θ1 is swept from A's direction: a path behind the
        # base leaves [−π, π] instead of jumping by 2π.
        a = f.hypot(x, y)
        b = z - p.l1
        r = f.sqrt(a * a + b * b - p.l2 * p.l2)
        theta1 = math.atan2(ay, ax) + f.atan2(ax * y - ay * x, ax * x + ay * y)
        theta2 = f.atan2(b, a) - f.atan2(r, p.l2)
        c1, s1 = x / a, y / a
        c2, s2 = f.cos(theta2), f.sin(theta2)

        def solve(v1: Any, v2: Any, v3: Any) -> tuple:
            u1 = c1 * v1 + s1 * v2  # R_z(θ1)ᵀ v
            u2 = -s1 * v1 + c1 * v2
            return u2 / a, -(c2 * u1 + s2 * v3) / r, (a * u1 + b * v3) / r

        w1, w2, v3 = solve(k1 * dx, k1 * dy, k1 * dz)
        # J̇_L q̇ from ȧ = −b θ̇2 − s2 ḋ3 and ḃ = a θ̇2 + c2 ḋ3.
        a_dot = -b * w2 - s2 * v3
        b_dot = a * w2 + c2 * v3
        jdot_qd = (
            (-c1 * w1 * a - s1 * a_dot) * w1
            + (s1 * w1 * b - c1 * b_dot) * w2
            + (s1 * w1 * s2 - c1 * c2 * w2) * v3,
            (-s1 * w1 * a + c1 * a_dot) * w1
            + (-c1 * w1 * b - s1 * b_dot) * w2
            + (-c1 * w1 * s2 - s1 * c2 * w2) * v3,
            a_dot * w2 - s2 * w2 * v3,
        )
        qdd = solve(k2 * dx - jdot_qd[0], k2 * dy - jdot_qd[1], k2 * dz - jdot_qd[2])
        return (theta1, theta2, r - p.l4), (w1, w2, v3), qdd

    def sample(self, dt: float) -> PlanSamples:
        """The plan on the grid 0, dt, ..., T [s], read-only.

        Raises:
            ParameterError: dt is not positive or does not divide T (to 1e-9).
        """
        n = grid_steps(self.T, dt)
        t = np.arange(n + 1) * (self.T / n)  # multiples, not sums: each time to one rounding
        s, ds, dds = time_scaling(self.profile, t / self.T)
        delta = np.subtract(self.B, self.A)
        p = np.asarray(self.A) + s[..., None] * delta
        pd = (ds / self.T)[..., None] * delta
        pdd = (dds / self.T**2)[..., None] * delta
        arrays = [t, p, pd, pdd, *self.joint(t)]
        for a in arrays:
            a.setflags(write=False)
        return PlanSamples(*arrays)


def joint_axis(arm: ArmModel, name: str) -> np.ndarray:
    """Unit axis (3,) of the joint ``name`` in its own frame, as the URDF declares it."""
    model = arm.model
    joint_id = model.getJointId(name)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    S = np.asarray(data.joints[joint_id].S).reshape(6)
    axis = S[3:] if np.linalg.norm(S[3:]) > 0 else S[:3]
    return axis / np.linalg.norm(axis)


class PlanDynamics(NamedTuple):
    """Efforts and the joint-2 reaction along the plan, per sample.

    Attributes:
        tau: Feed-forward efforts (τ1 [N·m], τ2 [N·m], f3 [N]), shape (n, 3).
        wrench2: Wrench of link 1 on link 2 in link 2's frame at joint 2 [N, N·m], shape (n, 6).
        f2_axis: Its force along joint 2's axis (0, −1, 0) [N], (n,); the report's f2(2) = −f2_axis.
    """

    tau: np.ndarray
    wrench2: np.ndarray
    f2_axis: np.ndarray


def plan_dynamics(arm: ArmModel, samples: PlanSamples) -> PlanDynamics:
    """RNEA at every plan sample of ``arm`` (the nominal payload): efforts and joint-2 wrench."""
    model = arm.model
    data = model.createData()
    j2 = model.getJointId(JOINT_NAMES[1])
    n = len(samples.t)
    tau = np.empty((n, 3))
    wrench2 = np.empty((n, 6))
    for k in range(n):
        tau[k] = pin.rnea(model, data, samples.q[k], samples.qd[k], samples.qdd[k])
        wrench2[k] = data.f[j2].vector  # (linear, angular)
    f2_axis = wrench2[:, :3] @ joint_axis(arm, JOINT_NAMES[1])
    return PlanDynamics(tau=tau, wrench2=wrench2, f2_axis=f2_axis)
