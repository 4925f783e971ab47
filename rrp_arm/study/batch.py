"""Many simulations of one plan at once: each a (controller, start offset δz, payload M) column.

The columns share the fixed-step engine (:mod:`rrp_arm.sim.fixed_step`) that single sampled runs
use, the controllers from the registry (one instance per controller, on its columns), and the
start states of :func:`rrp_arm.study.scenarios.start_state`. Only the tip error is kept per
sample (computed every :data:`TIP_CHUNK` samples from the states held since), so a batch of a
thousand costs little more memory than its states.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from rrp_arm._process import fork_map
from rrp_arm._validation import as_count
from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.forest import PayloadForest
from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.control import check_controller, make_controller
from rrp_arm.sim.fixed_step import FixedStepResult, integrate
from rrp_arm.study.scenarios import Setup, start_state

TIP_CHUNK = 50
"""Output samples whose tip errors are computed together (a (50, 3, n) buffer of states)."""


@dataclass(frozen=True)
class Spec:
    """One simulation of a batch.

    Attributes:
        controller: A registered controller.
        dz: Start offset along world z [m]; non-zero starts at rest at IK(A + (0, 0, dz)).
        M: Payload of the simulated arm [kg].
        gamma: Adaptation gain of an adaptive controller [kg²/J]; None: ``[control] gamma``.
    """

    controller: str
    dz: float
    M: float
    gamma: float | None = None


@dataclass(frozen=True)
class BatchResult:
    """What a batch produced, one column per simulation.

    Attributes:
        specs: The simulations, in column order.
        t: Output times [s], shape (T,).
        ee_error_ratio: ‖p − p_d‖ / ‖B − A‖, shape (T, n); after a blow-up, the last value
            before it is held.
        blowup_time: Time each simulation was frozen [s], NaN if never, shape (n,).
        limit_violation_time: First time each left the joint limits [s], NaN if never, (n,).
        wall_s: Wall time of the integration [s] (of the whole batch, for a part of one).
        evaluations: State-derivative evaluations per simulation (4 per step).
        final_estimates: What the controllers estimated by the end, by name (``M_hat`` [kg]),
            shape (n,), NaN for the columns of controllers that do not estimate it.
    """

    specs: tuple[Spec, ...]
    t: np.ndarray
    ee_error_ratio: np.ndarray
    blowup_time: np.ndarray
    limit_violation_time: np.ndarray
    wall_s: float
    evaluations: int
    final_estimates: dict[str, np.ndarray] = field(default_factory=dict)

    def take(self, start: int, stop: int) -> BatchResult:
        """The simulations ``start:stop`` of the batch (wall time and evaluations shared)."""
        cols = slice(start, stop)
        return BatchResult(
            specs=self.specs[cols],
            t=self.t,
            ee_error_ratio=self.ee_error_ratio[:, cols],
            blowup_time=self.blowup_time[cols],
            limit_violation_time=self.limit_violation_time[cols],
            wall_s=self.wall_s,
            evaluations=self.evaluations,
            final_estimates={k: v[cols] for k, v in self.final_estimates.items()},
        )

    @property
    def final_error(self) -> np.ndarray:
        """Error ratio at the end, shape (n,)."""
        return self.ee_error_ratio[-1]

    @property
    def max_error(self) -> np.ndarray:
        """Largest error ratio over the motion, shape (n,)."""
        return self.ee_error_ratio.max(axis=0)

    def columns(self, controller: str) -> np.ndarray:
        """Indices of a controller's columns, in spec order."""
        return np.array([i for i, s in enumerate(self.specs) if s.controller == controller], int)


def run_batch(
    setup: Setup,
    specs: Sequence[Spec],
    *,
    threads: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Integrate every simulation of ``specs`` over the plan's grid.

    Feedback is sampled every ``[control] period`` (zero-order hold), the open loop's
    feed-forward evaluated exactly at every stage.

    Args:
        setup: The plan and the nominal arm (the controllers' model).
        specs: The simulations.
        threads: Processes sharing the columns (forked; each runs Pinocchio on one thread).
        progress: Called as ``progress(step, steps)`` (by this process's share).

    Returns:
        The batch's results.

    Raises:
        UnknownNameError: A controller is not registered.
        PlanError: A start offset is unreachable.
        ParameterError: ``threads`` is not an integer >= 1.
    """
    specs = tuple(specs)
    threads = as_count("threads", threads, 1)
    for s in specs:
        check_controller(s.controller)
    starts = [start_state(setup, (0.0, 0.0, s.dz), f"dz = {s.dz:g} m") for s in specs]
    q0 = np.array([q for q, _ in starts]).T.reshape(3, -1)
    qd0 = np.array([qd for _, qd in starts]).T.reshape(3, -1)
    shares = process_shares(specs, threads)

    def run_share(cols: np.ndarray) -> tuple[np.ndarray, FixedStepResult, dict]:
        share = [specs[i] for i in cols]
        report = progress if cols is shares[0] else None
        return _integrate(setup, share, q0[:, cols], qd0[:, cols], report)

    start = time.perf_counter()
    parts = fork_map(run_share, shares)
    wall_s = time.perf_counter() - start
    error = np.empty((len(setup.samples.t), len(specs)))
    blowup, violation = np.empty(len(specs)), np.empty(len(specs))
    estimates: dict[str, np.ndarray] = {}
    for cols, (share_error, result, share_estimates) in zip(shares, parts, strict=True):
        error[:, cols] = share_error
        blowup[cols] = result.blowup_time
        violation[cols] = result.limit_violation_time
        for name, values in share_estimates.items():
            estimates.setdefault(name, np.full(len(specs), np.nan))[cols] = values
    return BatchResult(
        specs=specs,
        t=np.array(setup.samples.t),
        ee_error_ratio=error,
        blowup_time=blowup,
        limit_violation_time=violation,
        wall_s=wall_s,
        evaluations=max((result.evaluations for _, result, _ in parts), default=0),
        final_estimates=estimates,
    )


def process_shares(specs: Sequence[Spec], processes: int) -> list[np.ndarray]:
    """The columns each process integrates, as index arrays into ``specs``.

    Columns are sorted by payload, then cut in one share per process: a payload's columns stay
    together, so each process's forests are as full as the whole batch's would be. (Dealing
    each payload's controllers out evenly instead gives each process every controller's fixed
    cost per step: measured slower.) Within a share, each controller's columns stand side by
    side, so that it reads views of the state, not copies.
    """
    order = np.argsort([s.M for s in specs], kind="stable")
    split = np.array_split(order, max(1, min(processes, len(specs))))
    controller_of = np.array([s.controller for s in specs])
    return [cols[np.argsort(controller_of[cols], kind="stable")] for cols in split if len(cols)]


def _integrate(
    setup: Setup,
    specs: Sequence[Spec],
    q0: np.ndarray,
    qd0: np.ndarray,
    progress: Callable[[int, int], None] | None,
) -> tuple[np.ndarray, FixedStepResult, dict[str, np.ndarray]]:
    """One process's share of a batch, on single-threaded Pinocchio.

    Returns:
        The error ratios (T, n), how the columns ended, and the final estimates by name (n,).
    """
    nominal = ParallelDynamics(setup.arm, 1)
    gains = setup.config.control.gains
    names = np.array([s.controller for s in specs])
    controllers = []
    for name in dict.fromkeys(names.tolist()):
        cols = np.flatnonzero(names == name)
        controller = make_controller(str(name), nominal, setup.plan, gains)
        gammas = [specs[int(i)].gamma for i in cols]
        if any(g is not None for g in gammas):  # a γ sweep: one instance, a γ per column
            controller.column_gains(np.array([gains.gamma if g is None else g for g in gammas]))
        controllers.append((controller, cols))
    plant = PayloadForest(setup.arm, [s.M for s in specs], 1)
    params, p_plan, length = setup.config.arm, setup.samples.p, setup.plan.length
    error = np.empty((len(setup.samples.t), len(specs)))
    estimates: dict[str, np.ndarray] = {}
    estimating = [(c, cols) for c, cols in controllers if c.estimates()]
    # While every column is alive, the estimates of the last sample are all that is kept.
    latest: list[tuple[np.ndarray, dict[str, np.ndarray]]] | None = []

    def hold(cols: np.ndarray, values: dict[str, np.ndarray], live: np.ndarray | None) -> None:
        for name, v in values.items():
            held = estimates.setdefault(name, np.full(len(specs), np.nan))
            if live is None:
                held[cols] = v
            else:
                held[cols[live]] = v[live]

    # The tip errors of TIP_CHUNK samples at a time, in one pass of numpy calls: per sample, they
    # cost as much as an RK4 step's bookkeeping. A frozen column holds its last error.
    q_buffer = np.empty((TIP_CHUNK, 3, len(specs)))
    buffered: list[int] = []
    alive_after_freeze: dict[int, np.ndarray] = {}

    def tip_errors() -> None:
        if not buffered:
            return
        first, qs = buffered[0], q_buffer[: len(buffered)]
        c1, s1, c2, s2 = np.cos(qs[:, 0]), np.sin(qs[:, 0]), np.cos(qs[:, 1]), np.sin(qs[:, 1])
        tip = np.array(cf.ee_position_entries(params, c1, s1, c2, s2, qs[:, 2]))  # (3, m, n)
        planned = p_plan[first : first + len(buffered)].T[:, :, None]
        error[first : first + len(buffered)] = np.sqrt(((tip - planned) ** 2).sum(axis=0)) / length
        for k in buffered:
            alive = alive_after_freeze.pop(k, None)
            if alive is not None and k > 0:
                error[k] = np.where(alive, error[k], error[k - 1])
        buffered.clear()

    def observe(k: int, q: np.ndarray, v, tau, alive: np.ndarray) -> None:
        nonlocal latest
        q_buffer[len(buffered)] = q
        buffered.append(k)
        everyone = bool(alive.all())
        if not everyone:
            alive_after_freeze[k] = alive.copy()
        if len(buffered) == TIP_CHUNK:
            tip_errors()
        # An estimate as of the last sample before a column froze, as a single run ends it: a
        # frozen column's controller goes on updating from its frozen state.
        if everyone and latest is not None:
            latest = [(cols, c.estimates()) for c, cols in estimating]
            return
        for cols, values in latest or []:  # the last sample at which every column was alive
            hold(cols, values, None)
        latest = None
        for c, cols in estimating:
            hold(cols, c.estimates(), alive[cols])

    result = integrate(
        plant, controllers, q0, qd0, setup.samples.t, setup.config.control.period,
        observe=observe, progress=progress,
    )  # fmt: skip
    tip_errors()
    for cols, values in latest or []:
        hold(cols, values, None)
    return error, result, estimates
