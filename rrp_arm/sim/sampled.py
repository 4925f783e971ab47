"""One simulation under a sampled (zero-order hold) controller: the fixed-step engine at n = 1.

The same engine as the sweeps (:mod:`rrp_arm.sim.fixed_step`), so a scenario run and the sweep
column with the same start, payload and controller give the same motion.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rrp_arm._validation import as_vector
from rrp_arm.arm.forest import PayloadForest
from rrp_arm.arm.kinematics import limit_violation
from rrp_arm.arm.model import ArmModel
from rrp_arm.control.base import Controller
from rrp_arm.exceptions import ParameterError
from rrp_arm.sim.fixed_step import integrate
from rrp_arm.sim.result import (
    STATUS_COMPLETED,
    SimulationResult,
    blowup_status,
    describe_limit,
    failure_status,
)


def simulate_sampled(
    arm: ArmModel,
    controller: Controller,
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    t_grid: npt.ArrayLike,
    period: float,
) -> SimulationResult:
    """Integrate the arm under a controller sampled every ``period`` (RK4, fixed step).

    Args:
        arm: The simulated arm (its payload is the one that moves).
        controller: The controller; a feedback one is held between samples.
        q0: Initial joint positions, shape (3,).
        qd0: Initial joint velocities, shape (3,).
        t_grid: Output times [s], uniform, starting at the initial time.
        period: Sample period [s]: a whole multiple or divisor of the output step.

    Returns:
        The sampled motion, cut where it stopped (blow-up or non-finite accelerations).

    Raises:
        ShapeError: q0 or qd0 is not of shape (3,).
        NonFiniteError: q0 or qd0 holds NaN or infinite values.
        ParameterError: The grid is not uniform and increasing, or the period does not fit it.
    """
    q0 = as_vector(q0, 3, "q0")
    qd0 = as_vector(qd0, 3, "qd0")
    t = np.asarray(t_grid, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise ParameterError("t_grid", t.shape, "at least two increasing finite times [s]")
    n = len(t)
    q, qd, tau = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    estimates: dict[str, np.ndarray] = {}

    def record(k: int, qs, vs, taus, alive) -> None:
        q[k], qd[k], tau[k] = qs[:, 0], vs[:, 0], taus[:, 0]
        for name, value in controller.estimates().items():
            estimates.setdefault(name, np.full(n, np.nan))[k] = value[0]

    result = integrate(
        PayloadForest(arm, [arm.payload_mass]),
        [(controller, np.array([0]))],
        q0.reshape(3, 1),
        qd0.reshape(3, 1),
        t,
        period,
        observe=record,
    )
    end, status = n, STATUS_COMPLETED
    t_stop = float(result.blowup_time[0])
    if not np.isnan(t_stop):
        end = int(np.searchsorted(t, t_stop - 1e-12))  # the samples before the stop
        last = q[max(end - 1, 0)]
        nonfinite = bool(result.nonfinite[0])
        status = failure_status(arm.model, t_stop, last) if nonfinite else blowup_status(t_stop)
    if not np.all(np.isfinite(tau[:end])):  # never hand NaN on: a controller returned it
        end = int(np.argmin(np.all(np.isfinite(tau[:end]), axis=1)))
        t_stop = float(t[end])
        status = f"non-finite efforts at t = {t_stop:.4f} s"
    end = max(end, 1)
    crossing = float(result.limit_violation_time[0])
    violation_time: float | None = None
    violation: str | None = None
    if not np.isnan(crossing) and crossing <= t[end - 1] + 1e-12:
        violation_time = crossing
        violation = limit_violation(q0) if crossing == 0.0 else None
        violation = violation or describe_limit(int(result.limit_index[0]))
    return SimulationResult(
        t=t[:end].copy(),
        q=q[:end],
        qd=qd[:end],
        tau=tau[:end],
        status=status,
        end_time=float(t[end - 1]) if np.isnan(t_stop) else t_stop,
        nfev=result.evaluations,
        wall_s=result.wall_s,
        limit_violation_time=violation_time,
        limit_violation=violation,
        estimates={name: history[:end] for name, history in estimates.items()},
    )
