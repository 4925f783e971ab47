"""Forward dynamics in continuous time: integrate ABA under given efforts with ``solve_ivp``.

For the open loop (the feed-forward, evaluated exactly at every solver time) and for feedback
evaluated continuously. Sampled feedback runs on the fixed-step engine instead
(:func:`rrp_arm.sim.sampled.simulate_sampled`).

The arm has no joint stops: the simulation goes on through the joint limits and records the first
time it leaves them. It ends early, cleanly and with a status, when the joint speed passes a
blow-up guard or the solver fails; the outputs never hold NaN.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.integrate import solve_ivp

from rrp_arm._validation import as_real, as_vector
from rrp_arm.arm.kinematics import limit_violation
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.control.base import Controller
from rrp_arm.exceptions import ParameterError
from rrp_arm.sim.result import (
    QD_BLOWUP,
    STATUS_COMPLETED,
    SimulationResult,
    blowup_status,
    describe_limit,
    failure_status,
)

REPORT_METHOD: dict[str, Any] = {"method": "RK45", "rtol": 1e-8, "max_step": 1e-4}
"""The report's integration: ode45 (RK45) at rtol 1e-8 with steps of at most 0.1 ms."""


def _limit_events() -> list[Callable[..., float]]:
    events: list[Callable[..., float]] = []
    for i in range(3):

        def below(t: float, x: np.ndarray, i: int = i) -> float:
            return x[i] - Q_LOWER[i]

        def above(t: float, x: np.ndarray, i: int = i) -> float:
            return Q_UPPER[i] - x[i]

        for event in (below, above):
            # solve_ivp reads the direction of an event function: only on the way out.
            event.direction = -1.0  # type: ignore[attr-defined]
            events.append(event)
    return events


def _blowup(t: float, x: np.ndarray) -> float:
    return QD_BLOWUP - math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])


# solve_ivp reads these attributes of an event function.
_blowup.terminal = True  # type: ignore[attr-defined]
_blowup.direction = -1.0  # type: ignore[attr-defined]


Efforts = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""Efforts [N·m, N·m, N] as a function of time [s] and measured state (q, q̇), each (3,)."""


def efforts_of(controller: Controller) -> Efforts:
    """A controller (on batches) as efforts of one state, for :func:`simulate`."""

    def tau(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return controller.efforts(t, q.reshape(3, 1), qd.reshape(3, 1))[:, 0]

    return tau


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
) -> SimulationResult:
    """Integrate ``q̈ = ABA(q, q̇, τ)`` from (q0, q̇0) over the grid.

    Args:
        arm: The simulated arm (its payload is the one that moves).
        tau: Efforts from time and state; a feed-forward ignores the state.
        q0: Initial joint positions, shape (3,).
        qd0: Initial joint velocities, shape (3,).
        t_grid: Output times [s], increasing, starting at the initial time.
        rtol: Relative tolerance.
        atol: Absolute tolerance.
        method: A ``solve_ivp`` method (DOP853: 8th order, the cheapest at tight tolerances).
        max_step: Largest step [s].

    Returns:
        The sampled motion, with its status and cost.

    Raises:
        ShapeError: q0 or qd0 is not of shape (3,).
        NonFiniteError: q0 or qd0 holds NaN or infinite values.
        ParameterError: The grid is not increasing, or a tolerance is outside (0, 1).
    """
    x0 = np.concatenate([as_vector(q0, 3, "q0"), as_vector(qd0, 3, "qd0")])
    t_grid = np.asarray(t_grid, dtype=float)
    if t_grid.ndim != 1 or len(t_grid) < 2 or not np.all(np.isfinite(t_grid)):
        raise ParameterError("t_grid", t_grid.shape, "at least two finite times [s]")
    if not np.all(np.diff(t_grid) > 0):
        raise ParameterError("t_grid", "not increasing", "strictly increasing times [s]")
    for name, value in (("rtol", rtol), ("atol", atol)):
        as_real(name, value, "a tolerance in (0, 1)", gt=0.0, lt=1.0)
    model = arm.model
    data = model.createData()
    options = {"method": method, "rtol": rtol, "atol": atol, "max_step": max_step}
    start = time.perf_counter()

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return _derivative(model, data, t, x, tau(t, x[:3], x[3:]))

    grid, failure, sol = t_grid, None, None
    for _ in range(3):  # after a failure, integrate again up to the last sample before it
        try:
            sol = solve_ivp(
                rhs, (float(grid[0]), float(grid[-1])), x0, t_eval=grid,
                events=[_blowup, *_limit_events()], **options,
            )  # fmt: skip
            break
        except _NonFinite as exc:
            failure, sol = failure or exc, None
            grid = t_grid[t_grid < exc.t]
            if len(grid) < 2:
                break
    pieces = _Pieces.from_solution(sol, x0, float(t_grid[0]))
    if failure is not None:
        pieces.failure = failure.describe(model)
    applied = np.array([tau(t, y[:3], y[3:]) for t, y in zip(pieces.t, pieces.y, strict=True)])
    wall_s = time.perf_counter() - start
    return _result(x0, t_grid, pieces, applied.reshape(-1, 3), wall_s)


class _NonFinite(Exception):
    """ABA returned NaN or infinite accelerations (a singular mass matrix, or worse)."""

    def __init__(self, t: float, x: np.ndarray) -> None:
        super().__init__(t)
        self.t = t
        self.x = x.copy()

    def describe(self, model: pin.Model) -> str:
        """The status: which failure, at what time."""
        return failure_status(model, self.t, self.x[:3])


def _derivative(model, data, t: float, x: np.ndarray, effort: np.ndarray) -> np.ndarray:
    qdd = pin.aba(model, data, x[:3], x[3:], effort)
    if not np.isfinite(qdd).all():
        raise _NonFinite(t, x)
    return np.concatenate((x[3:], qdd))


@dataclass
class _Pieces:
    """What one or several ``solve_ivp`` calls produced, merged."""

    t: np.ndarray
    y: np.ndarray  # (n, 6) on the output grid
    nfev: int
    status: int  # solve_ivp's: 0 completed, 1 terminal event (blow-up), -1 failure
    message: str
    end_time: float
    blowup_time: float | None
    limit_events: list[np.ndarray]
    failure: str | None = None

    @classmethod
    def from_solution(cls, sol, x0: np.ndarray, t0: float) -> _Pieces:
        if sol is None:  # failed at the first step: only the initial state
            return cls(np.array([t0]), x0[None, :], 0, -1, "", t0, None, [np.empty(0)] * 6)
        # A solver that failed at its first step returns its events as plain lists, or none.
        events = [np.asarray(e, dtype=float).ravel() for e in (sol.t_events or [])]
        events += [np.empty(0)] * (7 - len(events))
        blowup = float(events[0][0]) if events[0].size else None
        end = float(sol.t[-1]) if sol.t.size else t0
        return cls(
            sol.t, sol.y.T, int(sol.nfev), int(sol.status), str(sol.message),
            blowup if blowup is not None else end, blowup, events[1:],
        )  # fmt: skip


def _result(
    x0: np.ndarray, t_grid: np.ndarray, pieces: _Pieces, applied: np.ndarray, wall_s: float
) -> SimulationResult:
    y = pieces.y
    end_time = pieces.end_time
    if pieces.failure is not None:
        status = pieces.failure
    elif pieces.blowup_time is not None:
        status = blowup_status(pieces.blowup_time)
    elif pieces.status == -1:
        status = f"solver failure at t = {end_time:.4f} s: {pieces.message}"
    else:
        status = STATUS_COMPLETED
    finite = np.all(np.isfinite(y), axis=1) & np.all(np.isfinite(applied[: len(y)]), axis=1)
    if not np.all(finite):  # never hand NaN on: cut at the first bad sample
        first_bad = int(np.argmin(finite))
        y = y[:first_bad]
        end_time = float(t_grid[first_bad])
        status = f"non-finite state at t = {end_time:.4f} s"
    violation_time, violation = _first_violation(x0, pieces.limit_events)
    n = len(y)
    return SimulationResult(
        t=np.asarray(t_grid[:n], dtype=float),
        q=y[:, :3].copy(),
        qd=y[:, 3:].copy(),
        tau=applied[:n].copy(),
        status=status,
        end_time=end_time,
        nfev=pieces.nfev,
        wall_s=wall_s,
        limit_violation_time=violation_time,
        limit_violation=violation,
    )


def _first_violation(x0: np.ndarray, t_events: list[np.ndarray]) -> tuple[float | None, str | None]:
    already = limit_violation(x0[:3])
    if already is not None:
        return 0.0, already
    # Events come in pairs per joint, (below lower, above upper), as _limit_events makes them.
    crossings = [(float(times[0]), k) for k, times in enumerate(t_events) if times.size]
    if not crossings:
        return None, None
    t_first, k = min(crossings)
    return t_first, describe_limit(k)
