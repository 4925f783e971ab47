"""Time scalings s(t) of a path: polynomials, a recording's clock, and the time-optimal one.

The time-optimal scaling keeps to the arm's velocity and effort limits (TOPP-RA, ``toppra``).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from rrp_arm.arm.closed_form import telling_digits
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.exceptions import PlanError, UnknownNameError
from rrp_arm.motion.paths import CHECK_POINTS, Path

POLYNOMIALS: tuple[str, ...] = ("quintic", "cubic")
PROFILES: tuple[str, ...] = (*POLYNOMIALS, "time-optimal", "recorded")
MAX_GRID_STEPS = 100_000
"""Most output steps a plan is sampled at (100 s at 1 ms)."""
TOPP_GRIDPOINTS = 1000  # stages of TOPP-RA's discretisation of s (docs/plans.md: its accuracy)
STAGES_PER_PIECE = 20  # stages for each piece of a spline path at least
MAX_STAGES = 64_000  # finest discretisation (a few seconds of TOPP-RA)
ACTIVE = 0.99  # a constraint at 99 % of its (margined) limit or more is active
CONSTRAINTS = tuple(f"{kind} {name}" for kind in ("velocity", "effort") for name in JOINT_NAMES)
"""The limits a time scaling respects, in the order of :func:`limit_ratios`' rows."""


def time_scaling(profile: str, tau: npt.ArrayLike) -> tuple[Any, Any, Any]:
    """(s, ds/dτ, d²s/dτ²) of a polynomial at normalised times tau = t/T, held outside [0, 1].

    Raises:
        UnknownNameError: The profile is not one of :data:`POLYNOMIALS`.
    """
    if profile not in POLYNOMIALS:
        raise UnknownNameError("profile", profile, POLYNOMIALS)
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


@dataclass(frozen=True)
class Polynomial:
    """A rest-to-rest polynomial ``profile`` of duration T [s] (or, linear, a recording's clock)."""

    profile: str
    T: float

    @property
    def breaks(self) -> np.ndarray:
        """The times [s] inside (0, T) at which s̈ jumps: none."""
        return np.empty(0)

    def at(self, t: Any) -> tuple[Any, Any, Any]:
        """(s, ṡ [1/s], s̈ [1/s²]) at times t [s] (a number or an array), held outside [0, T]."""
        if self.profile == "recorded":
            inside = (np.asarray(t) >= 0.0) & (np.asarray(t) <= self.T)
            s = np.clip(np.asarray(t, dtype=float) / self.T, 0.0, 1.0)
            return s, np.where(inside, 1.0 / self.T, 0.0), np.zeros_like(s)
        s, ds, dds = time_scaling(self.profile, t / self.T)
        return s, ds / self.T, dds / self.T**2


@dataclass(frozen=True)
class Tabulated:
    """s(t) with a constant s̈ between grid positions s_i, passed at times t_i with rates ṡ_i."""

    t_grid: np.ndarray
    s_grid: np.ndarray
    sd_grid: np.ndarray

    @property
    def T(self) -> float:
        """Duration [s]."""
        return float(self.t_grid[-1])

    @property
    def breaks(self) -> np.ndarray:
        """The times [s] at which s̈ jumps: the grid's inner times."""
        return self.t_grid[1:-1]

    def at(self, t: Any) -> tuple[Any, Any, Any]:
        """(s, ṡ [1/s], s̈ [1/s²]) at times t [s], at rest outside [0, T]."""
        if np.ndim(t) == 0:  # the continuous integrators ask one time at a time
            return self._at_one(float(t))
        t_in = np.clip(np.asarray(t, dtype=float), 0.0, self.T)
        i = np.clip(np.searchsorted(self.t_grid, t_in, side="right") - 1, 0, len(self.t_grid) - 2)
        h = t_in - self.t_grid[i]
        sd0 = self.sd_grid[i]
        sdd = (self.sd_grid[i + 1] - sd0) / (self.t_grid[i + 1] - self.t_grid[i])
        inside = (np.asarray(t) >= 0.0) & (np.asarray(t) <= self.T)
        s = self.s_grid[i] + sd0 * h + 0.5 * sdd * h * h
        return s, sd0 + sdd * h, np.where(inside, sdd, 0.0)

    def _at_one(self, t: float) -> tuple[float, float, float]:
        """:meth:`at` at one time, in Python floats (the same operations, to the bit)."""
        times, T = self.t_grid, self.T
        t_in = min(max(t, 0.0), T)
        i = min(max(bisect.bisect_right(times, t_in) - 1, 0), len(times) - 2)
        grid = (times[i], times[i + 1], self.s_grid[i], self.sd_grid[i], self.sd_grid[i + 1])
        t0, t1, s0, sd0, sd1 = map(float, grid)
        h = t_in - t0
        sdd = (sd1 - sd0) / (t1 - t0)
        return s0 + sd0 * h + 0.5 * sdd * h * h, sd0 + sdd * h, sdd if 0.0 <= t <= T else 0.0

    def stretched(self, T: float) -> Tabulated:
        """The same scaling over T [s] (slower, for T >= :attr:`T`: limits that held still hold)."""
        t_grid = self.t_grid * (T / self.T)
        t_grid[-1] = T  # exactly
        return Tabulated(t_grid, self.s_grid, self.sd_grid * (self.T / T))


@dataclass(frozen=True)
class Limits:
    """The limits a plan keeps to: ``margin`` times the arm's velocity and effort limits."""

    velocity: np.ndarray
    effort: np.ndarray
    margin: float

    @classmethod
    def of(cls, arm: ArmModel, margin: float) -> Limits:
        """``margin`` of ``arm``'s limits (its URDF's ``<limit velocity effort>``)."""
        return cls(margin * arm.model.velocityLimit, margin * arm.effort_limit, margin)


def limit_ratios(arm: ArmModel, limits: Limits, q, qd, qdd) -> np.ndarray:  # noqa: ANN001
    """|q̇| and |τ| (RNEA, nominal) over their margined limits, shape (6, n), for (n, 3) states."""
    tau = _efforts(arm, q, qd, qdd)
    return np.vstack([(np.abs(qd) / limits.velocity).T, (np.abs(tau) / limits.effort).T])


def _efforts(arm: ArmModel, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """RNEA of the nominal ``arm`` on states (n, 3) [N·m, N·m, N], (n, 3), as one batch."""
    return ParallelDynamics(arm).rnea(q.T, qd.T, qdd.T).T


def static_fault(path: Path, arm: ArmModel, limits: Limits) -> str | None:
    """Why the path cannot be followed at any speed: a static load beyond an effort limit."""
    s = np.linspace(0.0, 1.0, CHECK_POINTS // 10)
    q = np.stack(path.joint(s, 0.0 * s, 0.0 * s)[0], axis=-1)
    g = _efforts(arm, q, 0.0 * q, 0.0 * q)
    over = np.abs(g) > limits.effort
    if not over.any():
        return None
    k, j = np.argwhere(over)[0]
    unit = "N" if j == 2 else "N·m"
    load, limit = abs(g[k, j]), limits.effort[j]
    d = telling_digits(load, limit, 4)
    return (
        f"at s = {s[k]:.4f} (q = ({', '.join(f'{x:.4f}' for x in q[k])})) holding the arm still "
        f"takes {JOINT_NAMES[j]} {load:.{d}g} {unit}, above {limits.margin:g} of its "
        f"effort limit ({limit:.{d}g} {unit})"
    )


class _ToppraPath:
    """A path as ``toppra`` reads it (its ``AbstractGeometricPath``): q(s), q'(s), q''(s)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __call__(self, s: Any, order: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        states = self.path.joint(s, np.ones_like(s), np.zeros_like(s))
        return np.moveaxis(np.array(states[order], dtype=float), 0, -1)

    def eval(self, s: Any) -> np.ndarray:
        return self(s, 0)

    def evald(self, s: Any) -> np.ndarray:
        return self(s, 1)

    def evaldd(self, s: Any) -> np.ndarray:
        return self(s, 2)

    dof = 3
    path_interval = np.array([0.0, 1.0])


def _toppra(path: Path, arm: ArmModel, limits: Limits, grid: np.ndarray) -> Any:
    """TOPP-RA's problem on the stages ``grid`` of s: velocity and effort limits, RNEA's efforts."""
    import toppra.algorithm  # here: it loads matplotlib.pyplot, a second that few runs need
    import toppra.constraint

    model, data = arm.model, arm.model.createData()
    constraints = [
        toppra.constraint.JointVelocityConstraint(
            np.column_stack([-limits.velocity, limits.velocity])
        ),
        toppra.constraint.JointTorqueConstraint(
            lambda q, v, a: pin.rnea(model, data, q, v, a),
            np.column_stack([-limits.effort, limits.effort]),
            np.zeros(3),  # the nominal model has no friction
            discretization_scheme=toppra.constraint.DiscretizationType.Interpolation,
        ),
    ]
    return toppra.algorithm.TOPPRA(constraints, _ToppraPath(path), gridpoints=grid)


def max_velocity_curve(path: Path, arm: ArmModel, limits: Limits) -> tuple[np.ndarray, ...]:
    """The stages s and the largest ṡ [1/s] at each from which some s̈ keeps every limit."""
    grid = np.linspace(0.0, 1.0, TOPP_GRIDPOINTS + 1)
    feasible = _toppra(path, arm, limits, grid).compute_feasible_sets()  # (ṡ²_min, ṡ²_max)
    return grid, np.sqrt(np.maximum(np.asarray(feasible)[:, 1], 0.0))


def time_optimal(path: Path, arm: ArmModel, limits: Limits, dt: float) -> Tabulated:
    """The fastest rest-to-rest scaling of ``path`` within ``limits``, on a whole number of dt.

    TOPP-RA (Pham & Pham 2018), efforts by RNEA of the nominal ``arm``, on at least
    :data:`TOPP_GRIDPOINTS` stages (:data:`STAGES_PER_PIECE` for each piece of a spline), four
    times finer while a sample between stages exceeds a limit by more than 1 %; then stretched
    until every sample of the dt grid keeps to the limits.

    Raises:
        PlanError: No speed can follow the path (a static load beyond an effort limit, or a
            path that turns back), or the plan would take more than :data:`MAX_GRID_STEPS`.
    """
    if (fault := static_fault(path, arm, limits)) is not None:
        raise PlanError(f"the path cannot be followed at any speed: {fault}")
    stages = min(MAX_STAGES, max(TOPP_GRIDPOINTS, STAGES_PER_PIECE * path.pieces))
    while True:
        timing = _parameterised(path, arm, limits, stages)
        steps = _grid_steps(timing.T, dt)
        worst = float(ratios_along(path, timing.stretched(steps * dt), arm, limits, dt).max())
        if worst <= 1.01 or stages * 4 > MAX_STAGES:
            break
        stages *= 4
    # Slower until the samples between the stages keep the limits: slower is always feasible
    # (velocities shrink, efforts move toward the static load).
    for _ in range(20):
        if worst <= 1.0:
            return timing.stretched(steps * dt)
        steps = _grid_steps(max(math.ceil(steps * math.sqrt(worst) - 1e-9), steps + 1) * dt, dt)
        worst = float(ratios_along(path, timing.stretched(steps * dt), arm, limits, dt).max())
    raise PlanError("TOPP-RA's scaling keeps exceeding the limits between its stages")


def _parameterised(path: Path, arm: ArmModel, limits: Limits, stages: int) -> Tabulated:
    """TOPP-RA's scaling of ``path`` on ``stages`` uniform stages of s, s̈ constant on each."""
    grid = np.linspace(0.0, 1.0, stages + 1)
    solver = _toppra(path, arm, limits, grid)
    solver.compute_parameterization(0.0, 0.0)
    if solver.problem_data.return_code.name != "Ok":
        raise PlanError(
            f"TOPP-RA found no time scaling ({solver.problem_data.return_code.value}): the path "
            "stops or turns back somewhere (q'(s) = 0), where no scaling passes; a quintic "
            "profile shows where it is slow"
        )
    sd = np.maximum(np.asarray(solver.problem_data.sd_vec, dtype=float), 0.0)
    # Constant s̈ from one stage to the next: each takes 2 Δs / (ṡ_i + ṡ_i+1).
    t_grid = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:]))])
    return Tabulated(t_grid, grid, sd)


def _grid_steps(T: float, dt: float) -> int:
    """The whole steps of dt [s] that T [s] rounds up to, at most :data:`MAX_GRID_STEPS`."""
    if not (math.isfinite(T) and T / dt <= MAX_GRID_STEPS):
        takes = f"takes {T:.4g} s" if math.isfinite(T) else "never ends"
        raise PlanError(
            f"the time-optimal plan {takes}, more than {MAX_GRID_STEPS} steps of "
            f"[plan] dt = {dt:g} s: expected higher limits or a larger margin"
        )
    return math.ceil(T / dt - 1e-9)


def ratios_along(path: Path, timing: Any, arm: ArmModel, limits: Limits, dt: float) -> np.ndarray:
    """:func:`limit_ratios` (6, n) at the samples 0, dt, ..., T of ``timing`` along ``path``."""
    n = round(timing.T / dt)
    t = np.arange(n + 1) * (timing.T / n)
    states = (np.stack(x, axis=-1) for x in path.joint(*timing.at(t)))
    return limit_ratios(arm, limits, *states)


def shortest_polynomial(path: Path, profile: str, arm: ArmModel, limits: Limits) -> float:
    """The shortest T [s] of a ``profile`` scaling of ``path`` that keeps to ``limits``.

    Efforts are affine in 1/T² (τ = G + A/T², A the dynamic part at T = 1) and velocities in 1/T,
    so T follows in closed form from the samples of a fine grid of normalised times.

    Raises:
        PlanError: A static load is beyond an effort limit.
    """
    if (fault := static_fault(path, arm, limits)) is not None:
        raise PlanError(f"the path cannot be followed at any speed: {fault}")
    s, ds, dds = time_scaling(profile, np.linspace(0.0, 1.0, CHECK_POINTS))
    q, qd, qdd = (np.stack(x, axis=-1) for x in path.joint(s, ds, dds))
    G = _efforts(arm, q, 0.0 * q, 0.0 * q)
    A = _efforts(arm, q, qd, qdd) - G
    T_velocity = float(np.max(np.abs(qd) / limits.velocity))
    # |G + A x| <= L with x = 1/T²: x <= (L − G) / A where A > 0, (−L − G) / A where A < 0.
    with np.errstate(divide="ignore"):
        bound = np.where(A > 0, (limits.effort - G) / A, (-limits.effort - G) / A)
    x_max = float(np.min(np.where(A != 0, bound, np.inf)))
    return max(T_velocity, 1.0 / math.sqrt(x_max) if x_max > 0 else math.inf)


def active_phases(t: np.ndarray, ratios: np.ndarray) -> list[dict[str, Any]]:
    """The runs of samples with the same active constraints: ``{start, end, active}`` [s]."""
    phases: list[dict[str, Any]] = []
    for k, column in enumerate(ratios.T):
        active = [CONSTRAINTS[i] for i in np.flatnonzero(column >= ACTIVE)]
        if phases and phases[-1]["active"] == active:
            phases[-1]["end"] = float(t[k])
        else:
            phases.append({"start": float(t[k]), "end": float(t[k]), "active": active})
    return phases
