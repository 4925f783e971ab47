"""Fixed-step RK4 on a batch of simulations: sampled feedback, sweeps, and single runs (n = 1).

Every state is a column of one (3, n) array. The step h is the smaller of the output step and the
feedback period, both whole multiples of it. A feedback controller is sampled at the start of
every period and its efforts held through the stages (zero-order hold); a controller without
feedback (the feed-forward) is evaluated at every stage time. The simulated arms are a
:class:`~rrp_arm.arm.forest.PayloadForest`: a few ABA calls per stage advance the whole batch,
however many payloads it holds.

A column whose speed passes :data:`~rrp_arm.sim.result.QD_BLOWUP`, or whose accelerations are
not finite, is frozen at its last state and its time recorded; the others go on undisturbed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rrp_arm._validation import as_real
from rrp_arm.arm.forest import PayloadForest
from rrp_arm.arm.kinematics import LIMIT_TOL
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.control.base import Controller
from rrp_arm.exceptions import ParameterError, ShapeError
from rrp_arm.sim.result import QD_BLOWUP

MAX_STEPS = 1_000_000
"""Most RK4 steps of one motion (1000 s at 1 ms): a bound on the time a run can take."""

TABLE_STEPS = 1000
"""Steps whose stage times the controllers tabulate at once (bounded memory on long motions)."""

Observer = Callable[[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
"""Called as ``observe(k, q, q̇, τ, alive)`` at every output sample k, arrays (3, n) and (n,);
τ is the effort applied from that sample on. Frozen columns keep their last state."""


@dataclass(frozen=True)
class FixedStepResult:
    """How each column of a batch ended.

    Attributes:
        blowup_time: Time a column was frozen [s] (guard or non-finite), NaN if never, (n,).
        nonfinite: Whether it was frozen for non-finite accelerations, (n,).
        limit_violation_time: First time it left the joint limits [s] (linear interpolation
            within the step), NaN if never, (n,).
        limit_index: Which limit, ``2 * joint + upper``, -1 if none, (n,).
        evaluations: State-derivative evaluations per column (4 per step).
        wall_s: Wall time [s].
    """

    blowup_time: np.ndarray
    nonfinite: np.ndarray
    limit_violation_time: np.ndarray
    limit_index: np.ndarray
    evaluations: int
    wall_s: float


def step_counts(t: np.ndarray, period: float) -> tuple[float, int, int]:
    """The RK4 step h [s] and how many steps make one output step and one sample period.

    Raises:
        ParameterError: The grid is not uniform, or the period and the output step are not
            whole multiples of the smaller of them.
    """
    dt = float(t[1] - t[0])
    if not np.allclose(np.diff(t), dt, rtol=1e-9, atol=0.0):
        raise ParameterError("t_grid", "not uniform", "a uniform output grid [s]")
    return sampling_steps(dt, period, float(t[-1] - t[0]))


def sampling_steps(dt: float, period: float, duration: float = 0.0) -> tuple[float, int, int]:
    """The step h = min(dt, period) [s], and the steps per output step and per sample period.

    Args:
        dt: Output step [s].
        period: Sample period [s].
        duration: Length of the motion [s], to bound the number of steps.

    Raises:
        ParameterError: The period is not positive, it and dt are not whole multiples of h, or
            the motion would take more than :data:`MAX_STEPS` steps.
    """
    period = as_real("period", period, "a sample period > 0 [s]", gt=0.0)
    h = min(dt, period)
    if duration and period > duration:
        raise ParameterError(
            "period", period, f"a period no longer than the motion ({duration:g} s)"
        )
    if duration / h > MAX_STEPS:
        raise ParameterError(
            "period", period, f"a period giving at most {MAX_STEPS} RK4 steps over the motion "
            f"({duration / h:.3g})",
        )  # fmt: skip
    per_output, per_sample = round(dt / h), round(period / h)
    if abs(per_output * h - dt) > 1e-9 * dt or abs(per_sample * h - period) > 1e-9 * period:
        raise ParameterError(
            "period", period, f"a whole multiple or divisor of the output step {dt:g} s"
        )
    return h, per_output, per_sample


def integrate(
    plant: PayloadForest,
    controllers: Sequence[tuple[Controller, np.ndarray]],
    q0: np.ndarray,
    qd0: np.ndarray,
    t: np.ndarray,
    period: float,
    observe: Observer | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> FixedStepResult:
    """Integrate a batch over the output grid t with fixed-step RK4.

    Args:
        plant: The simulated arms (one payload per column).
        controllers: Each controller with the columns it drives; every column has exactly one.
        q0: Initial joint positions, shape (3, n).
        qd0: Initial joint velocities, shape (3, n).
        t: Output times [s], uniform, shape (T,).
        period: Sample period of the feedback controllers [s].
        observe: Called at every output sample (see :data:`Observer`).
        progress: Called as ``progress(step, steps)`` now and then, and at the end.

    Returns:
        How each column ended.

    Raises:
        ShapeError: q0 or qd0 is not (3, n), or the controllers do not cover each column once.
        ParameterError: The grid or the period (see :func:`step_counts`).
    """
    n = plant.n
    for name, x in (("q0", q0), ("qd0", qd0)):
        if x.shape != (3, n):
            raise ShapeError(name, (3, n), x.shape)
    owner = np.concatenate([cols for _, cols in controllers]) if controllers else np.empty(0)
    if sorted(owner.tolist()) != list(range(n)):
        raise ShapeError("controller columns", (n,), owner.shape)
    h, per_output, per_sample = step_counts(t, period)
    t0 = float(t[0])
    # Contiguous columns as slices: a controller then reads views of the state, not copies.
    sampled = [(c, _as_slice(cols)) for c, cols in controllers if c.feedback]
    continuous = [(c, _as_slice(cols)) for c, cols in controllers if not c.feedback]
    for c, cols in controllers:
        c.reset(len(cols))

    # The state as one (6, n) array, q over q̇: RK4 then takes half as many numpy calls, and
    # each element goes through the same operations (the same bits) as with q and q̇ apart.
    x = np.concatenate([q0, qd0]).astype(float)
    q, v = x[:3], x[3:]
    alive = np.ones(n, dtype=bool)
    everyone_alive = True
    blowup = np.full(n, np.nan)
    nonfinite = np.zeros(n, dtype=bool)
    violation = np.full(n, np.nan)
    limit_index = np.full(n, -1)
    pending = _first_crossing(violation, limit_index, None, q, t0, 0.0, None)
    held = np.zeros((3, n))
    steps = (len(t) - 1) * per_output

    held_time = math.nan  # the stage time the continuous columns of `held` are for

    def efforts(time_s: float, qs: np.ndarray, vs: np.ndarray) -> np.ndarray:
        # The continuous controllers' columns of `held` take this stage's efforts (no sampled
        # controller owns them): read before the next call changes it. Their efforts depend
        # on time only, and the two middle stages, and a step's end and the next step's start,
        # share a time: half of the calls would give what `held` has.
        nonlocal held_time
        if time_s != held_time:
            for c, part in continuous:
                held[:, part] = c.efforts(time_s, qs[:, part], vs[:, part])
            held_time = time_s
        return held

    def derivative(state: np.ndarray, time_s: float) -> np.ndarray:
        qs, vs = state[:3], state[3:]
        return np.concatenate([vs, plant.aba(qs, vs, efforts(time_s, qs, vs))])

    start = time.perf_counter()
    try:
        for j in range(steps + 1):
            t_j = t0 + j * h
            if j % TABLE_STEPS == 0:
                stage_times = _stage_times(t0, h, j, min(j + TABLE_STEPS, steps))
                for c, _ in controllers:
                    c.tabulate(stage_times)
            if j % per_sample == 0:
                for c, part in sampled:
                    held[:, part] = c.efforts(t_j, q[:, part], v[:, part])
            tau1 = efforts(t_j, q, v)
            if observe is not None and j % per_output == 0:
                observe(j // per_output, q, v, tau1, alive)
            if j == steps:
                break
            with np.errstate(invalid="ignore", over="ignore"):
                k1 = np.concatenate([v, plant.aba(q, v, tau1)])
                k2 = derivative(x + 0.5 * h * k1, t_j + 0.5 * h)
                k3 = derivative(x + 0.5 * h * k2, t_j + 0.5 * h)
                k4 = derivative(x + h * k3, t0 + (j + 1) * h)  # the next step's t_j, to the bit
                x_new = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                fine = everyone_alive and _all_within(x_new)  # its sum may overflow: no warning
            if fine:
                x = x_new
            else:
                with np.errstate(invalid="ignore", over="ignore"):
                    speed = np.sqrt(np.sum(x_new[3:] ** 2, axis=0))
                finite = np.all(np.isfinite(x_new[:3]), axis=0) & np.isfinite(speed)
                bad = alive & ~(finite & (speed <= QD_BLOWUP))
                blowup[bad] = t0 + (j + 1) * h
                nonfinite |= bad & ~finite
                alive &= ~bad
                everyone_alive = False
                x = np.where(alive, x_new, x)
            q_prev = q
            q, v = x[:3], x[3:]
            pending = _first_crossing(violation, limit_index, q_prev, q, t_j, h, pending)
            if progress is not None and (j + 1) % 200 == 0:
                progress(j + 1, steps)
            if not alive.any():  # every column frozen: the rest of the grid holds their last state
                if observe is not None:
                    for k in range(j // per_output + 1, len(t)):
                        observe(k, q, v, held, alive)
                steps = j + 1
                break
    finally:  # the tables serve this run only: they must not outlive it
        for c, _ in controllers:
            c.forget_tables()
    wall_s = time.perf_counter() - start
    if progress is not None:
        progress(steps, steps)
    return FixedStepResult(blowup, nonfinite, violation, limit_index, 4 * steps, wall_s)


_LOWER, _UPPER = Q_LOWER[:, None] - LIMIT_TOL, Q_UPPER[:, None] + LIMIT_TOL
# Inside these, a column is surely within its limits (a margin of 1e-9 of the range against
# rounding): the common case, checked in four numpy calls.
_CENTRE = 0.5 * (_LOWER + _UPPER)
_HALF_RANGE = 0.5 * (_UPPER - _LOWER) * (1.0 - 1e-9)
# A speed below this on every joint is below QD_BLOWUP in norm (√3 joints), with a margin.
_SAFE_JOINT_SPEED = QD_BLOWUP / math.sqrt(3.0) * (1.0 - 1e-9)


def _all_within(x: np.ndarray) -> bool:
    """Whether every column of a (6, n) state is surely finite and slower than QD_BLOWUP.

    The common case in few numpy calls (this runs at every step); False sends the step to the
    exact test, which then finds which columns, if any, to freeze. NaN fails both comparisons.
    A non-finite q comes with a non-finite q̇ (RK4 gives q from stage velocities, which come
    from accelerations that would make q̇ non-finite too), but it is checked anyway: the sum
    of q is not finite when any q is not.
    """
    if x.shape[1] == 0:
        return True
    return bool(np.abs(x[3:]).max() <= _SAFE_JOINT_SPEED) and math.isfinite(x[:3].sum())


def _stage_times(t0: float, h: float, first: int, last: int) -> np.ndarray:
    """The times [s] :func:`integrate` evaluates efforts at in steps first to last, as it does."""
    starts = [t0 + j * h for j in range(first, last + 1)]
    return np.array(starts + [t_j + 0.5 * h for t_j in starts[:-1]])


def _as_slice(cols: np.ndarray) -> slice | np.ndarray:
    """The columns as a slice when they are contiguous and increasing, else as they are."""
    if len(cols) and np.array_equal(cols, np.arange(cols[0], cols[0] + len(cols))):
        return slice(int(cols[0]), int(cols[0]) + len(cols))
    return cols


def _first_crossing(
    first: np.ndarray,
    index: np.ndarray,
    q_prev: np.ndarray | None,
    q: np.ndarray,
    t_prev: float,
    h: float,
    pending: np.ndarray | None,
) -> np.ndarray | None:
    """Record, for columns not yet out, the first crossing of a joint limit in this step.

    ``pending`` holds the columns not yet out (None: every column); the new one is returned.
    Once a column is out it stays outside the quick check, which would otherwise fail at every
    step after the first crossing (an open loop leaves its limits early and stays out).
    """
    lower, upper = _LOWER, _UPPER
    # Most steps cross nothing: find that out in few calls (q < lower is margin < 0 below).
    watched = q if pending is None else q[:, pending]
    if watched.shape[1] == 0 or bool((np.abs(watched - _CENTRE) <= _HALF_RANGE).all()):
        return pending
    if not np.any(((q < lower) | (q > upper)).any(axis=0) & np.isnan(first)):
        return pending
    # Margins per bound, rows 2i (lower) and 2i + 1 (upper); negative is outside.
    margin = np.stack([q - lower, upper - q], axis=1).reshape(6, -1)
    outside = (margin < 0) & np.isnan(first)[None, :]
    if q_prev is None:
        frac = np.where(outside, 0.0, np.inf)
    else:
        before = np.stack([q_prev - lower, upper - q_prev], axis=1).reshape(6, -1)
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(outside, before / (before - margin), np.inf)
        frac = np.clip(frac, 0.0, 1.0, where=outside, out=frac)
    cols = np.flatnonzero(outside.any(axis=0))
    k = np.argmin(frac[:, cols], axis=0)
    first[cols] = t_prev + h * frac[k, cols]
    index[cols] = k
    return np.flatnonzero(np.isnan(first))
