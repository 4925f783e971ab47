"""Geometric paths q(s), s in [0, 1]: the straight line A → B, and splines through joint states.

A path gives the joint states (q, q̇, q̈) and the tip's (p, ṗ, p̈) [m, world] for path positions s
moving at rates ṡ [1/s] and s̈ [1/s²]: q̇ = q'(s) ṡ and q̈ = q'(s) s̈ + q''(s) ṡ². A time scaling
(:mod:`rrp_arm.motion.timing`) gives s(t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.closed_form import (
    LIMIT_TOL,
    SINGULAR_TOL,
    ReachError,
    format_point,
    inverse_kinematics,
    limit_violation,
)
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ParameterError, PlanError

CHECK_POINTS = 20001  # positions a path is checked at: finer than any output grid

MATH = SimpleNamespace(
    hypot=math.hypot, sqrt=math.sqrt, atan2=math.atan2, cos=math.cos, sin=math.sin
)
NUMPY = SimpleNamespace(hypot=np.hypot, sqrt=np.sqrt, atan2=np.arctan2, cos=np.cos, sin=np.sin)
"""The functions a line evaluates with: math's for one time (fast), numpy's for arrays."""


class Path(Protocol):
    """A geometric path of the arm: joint and tip states at path positions s in [0, 1]."""

    @property
    def params(self) -> ArmParameters:
        """The arm the path is for."""

    @property
    def length(self) -> float:
        """Length of the tip's path [m]."""

    @property
    def pieces(self) -> int:
        """Smooth pieces of the path (a spline's intervals)."""

    def joint(self, s: Any, sd: Any, sdd: Any, f: SimpleNamespace = NUMPY) -> tuple[tuple, ...]:
        """(q, q̇, q̈), each three entries (a number or an array like s) [rad, rad, m]."""

    def tip(self, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray) -> tuple[np.ndarray, ...]:
        """(p, ṗ, p̈) of the tip [m, m/s, m/s², world], each ``s.shape + (3,)``."""

    def first_fault(self) -> tuple[float, str] | None:
        """The first path position that leaves the limits or meets a singularity, and why."""


def _jdot_qd(c1, s1, a, b, c2, s2, w1, w2, v3) -> tuple:  # noqa: ANN001 (numbers or arrays)
    """J̇_L q̇ [m/s²] of the tip (a reach, b height above joint 2; w1, w2, v3 the rates)."""
    # From ȧ = −b θ̇2 − s2 ḋ3 and ḃ = a θ̇2 + c2 ḋ3, with J_L = Rz(θ1) K and
    # K = [[0, −b, −s2], [a, 0, 0], [0, a, c2]].
    a_dot = -b * w2 - s2 * v3
    b_dot = a * w2 + c2 * v3
    return (
        (-c1 * w1 * a - s1 * a_dot) * w1
        + (s1 * w1 * b - c1 * b_dot) * w2
        + (s1 * w1 * s2 - c1 * c2 * w2) * v3,
        (-s1 * w1 * a + c1 * a_dot) * w1
        + (-c1 * w1 * b - s1 * b_dot) * w2
        + (-c1 * w1 * s2 - s1 * c2 * w2) * v3,
        a_dot * w2 - s2 * w2 * v3,
    )


@dataclass(frozen=True)
class LinePath:
    """The straight line from A to B [m, world], through the closed-form inverse kinematics."""

    params: ArmParameters
    A: tuple[float, float, float]
    B: tuple[float, float, float]

    @property
    def length(self) -> float:
        """‖B − A‖ [m]."""
        return float(np.linalg.norm(np.subtract(self.B, self.A)))

    @property
    def pieces(self) -> int:
        """One."""
        return 1

    def joint(self, s: Any, sd: Any, sdd: Any, f: SimpleNamespace = NUMPY) -> tuple[tuple, ...]:
        """(q, q̇, q̈) at s, rates sd, sdd (see :class:`Path`)."""
        # J_L = Rz(θ1) K with K = [[0, −b, −s2], [a, 0, 0], [0, a, c2]], det K = a r, where a
        # is the tip's reach, b = z − l1 its height above joint 2 and r = d3 + l4.
        p = self.params
        ax, ay, az = self.A
        dx, dy, dz = self.B[0] - ax, self.B[1] - ay, self.B[2] - az
        x, y, z = ax + s * dx, ay + s * dy, az + s * dz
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

        w1, w2, v3 = solve(sd * dx, sd * dy, sd * dz)
        jdot_qd = _jdot_qd(c1, s1, a, b, c2, s2, w1, w2, v3)
        qdd = solve(sdd * dx - jdot_qd[0], sdd * dy - jdot_qd[1], sdd * dz - jdot_qd[2])
        return (theta1, theta2, r - p.l4), (w1, w2, v3), qdd

    def tip(self, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray) -> tuple[np.ndarray, ...]:
        """(p, ṗ, p̈) along the line: A + s (B − A) and its rates."""
        delta = np.subtract(self.B, self.A)
        return (
            np.asarray(self.A) + s[..., None] * delta,
            sd[..., None] * delta,
            sdd[..., None] * delta,
        )

    def first_fault(self) -> tuple[float, str] | None:
        """The first s whose point is singular or outside the joint limits, and why."""
        s = np.linspace(0.0, 1.0, CHECK_POINTS)
        points = np.asarray(self.A) + s[:, None] * np.subtract(self.B, self.A)
        with np.errstate(divide="ignore", invalid="ignore"):  # unreachable: NaN
            q = np.stack(self.joint(s, 0.0, 0.0)[0], axis=-1)
        outside = (q < Q_LOWER - LIMIT_TOL) | (q > Q_UPPER + LIMIT_TOL)
        on_axis = np.hypot(points[:, 0], points[:, 1]) < 1e-9
        bad = ~np.all(np.isfinite(q), axis=1) | np.any(outside, axis=1) | on_axis
        if not bad.any():
            return None
        k = int(np.argmax(bad))
        reason = cf.singularity(self.params, points[k]) or limit_violation(q[k])
        return float(s[k]), f"p = {format_point(points[k])}: {reason}"


@dataclass(frozen=True)
class JointSplinePath:
    """A C² cubic spline through joint states ``q`` (m, 3) at path positions ``knots`` (m,).

    With ``smoothing`` (a recorded motion), a smoothing spline of that lambda instead (0: by
    generalised cross-validation).
    """

    params: ArmParameters
    knots: np.ndarray
    q: np.ndarray
    smoothing: float | None = None
    _splines: list = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Fit the spline of each joint."""
        from scipy.interpolate import CubicSpline, make_smoothing_spline  # 0.7 s: splines only

        if self.smoothing is not None:
            lam = self.smoothing or None
            splines = [make_smoothing_spline(self.knots, self.q[:, j], lam=lam) for j in range(3)]
        else:
            splines = [CubicSpline(self.knots, self.q[:, j]) for j in range(3)]
        object.__setattr__(self, "_splines", splines)

    def derivatives(self, s: npt.ArrayLike) -> np.ndarray:
        """q(s), q'(s), q''(s), shape ``(3, 3) + s.shape`` (derivative, joint, ...)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        return np.array([[spl(s, nu) for spl in self._splines] for nu in range(3)])

    @property
    def pieces(self) -> int:
        """The spline's intervals."""
        return len(self.knots) - 1

    @property
    def length(self) -> float:
        """Length of the tip's path [m], by the trapezoidal rule on the check grid."""
        s = np.linspace(0.0, 1.0, CHECK_POINTS)
        p = self.tip(s, np.ones_like(s), np.zeros_like(s))[0]
        return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))

    def joint(self, s: Any, sd: Any, sdd: Any, f: SimpleNamespace = NUMPY) -> tuple[tuple, ...]:
        """(q, q̇, q̈) at s, rates sd, sdd (see :class:`Path`)."""
        q, q1, q2 = self.derivatives(s)
        return tuple(q), tuple(q1 * sd), tuple(q1 * sdd + q2 * sd * sd)

    def tip(self, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray) -> tuple[np.ndarray, ...]:
        """(p, ṗ, p̈) of the tip by the closed-form kinematics of the joint states."""
        q, qd, qdd = (np.asarray(x) for x in self.joint(s, sd, sdd))
        return tip_states(self.params, q, qd, qdd)

    def first_fault(self) -> tuple[float, str] | None:
        """The first s whose joint state is outside the limits or singular, and why."""
        s = np.linspace(0.0, 1.0, CHECK_POINTS)
        q = self.derivatives(s)[0]
        p = tip_states(self.params, q, np.zeros_like(q), np.zeros_like(q))[0]
        reach = cf.ee_position_entries(self.params, 1.0, 0.0, np.cos(q[1]), np.sin(q[1]), q[2])[0]
        outside = (q.T < Q_LOWER - LIMIT_TOL) | (q.T > Q_UPPER + LIMIT_TOL)
        # det J = a r: singular on the base axis (a = 0) or with the tip at joint 2's radius.
        singular = (np.abs(reach) < SINGULAR_TOL) | (np.abs(q[2] + self.params.l4) < SINGULAR_TOL)
        bad = outside.any(axis=1) | singular
        if not bad.any():
            return None
        k = int(np.argmax(bad))
        reason = limit_violation(q[:, k]) or "the arm is singular there (det J = 0)"
        return float(
            s[k]
        ), f"q = ({', '.join(f'{x:.4f}' for x in q[:, k])}), p = {format_point(p[k])}: {reason}"


def tip_states(
    params: ArmParameters, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, ...]:
    """(p, ṗ, p̈) [m, m/s, m/s², world] of joint states (3, ...), each ``(...) + (3,)``."""
    c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
    p = np.array(cf.ee_position_entries(params, c1, s1, c2, s2, q[2]), dtype=float)
    J = cf.ee_jacobian_entries(params, c1, s1, c2, s2, q[2])
    pd = np.array([sum(J[i][j] * qd[j] for j in range(3)) for i in range(3)], dtype=float)
    a, b = J[2][1], p[2] - params.l1  # the reach and the height above joint 2
    jdot_qd = _jdot_qd(c1, s1, a, b, c2, s2, qd[0], qd[1], qd[2])
    pdd = np.array(
        [sum(J[i][j] * qdd[j] for j in range(3)) + jdot_qd[i] for i in range(3)], dtype=float
    )
    return tuple(np.moveaxis(x, 0, -1) for x in (p, pd, pdd))


def _point(name: str, value: npt.ArrayLike) -> np.ndarray:
    try:
        point = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        point = np.empty(0)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise ParameterError(name, value, "three finite coordinates [m]")
    return point


def checked_line(
    params: ArmParameters,
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    names: tuple[str, str] = ("A", "B"),
) -> LinePath:
    """The line from A to B [m, world], its ends (called ``names``) checked, not the rest.

    Raises:
        ParameterError: A or B is not three finite numbers.
        PlanError: A and B are the same point, or one of them is unreachable.
    """
    a, b = _point(names[0], A), _point(names[1], B)
    if not math.hypot(*(b - a)) > 1e-9:
        raise PlanError(
            f"{' and '.join(names)} are the same point {format_point(a)}: the path has no length"
        )
    for name, point in zip(names, (a, b), strict=True):
        try:
            inverse_kinematics(params, point)
        except ReachError as exc:
            raise PlanError(
                f"{name} = {format_point(point)} is not reachable: {exc.reason}"
            ) from None
    return LinePath(
        params, (float(a[0]), float(a[1]), float(a[2])), (float(b[0]), float(b[1]), float(b[2]))
    )
