"""The report's closed form: inverse kinematics, and dynamics (section 1b) for numpy and sympy."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from rrp_arm._validation import as_vector
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ReachError

UNITS = ("rad", "rad", "m")
FAR_AWAY = 1e6  # [m]: a point this far from joint 2 is refused before its squares are taken
SINGULAR_TOL = 1e-9  # [m]: a point this close to where J is singular (base axis, r = 0) is refused
LIMIT_TOL = 1e-12  # [rad] or [m]: q computed back from a point on a limit may be ulps outside it
QD_BLOWUP = 1e3  # [rad/s, m/s mixed]: a run whose ‖q̇‖ passes it has blown up and stops


def format_point(p: ArrayLike) -> str:
    """Format a point as ``(x, y, z) m`` with 4 decimals."""
    coordinates = np.asarray(p, dtype=float).ravel()
    return "(" + ", ".join(f"{c:.4f}" if abs(c) < 1e6 else f"{c:.4g}" for c in coordinates) + ") m"


def telling_digits(a: float, b: float, least: int) -> int:
    """The fewest significant digits, at least ``least``, that print a and b apart (17 at most)."""
    return next((d for d in range(least, 17) if f"{a:.{d}g}" != f"{b:.{d}g}"), 17)


def inverse_kinematics_unchecked(p: ArmParameters, p_world_ee: ArrayLike) -> np.ndarray:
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


def limit_violation(q: ArrayLike) -> str | None:
    """The first joint limit ``q`` (3,) violates, as ``"d3 = 0.52 m is above ..."``, or None."""
    q = np.asarray(q, dtype=float)
    for i, (name, unit) in enumerate(zip(JOINT_NAMES, UNITS, strict=True)):
        for side, limit, beyond in (
            ("below its lower", Q_LOWER[i], q[i] < Q_LOWER[i] - LIMIT_TOL),
            ("above its upper", Q_UPPER[i], q[i] > Q_UPPER[i] + LIMIT_TOL),
        ):
            if beyond:
                digits = telling_digits(q[i], limit, 6)
                return (
                    f"{name} = {q[i]:.{digits}g} {unit} is {side} limit {limit:.{digits}g} {unit}"
                )
    return None


def inverse_kinematics(p: ArmParameters, p_world_ee: ArrayLike) -> np.ndarray:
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


def _trig(q: ArrayLike) -> tuple[float, float, float, float, float]:
    """``(c1, s1, c2, s2, d3)`` of a checked q."""
    q = as_vector(q, 3, "q")
    return np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1]), q[2]


def ee_position_entries(p: ArmParameters, c1, s1, c2, s2, d3) -> list:
    """Entries (x, y, z) [m] of :math:`r_{Fe}`; ``p`` needs ``l1, l2, l4``."""
    reach = p.l2 * c2 - (d3 + p.l4) * s2  # horizontal distance from the base axis
    return [reach * c1, reach * s1, p.l1 + p.l2 * s2 + (d3 + p.l4) * c2]


def ee_position(p: ArmParameters, q: ArrayLike) -> np.ndarray:
    """End-effector position ``p_world_ee`` [m] (report, section 1a), shape (3,)."""
    return np.array(ee_position_entries(p, *_trig(q)), dtype=float)


def ee_jacobian_entries(p: ArmParameters, c1, s1, c2, s2, d3) -> list[list]:
    """Entries of :math:`J_L^{World}` (section 1b), 3 × 3; ``p`` needs ``l2, l4``."""
    r = d3 + p.l4
    a = p.l2 * c2 - r * s2
    b = p.l2 * s2 + r * c2
    return [
        [-s1 * a, -c1 * b, -c1 * s2],
        [c1 * a, -s1 * b, -s1 * s2],
        [0, a, c2],
    ]


def ee_jacobian(p: ArmParameters, q: ArrayLike) -> np.ndarray:
    """Linear Jacobian of the end effector in world axes, :math:`J_L^{World}`, shape (3, 3)."""
    return np.array(ee_jacobian_entries(p, *_trig(q)), dtype=float)


def mass_matrix_entries(p: ArmParameters, c2, s2, d3) -> list[list]:
    """Entries of the boxed H, 3 × 3; ``p`` needs ``l2, l, l4, M, m2, m3``."""
    r = d3 + p.l4  # tip, along joint 3's axis
    rc = r - p.l / 2  # centre of the rod of links 3+4
    H11 = (
        p.M * (p.l2 * c2 - r * s2) ** 2
        + p.m3 * ((p.l2 * c2 - rc * s2) ** 2 + p.l**2 / 12 * s2**2)
        + p.m2 * p.l2**2 / 3 * c2**2
    )
    H22 = p.M * (p.l2**2 + r**2) + p.m3 * (p.l2**2 + rc**2 + p.l**2 / 12) + p.m2 * p.l2**2 / 3
    H23 = p.l2 * (p.M + p.m3)
    return [[H11, 0, 0], [0, H22, H23], [0, H23, p.M + p.m3]]


def mass_matrix(p: ArmParameters, q: ArrayLike) -> np.ndarray:
    """Inertia matrix H(q), the report's boxed result, shape (3, 3)."""
    return np.array(mass_matrix_entries(p, *_trig(q)[2:]), dtype=float)


def mass_matrix_partials(p: ArmParameters, c2, s2, d3) -> tuple:
    """The non-zero partials of H: (∂H11/∂θ2, ∂H11/∂d3, ∂H22/∂d3)."""
    r = d3 + p.l4
    rc = r - p.l / 2
    dH11_dq2 = (
        -2 * p.M * (p.l2 * s2 + r * c2) * (p.l2 * c2 - r * s2)
        - 2 * p.m3 * (p.l2 * s2 + rc * c2) * (p.l2 * c2 - rc * s2)
        + c2 * s2 * p.l**2 * p.m3 / 6
        - 2 * c2 * s2 * p.l2**2 * p.m2 / 3
    )
    dH11_dq3 = -2 * p.M * s2 * (p.l2 * c2 - r * s2) - 2 * p.m3 * s2 * (p.l2 * c2 - s2 * rc)
    dH22_dq3 = 2 * p.M * r + 2 * p.m3 * rc
    return dH11_dq2, dH11_dq3, dH22_dq3


def mass_matrix_derivative(p: ArmParameters, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    """Time derivative Ḣ = Σ_k ∂H/∂q_k q̇_k along a motion, shape (3, 3)."""
    qd = as_vector(qd, 3, "qd")
    dH11_dq2, dH11_dq3, dH22_dq3 = mass_matrix_partials(p, *_trig(q)[2:])
    H11_dot = dH11_dq2 * qd[1] + dH11_dq3 * qd[2]
    return np.array([[H11_dot, 0, 0], [0, dH22_dq3 * qd[2], 0], [0, 0, 0]], dtype=float)


def coriolis_matrix_entries(p: ArmParameters, c2, s2, d3, qd) -> list[list]:
    """Entries of C(q, q̇) in the report's Christoffel form, 3 × 3; ``qd = (θ̇1, θ̇2, ḋ3)``."""
    dH11_dq2, dH11_dq3, dH22_dq3 = mass_matrix_partials(p, c2, s2, d3)
    t1, t2, v3 = qd
    # Halves written as "/ 2" so that sympy keeps them exact.
    return [
        [(dH11_dq2 * t2 + dH11_dq3 * v3) / 2, dH11_dq2 * t1 / 2, dH11_dq3 * t1 / 2],
        [-dH11_dq2 * t1 / 2, dH22_dq3 * v3 / 2, dH22_dq3 * t2 / 2],
        [-dH11_dq3 * t1 / 2, -dH22_dq3 * t2 / 2, 0],
    ]


def coriolis_matrix(p: ArmParameters, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    """Coriolis matrix C(q, q̇) in the report's Christoffel form, shape (3, 3)."""
    return np.array(coriolis_matrix_entries(p, *_trig(q)[2:], as_vector(qd, 3, "qd")), dtype=float)


def gravity_entries(p: ArmParameters, c2, s2, d3) -> list:
    """Entries of the boxed G, 3; ``p`` needs ``l2, l, l4, M, m2, m3, g``."""
    r = d3 + p.l4
    rc = r - p.l / 2
    G2 = p.M * (p.l2 * c2 - r * s2) + p.m3 * (p.l2 * c2 - rc * s2) + p.m2 * p.l2 / 2 * c2
    return [0, G2 * p.g, (p.M + p.m3) * c2 * p.g]


def gravity_vector(p: ArmParameters, q: ArrayLike) -> np.ndarray:
    """Generalised gravity G(q) [N·m, N·m, N], the report's boxed result, shape (3,)."""
    return np.array(gravity_entries(p, *_trig(q)[2:]), dtype=float)


def external_torque(p: ArmParameters, q: ArrayLike, f_world_ee: ArrayLike) -> np.ndarray:
    r""":math:`J_L^{World\,T} F_e` [N·m, N·m, N] of a force ``f_world_ee`` [N] at the tip."""
    return ee_jacobian(p, q).T @ as_vector(f_world_ee, 3, "f_world_ee")


def inverse_dynamics(
    p: ArmParameters,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    f_world_ee: ArrayLike | None = None,
) -> np.ndarray:
    """Efforts τ = Hq̈ + Cq̇ + G − J_Lᵀ F_e [N·m, N·m, N]; ``f_world_ee`` [N] in world axes."""
    qd = as_vector(qd, 3, "qd")
    tau = (
        mass_matrix(p, q) @ as_vector(qdd, 3, "qdd")
        + coriolis_matrix(p, q, qd) @ qd
        + gravity_vector(p, q)
    )
    if f_world_ee is not None:
        tau = tau - external_torque(p, q, f_world_ee)
    return tau


def forward_dynamics(
    p: ArmParameters,
    q: ArrayLike,
    qd: ArrayLike,
    tau: ArrayLike,
    f_world_ee: ArrayLike | None = None,
) -> np.ndarray:
    """Accelerations q̈ = H⁻¹(τ + J_Lᵀ F_e − Cq̇ − G), by a linear solve."""
    qd = as_vector(qd, 3, "qd")
    rhs = as_vector(tau, 3, "tau") - coriolis_matrix(p, q, qd) @ qd - gravity_vector(p, q)
    if f_world_ee is not None:
        rhs = rhs + external_torque(p, q, f_world_ee)
    return np.linalg.solve(mass_matrix(p, q), rhs)
