"""Many simulations at once: specs in, whole motions or only tip errors out."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rrp_arm._process import fork_map
from rrp_arm.arm.closed_form import ReachError, inverse_kinematics
from rrp_arm.arm.dynamics import check_threads
from rrp_arm.control import controller_class
from rrp_arm.exceptions import ParameterError, PlanError
from rrp_arm.sim.result import SimulationResult
from rrp_arm.study.engine import Setup, Spec, run_share

__all__ = ["BatchResult", "Spec", "run_batch", "start_state"]


@dataclass(frozen=True)
class BatchResult:
    """What a batch produced, one column per simulation.

    Attributes:
        t: Output times [s], shape (T,).
        ee_error_ratio: ‖p − p_d‖ / L (L the tip path's length), shape (T, n), held after a
            column stopped.
        blowup_time: Time each simulation stopped early [s], NaN if never, shape (n,).
        limit_violation_time: First time each left the joint limits [s], NaN if never, (n,).
        wall_s: Wall time of the integration [s] (of the whole batch, for a part of one).
        evaluations: State-derivative evaluations per fixed-step simulation (4 per step).
        final_estimates: The controllers' estimates at the end by name, (n,), NaN where none.
        runs: Each simulation's motion, cut where it stopped, when trajectories were kept.
        p_world_ee: Each run's tip positions [m], shape (len(run.t), 3), likewise.
    """

    specs: tuple[Spec, ...]
    t: np.ndarray
    ee_error_ratio: np.ndarray
    blowup_time: np.ndarray
    limit_violation_time: np.ndarray
    wall_s: float
    evaluations: int
    final_estimates: dict[str, np.ndarray] = field(default_factory=dict)
    runs: tuple[SimulationResult, ...] | None = None
    p_world_ee: tuple[np.ndarray, ...] | None = None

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
            runs=None if self.runs is None else self.runs[cols],
            p_world_ee=None if self.p_world_ee is None else self.p_world_ee[cols],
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


def start_state(setup: Setup, spec: Spec) -> tuple[np.ndarray, np.ndarray]:
    """Where a simulation starts: on the plan, or at rest at IK(A + offset).

    Raises:
        PlanError: A + offset is unreachable or outside the joint limits.
    """
    offset = np.asarray(spec.offset)
    if not np.any(offset):
        return np.array(setup.samples.q[0]), np.array(setup.samples.qd[0])
    try:
        return inverse_kinematics(setup.config.arm, np.asarray(setup.plan.A) + offset), np.zeros(3)
    except ReachError as exc:
        x, y, z = spec.offset  # type: ignore[misc]
        what = repr(spec.name) if spec.name else f"dz = {z:g} m"
        what = what if spec.name or x == y == 0 else f"the offset ({x:g}, {y:g}, {z:g}) m"
        raise PlanError(f"the start of {what}: {exc}") from None


def run_batch(
    setup: Setup,
    specs: Sequence[Spec],
    *,
    threads: int = 1,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Simulate every spec over the plan's grid in ``threads`` processes (forked, single-threaded).

    ``trajectories`` keeps each whole motion (``runs``), not only its tip error; the first
    process calls ``progress(step, steps)`` as it steps.

    Raises:
        UnknownNameError: A controller is not registered.
        PlanError: A start offset is unreachable.
        ParameterError: ``threads`` is not in [1, 256], or a stateful controller runs continuously.
    """
    specs = tuple(specs)
    threads = check_threads(threads)
    for s in specs:
        if controller_class(s.controller).stateful and s.continuous:  # unknown: UnknownNameError
            raise ParameterError(
                "[control] continuous",
                "true",
                f"false for controller {s.controller!r} (it updates an estimate at every sample)",
            )
    starts = [start_state(setup, s) for s in specs]
    q0 = np.array([q for q, _ in starts]).T.reshape(3, -1)
    qd0 = np.array([qd for _, qd in starts]).T.reshape(3, -1)
    shares = _process_shares(specs, threads)

    def share(cols: np.ndarray) -> Any:
        report = progress if cols is shares[0] else None
        columns = [specs[i] for i in cols]
        return run_share(setup, columns, q0[:, cols], qd0[:, cols], trajectories, report)

    start = time.perf_counter()
    parts = fork_map(share, shares)
    wall_s = time.perf_counter() - start
    n = len(specs)
    error = np.empty((len(setup.samples.t), n))
    blowup, violation = np.empty(n), np.empty(n)
    estimates: dict[str, np.ndarray] = {}
    runs: list = [None] * n
    for cols, part in zip(shares, parts, strict=True):
        error[:, cols], blowup[cols], violation[cols] = part.error, part.blowup, part.violation
        for name, values in part.estimates.items():
            estimates.setdefault(name, np.full(n, np.nan))[cols] = values
        for c, run in zip(cols, part.runs or [], strict=False):
            runs[c] = run
    return BatchResult(
        specs=specs,
        t=np.array(setup.samples.t),
        ee_error_ratio=error,
        blowup_time=blowup,
        limit_violation_time=violation,
        wall_s=wall_s,
        evaluations=max((part.evaluations for part in parts), default=0),
        final_estimates=estimates,
        runs=tuple(sim for sim, _ in runs) if trajectories else None,
        p_world_ee=tuple(tip for _, tip in runs) if trajectories else None,
    )


def _process_shares(specs: Sequence[Spec], processes: int) -> list[np.ndarray]:
    """Each process's columns by payload, a controller's side by side (it reads views of them).

    With at least as many payloads as processes, each takes whole payloads (their forests stay
    whole); with fewer, each payload's columns are dealt out in turn, so that every process gets
    its share of each controller (an open loop costs far less than an adaptive controller).
    """
    masses = np.array([s.M for s in specs])
    order = np.argsort(masses, kind="stable")
    k = max(1, min(processes, len(specs)))
    if len(np.unique(masses)) >= k:
        split = np.array_split(order, k)
    else:
        split = [order[w::k] for w in range(k)]
    controller_of = np.array([s.controller for s in specs])
    return [cols[np.argsort(controller_of[cols], kind="stable")] for cols in split if len(cols)]
