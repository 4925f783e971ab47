"""Continuous-time forward dynamics by ``solve_ivp``, with each contact located exactly."""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from rrp_arm._validation import as_real, as_vector
from rrp_arm.arm.closed_form import limit_violation
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.exceptions import ParameterError, ShapeError, UnknownNameError
from rrp_arm.sim.contact import MAX_CONTACTS, Contact, HeldState, Joints, held_accelerations
from rrp_arm.sim.phases import first_phase, phase_events, transition
from rrp_arm.sim.pieces import solve
from rrp_arm.sim.result import (
    SimulationResult,
    blowup_status,
    describe_contact,
    describe_limit,
    failure_status,
    motion,
)

METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
"""The ``solve_ivp`` methods :func:`simulate` takes."""

REPORT_METHOD: dict[str, Any] = {"method": "RK45", "rtol": 1e-8, "max_step": 1e-4}
"""The report's integration: ode45 (RK45) at rtol 1e-8 with steps of at most 0.1 ms."""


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
    stops: bool = False,
    restitution: float = 0.0,
    breaks: npt.ArrayLike = (),
) -> SimulationResult:
    """The motion ``H q̈ + C q̇ + G = τ − b q̇ + τ_F`` of ``arm`` from (q0, q̇0), each (3,), on t_grid.

    ``method`` is one of :data:`METHODS`, ``max_step`` [s] its largest step. The motors clip
    ``tau`` at ``effort_limit`` [N·m, N·m, N] (None: no limit); the joints' damping b and
    Coulomb friction F (:attr:`ArmModel.damping`, :attr:`ArmModel.friction`) resist their motion,
    friction holding a joint at rest while the load on it stays below F. With ``stops``, a joint
    reaching its limit stops there: each contact is located by the solver's event search, the
    impact is an impulse through the joint-space inertia (rebound ``restitution`` × the impact
    speed), and a joint stays on its stop until the load pulls it away (docs/hardware.md).
    The result records the clipped efforts of the motors. The solver restarts at each of
    ``breaks`` [s], times at which ``tau`` may jump (a time-optimal plan's stages).

    Raises:
        ShapeError: q0 or qd0 is not of shape (3,), or ``tau`` returns another shape.
        NonFiniteError: q0 or qd0 holds NaN or infinite values.
        ParameterError: The grid is not increasing, a tolerance not in (0, 1), max_step ≤ 0, the
            restitution not in [0, 1], or with stops a start beyond a joint limit.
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
    as_real("restitution", restitution, "a restitution in [0, 1]", ge=0.0, le=1.0)
    if stops and (outside := limit_violation(x0[:3])) is not None:
        raise ParameterError("q0", x0[:3].tolist(), f"a start within the joint limits ({outside})")
    damping = arm.damping if arm.damping.any() else None
    breaks = np.sort(np.asarray(breaks, dtype=float).ravel())
    if not max_step > 0.0:  # NaN fails too; inf is solve_ivp's "no bound"
        raise ParameterError("max_step", max_step, "a largest step > 0 [s]")
    model = arm.model
    data = model.createData()
    arm_dynamics = _OneColumn(model)
    options = {"method": method, "rtol": rtol, "atol": atol, "max_step": max_step}
    joints = Joints.of(Q_LOWER, Q_UPPER, arm.friction, stops, restitution)
    held = HeldState(joints, x0[:3, None], x0[3:, None]) if joints.active else None
    start = time.perf_counter()

    def effort(t: float, x: np.ndarray) -> np.ndarray:
        e = np.asarray(tau(t, x[:3], x[3:]), dtype=float)
        if e.shape != (3,):
            raise ShapeError("the efforts", (3,), e.shape)
        return e if effort_limit is None else np.clip(e, -effort_limit, effort_limit)

    def net(t: float, x: np.ndarray) -> np.ndarray:
        """The efforts (3,) on the joints but the stops': motors, damping, sliding friction."""
        e = effort(t, x) if damping is None else effort(t, x) - damping * x[3:]
        friction = None if held is None else held.friction_effort()
        return e if friction is None else e + friction[:, 0]

    def accelerations(t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q̈ at (t, x) and the efforts holding the held joints (zero when none is)."""
        if held is None or not held.held.any():
            qdd, f = pin.aba(model, data, x[:3], x[3:], net(t, x)), np.zeros(3)
        else:
            columns = x[:3, None], x[3:, None], net(t, x)[:, None]
            qdd, f = (a[:, 0] for a in held_accelerations(arm_dynamics, *columns, held.held))
        return qdd, f

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[3:], accelerations(t, x)[0]))

    pieces_t, pieces_y = [], []
    crossings: list[list[float]] = [[] for _ in range(6)]
    t_now, x, nfev, stop, failure, end_time = float(t_grid[0]), x0.copy(), 0, None, None, t_grid[0]
    contacts: list[Contact] = [] if held is None else first_phase(held, t_now, x, net, arm_dynamics)
    grid, fine = t_grid, False  # fine: steps of at most one sample, up to the grid's end
    dt = float(np.min(np.diff(t_grid)))
    for _ in range(MAX_CONTACTS + 1):
        events, kinds = phase_events(joints, held, accelerations)
        step = {"max_step": min(max_step, dt)} if fine else {}
        sol, failure = solve(rhs, t_now, x, grid, events, options | step, breaks)
        if sol is None:
            break
        nfev += int(sol.nfev)
        t_piece, y_piece = np.asarray(sol.t, dtype=float), np.asarray(sol.y).T.reshape(-1, 6)
        if stops and not fine and (k := _first_outside(y_piece, held)) is not None:
            # A stop met and left inside one solver step: no event saw it. Again from the
            # sample before, in steps of at most one sample up to the one outside.
            if k:
                pieces_t.append(t_piece[:k])
                pieces_y.append(y_piece[:k])
                t_now, x = float(t_piece[k - 1]), y_piece[k - 1].copy()
            grid, fine = t_grid[(t_grid > t_now) & (t_grid <= t_piece[k])], True
            continue
        if len(t_piece):
            pieces_t.append(t_piece)
            pieces_y.append(y_piece)
        end_time = float(sol.t[-1]) if len(sol.t) else t_now
        # A solver that fails at its first step returns its events as plain lists, or none.
        times = [np.asarray(e, dtype=float).ravel() for e in (sol.t_events or [])]
        times += [np.empty(0)] * (len(kinds) - len(times))
        for (kind, *what), at in zip(kinds, times, strict=True):
            if kind == "crossing" and at.size:
                crossings[what[0]].append(float(at[0]))
        fired = [k for k, (kind, *_) in enumerate(kinds) if kind != "crossing" and times[k].size]
        if failure is None and sol.status != -1 and not fired and fine and end_time < t_grid[-1]:
            t_now, x, fine = end_time, y_piece[-1].copy(), False  # past it: the usual steps
            grid = t_grid[t_grid > t_now]
            continue
        if failure is not None or sol.status == -1 or not fired:
            if failure is None and sol.status == -1:
                stop = f"solver failure at t = {end_time:.4f} s: {sol.message}"
            break
        k = fired[0]
        t_now, x = float(times[k][0]), np.asarray(sol.y_events[k][0], dtype=float).copy()
        end_time = t_now
        if kinds[k][0] == "blowup":
            stop = blowup_status(t_now)
            break
        assert held is not None  # only the hardware's events get here
        contact = transition(held, kinds[k], t_now, x, net, arm_dynamics)
        if contact is not None:
            contacts.append(contact)
        grid, fine = t_grid[t_grid > t_now], False
        if not len(grid):
            break
    else:
        stop = f"more than {MAX_CONTACTS} contact events by t = {t_now:.4f} s"
    if failure is not None:
        stop = failure_status(model, failure.t, failure.x[:3])
    t_out = np.concatenate(pieces_t) if pieces_t else t_grid[:1]  # failed at once: the start
    y = np.concatenate(pieces_y) if pieces_y else x0[None, :]
    with np.errstate(all="ignore"):  # a state that overflowed is cut, not warned about
        applied = np.array([effort(t, s) for t, s in zip(t_out, y, strict=True)]).reshape(-1, 3)
    crossing = _first_violation(x0, [np.array(c) for c in crossings])
    if contacts:
        crossing = (contacts[0].t, describe_contact(contacts[0]))
    return motion(
        t_grid[: len(y)],
        y[:, :3],
        y[:, 3:],
        applied,
        stop_reason=stop,
        end_time=end_time,
        nfev=nfev,
        wall_s=time.perf_counter() - start,
        crossing=crossing,
        contacts=contacts,
    )


def _first_outside(y: np.ndarray, held: HeldState | None) -> int | None:
    """The first sample of states y (m, 6) beyond a stop by more than 1e-9, or None."""
    assert held is not None  # with stops
    q = y[:, :3]
    outside = (q < held.joints.lower[:, 0] - 1e-9) | (q > held.joints.upper[:, 0] + 1e-9)
    rows = np.flatnonzero(outside.any(axis=1))
    return int(rows[0]) if rows.size else None


def _first_violation(x0: np.ndarray, t_events: list[np.ndarray]) -> tuple[float, str] | None:
    if (already := limit_violation(x0[:3])) is not None:
        return 0.0, already
    crossings = [(float(times[0]), k) for k, times in enumerate(t_events) if times.size]
    first = min(crossings, default=None)
    return None if first is None else (first[0], describe_limit(first[1]))


class _OneColumn:
    """One model's dynamics on batches of one column, as :mod:`rrp_arm.sim.contact` takes them."""

    def __init__(self, model: pin.Model) -> None:
        self.model, self.data = model, model.createData()

    def aba(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        return pin.aba(self.model, self.data, q[:, 0], v[:, 0], tau[:, 0])[:, None]

    def rnea(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        return pin.rnea(self.model, self.data, q[:, 0], v[:, 0], a[:, 0])[:, None]
