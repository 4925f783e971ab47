"""Inverse kinematics on the report's branch (reach > 0, d3 + l4 > 0), and its refusals."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ReachError

UNITS = ("rad", "rad", "m")
FAR_AWAY = 1e6  # [m]: a point this far from joint 2 is refused before its squares are taken
SINGULAR_TOL = 1e-9  # [m]: a point this close to where J is singular (base axis, r = 0) is refused

LIMIT_TOL = 1e-12  # [rad] or [m]: q computed back from a point on a limit may be ulps outside it


def format_point(p: npt.ArrayLike) -> str:
    """Format a point as ``(x, y, z) m`` with 4 decimals."""
    coordinates = np.asarray(p, dtype=float).ravel()
    return "(" + ", ".join(f"{c:.4f}" if abs(c) < 1e6 else f"{c:.4g}" for c in coordinates) + ") m"


def inverse_kinematics_unchecked(p: ArmParameters, p_world_ee: npt.ArrayLike) -> np.ndarray:
    """Joint positions q (..., 3) for tip positions [m] (..., 3), unchecked: NaN if unreachable."""
    pts = np.asarray(p_world_ee, dtype=float)
    x, y, z = pts[..., 0], pts[..., 1], pts[..., 2]
    a = np.hypot(x, y)
    h = z - p.l1
    with np.errstate(invalid="ignore"):
        r = np.sqrt(a**2 + h**2 - p.l2**2)
    theta1 = np.arctan2(y, x)
    theta2 = np.arctan2(h, a) - np.arctan2(r, p.l2)
    return np.stack([theta1, theta2, r - p.l4], axis=-1)


def limit_violation(q: npt.ArrayLike) -> str | None:
    """The first joint limit ``q`` (3,) violates, as ``"d3 = 0.52 m is above ..."``, or None."""
    q = np.asarray(q, dtype=float)
    for i, (name, unit) in enumerate(zip(JOINT_NAMES, UNITS, strict=True)):
        if q[i] < Q_LOWER[i] - LIMIT_TOL:
            return f"{name} = {q[i]:.6g} {unit} is below its lower limit {Q_LOWER[i]:.6g} {unit}"
        if q[i] > Q_UPPER[i] + LIMIT_TOL:
            return f"{name} = {q[i]:.6g} {unit} is above its upper limit {Q_UPPER[i]:.6g} {unit}"
    return None


def inverse_kinematics(p: ArmParameters, p_world_ee: npt.ArrayLike) -> np.ndarray:
    """Joint positions q (3,) inside the limits that put the tip at ``p_world_ee`` [m] (3,).

    Raises:
        ReachError: The point is on the base axis, out of reach, or needs a joint beyond a limit.
    """
    point = np.asarray(p_world_ee, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise ReachError(np.resize(point, 3), "expected three finite coordinates [m]")
    if (reason := singularity(p, point)) is not None:
        raise ReachError(point, reason)
    q = inverse_kinematics_unchecked(p, point)
    if (reason := limit_violation(q)) is not None:
        raise ReachError(point, reason)
    return np.clip(q, Q_LOWER, Q_UPPER)  # within LIMIT_TOL outside: onto the limit


def singularity(p: ArmParameters, p_world_ee: np.ndarray) -> str | None:
    """Why a tip position [m] (3,) has no regular inverse kinematics, or None if it has one."""
    a = float(np.hypot(p_world_ee[0], p_world_ee[1]))
    h = float(p_world_ee[2] - p.l1)
    distance = math.hypot(a, h)
    if distance > FAR_AWAY:  # the squares below would overflow
        return f"it is {distance:.4g} m from joint 2, far beyond the arm's reach"
    if a < SINGULAR_TOL:
        return "it lies on the base axis, where θ1 is undefined"
    r_squared = a**2 + h**2 - p.l2**2
    if r_squared <= SINGULAR_TOL**2:
        return (
            f"it is {np.sqrt(a**2 + h**2):.4f} m from joint 2, closer than link 2 "
            f"(l2 = {p.l2:.4f} m) allows"
        )
    return None
