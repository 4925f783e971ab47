"""Forward dynamics: integrate ABA under given efforts with scipy's ``solve_ivp``.

The arm has no joint stops: the simulation goes on through the joint limits and records the first
time it leaves them. It ends early, cleanly and with a status, when the joint speed passes a
blow-up guard or the solver fails; the outputs never hold NaN.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.integrate import solve_ivp

from rrp_arm.kinematics import UNITS, limit_violation
from rrp_arm.model import ArmModel
from rrp_arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER

QD_BLOWUP = 1e3
"""Blow-up guard on ‖q̇‖ [rad/s, m/s mixed]: far above anything a 2 s motion of this arm reaches
with bounded efforts; past it the run is reported as blown up rather than integrated on."""

REPORT_METHOD = {"method": "RK45", "rtol": 1e-8, "max_step": 1e-4}
"""The report's integration: ode45 (RK45) at rtol 1e-8 with steps of at most 0.1 ms."""

STATUS_COMPLETED = "completed"


@dataclass(frozen=True)
class SimulationResult:
    """A forward simulation sampled on the output grid, up to where it ended.

    Attributes:
        t: Times [s], shape (n,).
        q: Joint positions, shape (n, 3).
        qd: Joint velocities, shape (n, 3).
        status: ``"completed"``, or why it stopped early (with the time).
        end_time: Time the integration reached [s].
        nfev: Right-hand-side evaluations.
        wall_s: Wall time of the integration [s].
        limit_violation_time: First time the state left the joint limits [s], or None.
        limit_violation: Which limit, e.g. ``"theta2 went below its lower limit -1.5708 rad"``,
            or None.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    status: str
    end_time: float
    nfev: int
    wall_s: float
    limit_violation_time: float | None
    limit_violation: str | None

    @property
    def completed(self) -> bool:
        """Whether the integration reached the end of the grid."""
        return self.status == STATUS_COMPLETED


def _limit_events() -> list[Callable[[float, np.ndarray], float]]:
    events = []
    for i in range(3):

        def below(t: float, x: np.ndarray, i: int = i) -> float:
            return x[i] - Q_LOWER[i]

        def above(t: float, x: np.ndarray, i: int = i) -> float:
            return Q_UPPER[i] - x[i]

        for event in (below, above):
            event.direction = -1.0  # only on the way out
            events.append(event)
    return events


def _blowup(t: float, x: np.ndarray) -> float:
    return QD_BLOWUP - math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])


_blowup.terminal = True
_blowup.direction = -1.0


def simulate(
    arm: ArmModel,
    tau: Callable[[float], np.ndarray],
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    t_grid: np.ndarray,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    max_step: float = math.inf,
) -> SimulationResult:
    """Integrate ``q̈ = ABA(q, q̇, τ(t))`` from (q0, q̇0) over the grid.

    Args:
        arm: The simulated arm (its payload is the one that moves).
        tau: Efforts as a function of time [N·m, N·m, N].
        q0: Initial joint positions, shape (3,).
        qd0: Initial joint velocities, shape (3,).
        t_grid: Output times [s], increasing, starting at the initial time.
        rtol: Relative tolerance.
        atol: Absolute tolerance.
        method: A ``solve_ivp`` method (DOP853: 8th order, the cheapest at tight tolerances).
        max_step: Largest step [s].

    Returns:
        The sampled motion, with its status and cost.
    """
    model = arm.model
    data = model.createData()

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        qdd = pin.aba(model, data, x[:3], x[3:], tau(t))
        return np.concatenate((x[3:], qdd))

    x0 = np.concatenate([np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float)])
    events = [_blowup, *_limit_events()]
    start = time.perf_counter()
    sol = solve_ivp(
        rhs,
        (float(t_grid[0]), float(t_grid[-1])),
        x0,
        method=method,
        t_eval=t_grid,
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        events=events,
    )
    wall_s = time.perf_counter() - start

    y = sol.y.T
    end_time = float(sol.t[-1]) if sol.t.size else float(t_grid[0])
    if sol.status == 1:
        status = f"blow-up at t = {float(sol.t_events[0][0]):.4f} s: |qd| > {QD_BLOWUP:g}"
        end_time = float(sol.t_events[0][0])
    elif sol.status == -1:
        status = f"solver failure at t = {end_time:.4f} s: {sol.message}"
    else:
        status = STATUS_COMPLETED
    finite = np.all(np.isfinite(y), axis=1)
    if not np.all(finite):  # never hand NaN on: cut at the first bad sample
        first_bad = int(np.argmin(finite))
        y = y[:first_bad]
        end_time = float(sol.t[first_bad])
        status = f"non-finite state at t = {end_time:.4f} s"

    violation_time, violation = _first_violation(x0, sol.t_events[1:])
    return SimulationResult(
        t=np.asarray(t_grid[: len(y)], dtype=float),
        q=y[:, :3].copy(),
        qd=y[:, 3:].copy(),
        status=status,
        end_time=end_time,
        nfev=int(sol.nfev),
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
    joint, upper = divmod(k, 2)
    side, bound = (
        ("above its upper", Q_UPPER[joint]) if upper else ("below its lower", Q_LOWER[joint])
    )
    return t_first, f"{JOINT_NAMES[joint]} went {side} limit {bound:.6g} {UNITS[joint]}"
