"""Simulations under sampled (zero-order hold) controllers: one, or several integrated together.

The same engine as the sweeps (:mod:`rrp_arm.sim.fixed_step`), and the same bits for a column
in any batch: a scenario run alone, beside other runs, or as the sweep column with the same
start, payload and controller moves the same way.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from rrp_arm._validation import as_vector
from rrp_arm.arm.forest import PayloadForest
from rrp_arm.arm.kinematics import limit_violation
from rrp_arm.arm.model import ArmModel, with_payload
from rrp_arm.control.base import Controller
from rrp_arm.exceptions import ParameterError
from rrp_arm.sim.fixed_step import FixedStepResult, integrate, step_counts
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
    (result,) = simulate_sampled_batch(
        arm, [arm.payload_mass], [(controller, np.array([0]))], q0.reshape(3, 1),
        qd0.reshape(3, 1), t_grid, period,
    )  # fmt: skip
    return result


def simulate_sampled_batch(
    arm: ArmModel,
    payloads: Sequence[float],
    controllers: Sequence[tuple[Controller, np.ndarray]],
    q0: np.ndarray,
    qd0: np.ndarray,
    t_grid: npt.ArrayLike,
    period: float,
) -> list[SimulationResult]:
    """Several sampled simulations integrated together, each as :func:`simulate_sampled`.

    Each column moves by the same operations as it would alone (same bits), so a batch only
    saves the per-step cost of the integrator and the controllers.

    Args:
        arm: The arm's geometry and rods (each column carries its own payload).
        payloads: Payload of each column's simulated arm [kg], shape (n,).
        controllers: Each controller with the columns it drives; every column has one.
        q0: Initial joint positions, shape (3, n).
        qd0: Initial joint velocities, shape (3, n).
        t_grid: Output times [s], uniform, starting at the initial time.
        period: Sample period [s]: a whole multiple or divisor of the output step.

    Returns:
        One result per column; ``wall_s`` is the batch's wall time shared equally.

    Raises:
        ShapeError: q0 or qd0 is not (3, n), or the controllers do not cover each column once.
        ParameterError: The grid is not uniform and increasing, or the period does not fit it.
    """
    t = np.asarray(t_grid, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise ParameterError("t_grid", t.shape, "at least two increasing finite times [s]")
    n, cols = len(t), len(payloads)
    q, qd, tau = np.empty((n, cols, 3)), np.empty((n, cols, 3)), np.empty((n, cols, 3))
    estimates: dict[str, np.ndarray] = {}

    def record(k: int, qs, vs, taus, alive) -> None:
        q[k], qd[k], tau[k] = qs.T, vs.T, taus.T
        for controller, columns in controllers:
            for name, value in controller.estimates().items():
                estimates.setdefault(name, np.full((n, cols), np.nan))[k, columns] = value

    plant = PayloadForest(arm, payloads)
    result = integrate(plant, controllers, q0, qd0, t, period, observe=record)
    h = step_counts(t, period)[0]
    out: list[SimulationResult | None] = [None] * cols
    for controller, columns in controllers:
        names = list(controller.estimates())  # a column has its own controller's estimates only
        for c in columns:
            history = {name: estimates[name][:, c] for name in names}
            sim = (q[:, c], qd[:, c], tau[:, c], history)
            out[c] = _column_result(arm, float(payloads[c]), result, int(c), t, h, *sim)
    return [sim for sim in out if sim is not None]


def _column_result(
    arm: ArmModel,
    payload: float,
    result: FixedStepResult,
    c: int,
    t: np.ndarray,
    h: float,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    estimates: dict[str, np.ndarray],
) -> SimulationResult:
    """Column c of a batch, cut where it stopped, with its status."""
    n = len(t)
    end, status = n, STATUS_COMPLETED
    t_stop = float(result.blowup_time[c])
    nfev = result.evaluations
    if not np.isnan(t_stop):
        nfev = 4 * round((t_stop - float(t[0])) / h)  # the steps this column took
        end = int(np.searchsorted(t, t_stop - 1e-12))  # the samples before the stop
        last = q[max(end - 1, 0)]
        if bool(result.nonfinite[c]):
            status = failure_status(with_payload(arm, payload).model, t_stop, last)
        else:
            status = blowup_status(t_stop)
    if not np.all(np.isfinite(tau[:end])):  # never hand NaN on: a controller returned it
        end = int(np.argmin(np.all(np.isfinite(tau[:end]), axis=1)))
        t_stop = float(t[end])
        status = f"non-finite efforts at t = {t_stop:.4f} s"
    end = max(end, 1)
    crossing = float(result.limit_violation_time[c])
    violation_time: float | None = None
    violation: str | None = None
    if not np.isnan(crossing) and crossing <= t[end - 1] + 1e-12:
        violation_time = crossing
        violation = limit_violation(q[0]) if crossing == 0.0 else None
        violation = violation or describe_limit(int(result.limit_index[c]))
    return SimulationResult(
        t=t[:end].copy(),
        q=q[:end].copy(),
        qd=qd[:end].copy(),
        tau=tau[:end].copy(),
        status=status,
        end_time=float(t[end - 1]) if np.isnan(t_stop) else t_stop,
        nfev=nfev,
        wall_s=result.wall_s / len(result.blowup_time),
        limit_violation_time=violation_time,
        limit_violation=violation,
        estimates={name: history[:end].copy() for name, history in estimates.items()},
    )
