"""Continuous-time forward dynamics by ``solve_ivp``; the simulated motion of both integrators."""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.integrate import solve_ivp

from rrp_arm._validation import as_real, as_vector
from rrp_arm.arm.closed_form import QD_BLOWUP, UNITS, limit_violation
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER
from rrp_arm.exceptions import ParameterError, ShapeError, UnknownNameError


@dataclass(frozen=True)
class SimulationResult:
    """A forward simulation sampled on the output grid, up to where it ended.

    Attributes:
        t: Times [s], shape (n,).
        q: Joint positions, shape (n, 3).
        qd: Joint velocities, shape (n, 3).
        tau: Efforts applied from those times on [N·m, N·m, N], shape (n, 3).
        stop_reason: Why it stopped before the end of the grid (with the time), or None.
        end_time: Time the integration reached [s].
        nfev: Right-hand-side (state-derivative) evaluations.
        wall_s: Wall time of the integration [s].
        limit_violation_time: First time the state left the joint limits [s], or None.
        limit_violation: Which limit (``"theta2 went below its lower limit -1.5708 rad"``), or None.
        estimates: The controller's estimates per sample, (n,) each (adaptive: ``M_hat`` [kg]).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    stop_reason: str | None
    end_time: float
    nfev: int
    wall_s: float
    limit_violation_time: float | None
    limit_violation: str | None
    estimates: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """Whether the integration reached the end of the grid."""
        return self.stop_reason is None


def motion(
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    *,
    stop_reason: str | None,
    end_time: float,
    nfev: int,
    wall_s: float,
    crossing: tuple[float, str] | None,
    estimates: dict[str, np.ndarray] | None = None,
) -> SimulationResult:
    """A :class:`SimulationResult` of its fields, cut at the first non-finite sample (its status).

    ``crossing`` is the limit-violation time and limit, or None; dropped after the last sample.
    """
    n = len(t)
    finite = np.all(np.isfinite(np.concatenate([q, qd, tau], axis=1)), axis=1)
    if not finite.all():
        first = int(np.argmin(finite))
        n, end_time = max(first, 1), float(t[first])
        state = np.concatenate([q[first], qd[first]])
        what = "efforts" if np.all(np.isfinite(state)) else "state"
        stop_reason = f"non-finite {what} at t = {end_time:.4f} s"
    if crossing is not None and crossing[0] > t[n - 1] + 1e-12:
        crossing = None
    return SimulationResult(
        t=t[:n].copy(),
        q=q[:n].copy(),
        qd=qd[:n].copy(),
        tau=tau[:n].copy(),
        stop_reason=stop_reason,
        end_time=end_time,
        nfev=nfev,
        wall_s=wall_s,
        limit_violation_time=None if crossing is None else crossing[0],
        limit_violation=None if crossing is None else crossing[1],
        estimates={name: values[:n].copy() for name, values in (estimates or {}).items()},
    )


def blowup_status(t: float) -> str:
    """The status of a run stopped by the ‖q̇‖ guard at time t [s]."""
    return f"blow-up at t = {t:.4f} s: |qd| > {QD_BLOWUP:g}"


def failure_status(model: pin.Model, t: float, q: np.ndarray) -> str:
    """The status of a run whose accelerations became non-finite at t [s] and q: H singular?"""
    H = pin.crba(model, model.createData(), np.asarray(q, dtype=float))
    eigenvalues = np.linalg.eigvalsh(0.5 * (H + H.T)) if np.all(np.isfinite(H)) else [np.nan]
    if not eigenvalues[0] > 1e-12 * max(abs(eigenvalues[-1]), 1e-300):
        smallest = f"smallest eigenvalue {eigenvalues[0]:.3g}"
        return f"singular mass matrix at t = {t:.4f} s ({smallest})"
    return f"non-finite accelerations at t = {t:.4f} s"


def describe_limit(index: int) -> str:
    """Which limit a crossing index names: ``2 * joint + (1 if upper else 0)``."""
    joint, upper = divmod(int(index), 2)
    side, bound = (
        ("above its upper", Q_UPPER[joint]) if upper else ("below its lower", Q_LOWER[joint])
    )
    return f"{JOINT_NAMES[joint]} went {side} limit {bound:.6g} {UNITS[joint]}"


METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
"""The ``solve_ivp`` methods :func:`simulate` takes."""

REPORT_METHOD: dict[str, Any] = {"method": "RK45", "rtol": 1e-8, "max_step": 1e-4}
"""The report's integration: ode45 (RK45) at rtol 1e-8 with steps of at most 0.1 ms."""


def _limit_event(i: int, upper: bool) -> Callable[..., float]:
    def event(t: float, x: np.ndarray) -> float:
        return Q_UPPER[i] - x[i] if upper else x[i] - Q_LOWER[i]

    event.direction = -1.0  # type: ignore[attr-defined]  # solve_ivp: only on the way out
    return event


def _blowup(t: float, x: np.ndarray) -> float:
    return QD_BLOWUP - math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])


# solve_ivp reads these attributes of an event function.
_blowup.terminal = True  # type: ignore[attr-defined]
_blowup.direction = -1.0  # type: ignore[attr-defined]
# The guard, then a pair per joint (below lower, above upper): describe_limit's indices.
_EVENTS = [_blowup, *(_limit_event(i, upper) for i in range(3) for upper in (False, True))]


Efforts = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""Efforts [N·m, N·m, N] as a function of time [s] and measured state (q, q̇), each (3,)."""


def interpolated_efforts(t: np.ndarray, tau: np.ndarray) -> Efforts:
    """The report's feed-forward: efforts tau (m, 3) at increasing times t (m,) [s], interpolated.

    They are held outside the samples.
    """
    times, tau = np.asarray(t, dtype=float).tolist(), np.asarray(tau, dtype=float)
    slopes = np.diff(tau, axis=0) / np.diff(times)[:, None]

    def efforts(time: float, *_state: np.ndarray) -> np.ndarray:
        if not times[0] < time < times[-1]:
            return tau[0 if time <= times[0] else -1].copy()
        j = bisect.bisect_right(times, time) - 1
        return slopes[j] * (time - times[j]) + tau[j]

    return efforts


def simulate(
    arm: ArmModel,
    tau: Efforts,
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    t_grid: np.ndarray,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    max_step: float = math.inf,
    effort_limit: npt.ArrayLike | None = None,
) -> SimulationResult:
    """The motion ``q̈ = ABA(q, q̇, τ − b q̇)`` of ``arm`` from (q0, q̇0), each (3,), on t_grid [s].

    ``method`` is one of :data:`METHODS`, ``max_step`` [s] its largest step. The motors clip
    ``tau`` at ``effort_limit`` [N·m, N·m, N] (None: no limit), and the joints' damping b
    (:attr:`ArmModel.damping`) resists their motion; the result records the clipped efforts.

    Raises:
        ShapeError: q0 or qd0 is not of shape (3,), or ``tau`` returns another shape.
        NonFiniteError: q0 or qd0 holds NaN or infinite values.
        ParameterError: The grid is not increasing, a tolerance not in (0, 1), or max_step ≤ 0.
        UnknownNameError: The method is not one of :data:`METHODS`.
    """
    x0 = np.concatenate([as_vector(q0, 3, "q0"), as_vector(qd0, 3, "qd0")])
    t_grid = np.asarray(t_grid, dtype=float)
    if t_grid.ndim != 1 or len(t_grid) < 2 or not np.all(np.isfinite(t_grid)):
        raise ParameterError("t_grid", t_grid.shape, "at least two finite times [s]")
    if not np.all(np.diff(t_grid) > 0):
        raise ParameterError("t_grid", "not increasing", "strictly increasing times [s]")
    for name, value in (("rtol", rtol), ("atol", atol)):
        as_real(name, value, "a tolerance in (0, 1)", gt=0.0, lt=1.0)
    if method not in METHODS:
        raise UnknownNameError("method", method, METHODS)
    if effort_limit is not None:
        effort_limit = as_vector(effort_limit, 3, "effort_limit")
        if not (effort_limit > 0).all():
            raise ParameterError("effort_limit", effort_limit.tolist(), "three limits > 0")
    damping = arm.damping if arm.damping.any() else None
    if not max_step > 0.0:  # NaN fails too; inf is solve_ivp's "no bound"
        raise ParameterError("max_step", max_step, "a largest step > 0 [s]")
    model = arm.model
    data = model.createData()
    options = {"method": method, "rtol": rtol, "atol": atol, "max_step": max_step}
    start = time.perf_counter()

    def effort(t: float, x: np.ndarray) -> np.ndarray:
        e = np.asarray(tau(t, x[:3], x[3:]), dtype=float)
        if e.shape != (3,):
            raise ShapeError("the efforts", (3,), e.shape)
        return e if effort_limit is None else np.clip(e, -effort_limit, effort_limit)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        tau = effort(t, x) if damping is None else effort(t, x) - damping * x[3:]
        qdd = pin.aba(model, data, x[:3], x[3:], tau)
        if not np.isfinite(qdd).all():
            raise _NonFinite(t, x.copy())
        return np.concatenate((x[3:], qdd))

    grid, failure, sol = t_grid, None, None
    for _ in range(3):  # after a failure, integrate again up to the last sample before it
        try:
            # Its error norms overflow at extreme tolerances: it fails, with a message.
            with np.errstate(all="ignore"):
                sol = solve_ivp(
                    rhs, (grid[0], grid[-1]), x0, t_eval=grid, events=_EVENTS, **options
                )
            break
        except _NonFinite as exc:
            failure, sol = failure or exc, None
            grid = t_grid[t_grid < exc.t]
            if len(grid) < 2:
                break
    events: list[np.ndarray] = []
    t_out, y, nfev = t_grid[:1], x0[None, :], 0  # failed at once: the start only
    if sol is not None:
        nfev = int(sol.nfev)
        # A solver that fails at its first step returns its events as plain lists, or none.
        events = [np.asarray(e, dtype=float).ravel() for e in (sol.t_events or [])]
        if len(sol.t):
            t_out, y = np.asarray(sol.t, dtype=float), np.asarray(sol.y).T
    events += [np.empty(0)] * (7 - len(events))
    end_time = float(t_out[-1])
    stop: str | None = None
    if failure is not None:
        stop = failure_status(model, failure.t, failure.x[:3])
    elif events[0].size:
        end_time = float(events[0][0])
        stop = blowup_status(end_time)
    elif sol is not None and sol.status == -1:
        stop = f"solver failure at t = {end_time:.4f} s: {sol.message}"
    with np.errstate(all="ignore"):  # a state that overflowed is cut, not warned about
        applied = np.array([effort(t, x) for t, x in zip(t_out, y, strict=True)]).reshape(-1, 3)
    return motion(
        t_grid[: len(y)],
        y[:, :3],
        y[:, 3:],
        applied,
        stop_reason=stop,
        end_time=end_time,
        nfev=nfev,
        wall_s=time.perf_counter() - start,
        crossing=_first_violation(x0, events[1:]),
    )


@dataclass
class _NonFinite(Exception):
    """ABA returned NaN or infinite accelerations at time t and state x."""

    t: float
    x: np.ndarray


def _first_violation(x0: np.ndarray, t_events: list[np.ndarray]) -> tuple[float, str] | None:
    if (already := limit_violation(x0[:3])) is not None:
        return 0.0, already
    crossings = [(float(times[0]), k) for k, times in enumerate(t_events) if times.size]
    first = min(crossings, default=None)
    return None if first is None else (first[0], describe_limit(first[1]))
