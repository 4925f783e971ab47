"""Fixed-step RK4 on a batch of simulations, each a column of one array of states."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rrp_arm._validation import as_real
from rrp_arm.arm.closed_form import LIMIT_TOL, QD_BLOWUP
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.control.base import Controller
from rrp_arm.exceptions import ParameterError, ShapeError
from rrp_arm.motion.plan import Plan
from rrp_arm.sim.contact import (
    REST_SPEED,
    Contact,
    HeldState,
    held_accelerations,
    settled_accelerations,
)
from rrp_arm.sim.plant import PayloadPlant

MAX_STEPS = 1_000_000
"""Most RK4 steps of one motion (1000 s at 1 ms): a bound on the time a run can take."""

CHUNK_STEPS = 1000
"""Steps whose stage times the plan is evaluated at together (bounded memory on long motions)."""

Observer = Callable[[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]
"""``observe(k, q, q̇, τ, alive)`` at output sample k, arrays (3, n) and (n,); τ is applied from
that sample on, and a frozen column keeps its last state."""


@dataclass(frozen=True)
class FixedStepResult:
    """How each column of a batch ended.

    Attributes:
        blowup_time: Time a column was frozen [s] (guard or non-finite), NaN if never, (n,).
        nonfinite: Whether it was frozen for non-finite accelerations, (n,).
        limit_violation_time: First time it left the joint limits [s], NaN if never, (n,).
        limit_index: Which limit, ``2 * joint + upper``, -1 if none, (n,).
        evaluations: State-derivative evaluations per column (4 per step).
        wall_s: Wall time [s].
        contacts: Each column's impacts on the stops, in time order.
    """

    blowup_time: np.ndarray
    nonfinite: np.ndarray
    limit_violation_time: np.ndarray
    limit_index: np.ndarray
    evaluations: int
    wall_s: float
    contacts: list[list[Contact]]


def step_counts(t: np.ndarray, period: float) -> tuple[float, int, int]:
    """:func:`sampling_steps` on the output grid t [s], refused unless it is uniform."""
    dt = float(t[1] - t[0])
    if not np.allclose(np.diff(t), dt, rtol=1e-9, atol=0.0):
        raise ParameterError("t_grid", "not uniform", "a uniform output grid [s]")
    return sampling_steps(dt, period, float(t[-1] - t[0]))


def sampling_steps(dt: float, period: float, duration: float) -> tuple[float, int, int]:
    """The RK4 step h = min(dt, period) [s], the steps per output step and per sample period.

    Raises:
        ParameterError: The period does not fit dt or the ``duration`` [s], or needs too many steps.
    """
    period = as_real("period", period, "a sample period > 0 [s]", gt=0.0)
    h = min(dt, period)
    if period > duration:
        raise ParameterError(
            "period", period, f"a period no longer than the motion ({duration:g} s)"
        )
    if duration / h > MAX_STEPS:
        raise ParameterError(
            "period",
            period,
            f"a period giving at most {MAX_STEPS} RK4 steps over the motion ({duration / h:.3g})",
        )
    per_output, per_sample = round(dt / h), round(period / h)
    if abs(per_output * h - dt) > 1e-9 * dt or abs(per_sample * h - period) > 1e-9 * period:
        raise ParameterError(
            "period", period, f"a whole multiple or divisor of the output step {dt:g} s"
        )
    return h, per_output, per_sample


def integrate(
    plant: PayloadPlant,
    controllers: Sequence[tuple[Controller, np.ndarray]],
    plan: Plan,
    q0: np.ndarray,
    qd0: np.ndarray,
    t: np.ndarray,
    period: float,
    observe: Observer | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> FixedStepResult:
    """Integrate a batch from (q0, q̇0), each (3, n), over the uniform output grid t [s] with RK4.

    Each controller drives its columns (every column has one); feedback is sampled every
    ``period`` [s]. ``observe`` is called at every output sample (see :data:`Observer`),
    ``progress(step, steps)`` now and then and at the end.

    Raises:
        ShapeError: A start, the controllers' columns or a controller's efforts have a wrong shape.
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
    # One (6, n) array, q over q̇: RK4 then takes half as many numpy calls.
    x = np.concatenate([q0, qd0]).astype(float)
    alive = np.ones(n, dtype=bool)
    blowup = np.full(n, np.nan)
    nonfinite = np.zeros(n, dtype=bool)
    violation = np.full(n, np.nan)
    limit_index = np.full(n, -1)
    _record_crossings(violation, limit_index, x[:3], x[:3], t0, 0.0)
    held = np.zeros((3, n))
    steps = (len(t) - 1) * per_output
    everyone = True  # alive
    bound = np.repeat(_BOUND, n, axis=1)

    def efforts(stage: int) -> np.ndarray:
        for part, table in feedforward:
            held[:, part] = table[:, stage, None]
        return plant.clip(held)  # the motors' efforts: what moves the arm and what is recorded

    joints = plant.joints
    hold = None if joints is None else HeldState(joints, x[:3], x[3:])
    contacts: list[list[Contact]] = [[] for _ in range(n)]
    if hold is not None:  # a start on a stop: held, or an impact at t0 if moving into it
        below, above, impulse = hold.begin(plant, x[:3], x[3:])
        for i, c in zip(*np.nonzero((below | above) & (impulse != 0)), strict=True):
            side = "lower" if below[i, c] else "upper"
            contacts[c].append(Contact(t0, int(i), side, float(impulse[i, c])))

    # With stops a column on one is at its bound (the fast check fails), and is watched on.
    stopping = joints is not None and bool(np.isfinite(joints.lower).any())
    sliding = joints is not None and bool(joints.friction.any())

    def derivative(state: np.ndarray, stage: int, first: bool = False) -> np.ndarray:
        qs, vs = state[:3], state[3:]
        if hold is None or not (sliding or hold.held.any()):
            return np.concatenate([vs, plant.aba(qs, vs, efforts(stage))])
        if first:  # at a step's start, let go of the held joints that their loads pull away
            qdd = settled_accelerations(plant, qs, vs, lambda: net(stage), hold)
        else:
            qdd = held_accelerations(plant, qs, vs, net(stage), hold.held)[0]
        return np.concatenate([vs, qdd])

    def net(stage: int) -> np.ndarray:
        assert hold is not None  # these three run only with the hardware's stops or friction
        friction = hold.friction_effort()
        return efforts(stage) if friction is None else efforts(stage) + friction

    def meet_stops(x_new: np.ndarray, qdd: np.ndarray, t_prev: float) -> None:
        """Stop the joints that crossed a stop, hold those that came to rest by friction."""
        assert hold is not None and joints is not None
        q_new, v_new = x_new[:3], x_new[3:]
        below = ~hold.held & (q_new < joints.lower)
        above = ~hold.held & (q_new > joints.upper)
        stuck = ~hold.held & (hold.slip * v_new <= 0) & (joints.friction > 0) & (hold.slip != 0)
        if not (below.any() or above.any() or stuck.any()):
            return
        bound = np.where(below, joints.lower, joints.upper)
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.clip((x[:3] - bound) / (x[:3] - q_new), 0.0, 1.0)  # of the step, at contact
        # A rebound (or a stop's letting go) slower than two steps of the column's largest
        # acceleration is a rest: a first-order step cannot resolve it, and would chatter.
        rest_speed = np.maximum(REST_SPEED, 2 * h * np.abs(qdd).max(axis=0))
        impulse = hold.meet(plant, q_new, v_new, below, above, stuck, rest_speed)
        for i, c in zip(*np.nonzero(below | above), strict=True):
            side = "lower" if below[i, c] else "upper"
            t_hit = t_prev + h * float(frac[i, c])
            contacts[c].append(Contact(t_hit, int(i), side, float(impulse[i, c])))
            if np.isnan(violation[c]):
                violation[c], limit_index[c] = t_hit, 2 * i + (side == "upper")

    start = time.perf_counter()
    for j in range(steps + 1):
        if j % CHUNK_STEPS == 0:  # the plan at the next chunk's stage times, in one pass
            first, last = j, min(j + CHUNK_STEPS, steps)
            stage_times = t0 + h * (first + 0.5 * np.arange(2 * (last - first) + 1))
            times, refs = stage_times.tolist(), plan.reference(stage_times)
            shape = (3, len(times))
            feedforward = [
                (part, _checked(c, c.feedforward(stage_times, refs), shape))
                for c, part in continuous
            ]
        i = 2 * (j - first)  # stages i, i + 1 (the middle) and i + 2 (the step's end)
        q, v = x[:3], x[3:]
        if j % per_sample == 0:
            for c, part in sampled:
                held[:, part] = checked_efforts(c, times[i], q[:, part], v[:, part], refs[i])
        if observe is not None and j % per_output == 0:
            observe(j // per_output, q, v, efforts(i), alive)
        if j == steps:
            break
        with np.errstate(invalid="ignore", over="ignore"):
            k1 = derivative(x, i, first=True)
            k2 = derivative(x + 0.5 * h * k1, i + 1)
            k3 = derivative(x + 0.5 * h * k2, i + 1)
            k4 = derivative(x + h * k3, i + 2)
            x_new = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            # NaN fails the comparisons: only a step that may freeze or cross goes further.
            inside = everyone and bool((np.abs(x_new - _CENTRE) <= bound).all())
            if hold is not None and (not inside or sliding):
                meet_stops(x_new, k4[3:], t0 + j * h)
            if not inside:
                speed = np.sqrt(np.sum(x_new[3:] ** 2, axis=0))
                finite = np.isfinite(x_new[:3]).all(axis=0) & np.isfinite(speed)
                bad = alive & ~(finite & (speed <= QD_BLOWUP))
                if bad.any():
                    blowup[bad] = t0 + (j + 1) * h
                    nonfinite |= bad & ~finite
                    alive &= ~bad
                    everyone = False
                if not everyone:  # a frozen column keeps its last state
                    x_new = np.where(alive, x_new, x)
                _record_crossings(violation, limit_index, x[:3], x_new[:3], t0 + j * h, h)
                if not stopping:  # a column out is not watched again
                    bound[:3, ~np.isnan(violation)] = _FAR
        x = x_new
        if progress is not None and (j + 1) % 200 == 0:
            progress(j + 1, steps)
        if not everyone and not alive.any():  # the rest of the grid holds their last state
            if observe is not None:
                for k in range(j // per_output + 1, len(t)):
                    observe(k, x[:3], x[3:], held, alive)
            steps = j + 1
            break
    wall_s = time.perf_counter() - start
    if progress is not None:
        progress(steps, steps)
    return FixedStepResult(blowup, nonfinite, violation, limit_index, 4 * steps, wall_s, contacts)


def checked_efforts(
    c: Controller, t: float, q: np.ndarray, v: np.ndarray, ref: np.ndarray
) -> np.ndarray:
    """A controller's efforts, refused unless they have the states' shape."""
    return _checked(c, c.efforts(t, q, v, ref), q.shape)


def _checked(c: Controller, tau: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    if np.shape(tau) != shape:
        raise ShapeError(f"the efforts of controller {c.name!r}", shape, np.shape(tau))
    return tau


_LOWER, _UPPER = Q_LOWER[:, None] - LIMIT_TOL, Q_UPPER[:, None] + LIMIT_TOL
# |x − centre| <= bound: surely within the limits and below the guard (per joint, so in norm),
# a margin of 1e-9 against rounding; _FAR for a column already out of its limits.
_CENTRE = np.vstack([0.5 * (_LOWER + _UPPER), np.zeros((3, 1))])
_BOUND = np.vstack([0.5 * (_UPPER - _LOWER), np.full((3, 1), QD_BLOWUP / np.sqrt(3.0))]) * (
    1 - 1e-9
)
_FAR = np.finfo(float).max


def _as_slice(cols: np.ndarray) -> slice | np.ndarray:
    """The columns as a slice when they are contiguous and increasing, else as they are."""
    if len(cols) and np.array_equal(cols, np.arange(cols[0], cols[0] + len(cols))):
        return slice(int(cols[0]), int(cols[0]) + len(cols))
    return cols


def _record_crossings(
    first: np.ndarray,
    index: np.ndarray,
    q_prev: np.ndarray,
    q: np.ndarray,
    t_prev: float,
    h: float,
) -> None:
    """Record, for columns not yet out, the first crossing of a joint limit in this step [s]."""
    # Margins per bound, rows 2i (lower) and 2i + 1 (upper); negative is outside.
    margin = np.stack([q - _LOWER, _UPPER - q], axis=1).reshape(6, -1)
    outside = (margin < 0) & np.isnan(first)
    if not outside.any():
        return
    before = np.stack([q_prev - _LOWER, _UPPER - q_prev], axis=1).reshape(6, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(outside, before / (before - margin), np.inf)
    frac = np.clip(frac, 0.0, 1.0, where=outside, out=frac)
    cols = np.flatnonzero(outside.any(axis=0))
    k = np.argmin(frac[:, cols], axis=0)
    first[cols] = t_prev + h * frac[k, cols]
    index[cols] = k
