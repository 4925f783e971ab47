"""Many simulations at once: fixed-step RK4 advancing a whole batch with Pinocchio's parallel ABA.

A sweep is hundreds of simulations of the same 2 s motion. Instead of one ``solve_ivp`` (and
thousands of Python-level ABA calls) per simulation, :class:`BatchSimulator` keeps every state
as a column of one ``(3, n)`` array and, at each Runge–Kutta stage, calls
``pinocchio.abaInParallel`` once per distinct payload (and ``rneaInParallel`` once per feedback
controller), each with its own ``ModelPool``.

Why per payload: a ``ModelPool`` holds one model per *thread*, not per column, so columns that
simulate different arms need different pools. The sweeps have one payload (start-offset sweep),
21 (the map) or 51 (the payload sweep).

Step: RK4 with h = 1 ms, the feedback's sample period, so a feedback effort computed at the start
of a step is held through its four stages (zero-order hold) exactly as in
:func:`rrp_arm.simulate.simulate`; the open loop's feed-forward is evaluated exactly at each stage
time. See ``tests/test_batch.py`` for the agreement with ``solve_ivp``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrp_arm import closed_form as cf
from rrp_arm.config import CONTROLLER_NAMES
from rrp_arm.exceptions import ParameterError, UnknownNameError
from rrp_arm.feedforward import FeedForward
from rrp_arm.kinematics import ReachError, inverse_kinematics
from rrp_arm.model import with_payload
from rrp_arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.plan import PlanError
from rrp_arm.scenarios import Setup
from rrp_arm.simulate import QD_BLOWUP

DEFAULT_THREADS = 2  # the project's machines have 2 cores


@dataclass(frozen=True)
class Spec:
    """One simulation of a batch.

    Attributes:
        controller: One of :data:`rrp_arm.config.CONTROLLER_NAMES`.
        dz: Start offset along world z [m]; non-zero starts at rest at IK(A + (0, 0, dz)).
        M: Payload of the simulated arm [kg].
    """

    controller: str
    dz: float
    M: float


@dataclass(frozen=True)
class BatchResult:
    """What a batch produced, one column per simulation.

    Attributes:
        specs: The simulations, in column order.
        t: Output times [s], shape (T,).
        ee_error_ratio: ‖p − p_d‖ / ‖B − A‖, shape (T, n); after a blow-up, the last value
            before it is held.
        blowup_time: Time each simulation passed the ‖q̇‖ guard [s], NaN if never, shape (n,).
        limit_violation_time: First grid time each left the joint limits [s], NaN if never.
        q: Joint positions, shape (T, n, 3), if kept (``keep_states``), else None.
        wall_s: Wall time of the integration [s].
        evaluations: State-derivative evaluations per simulation (4 per step).
    """

    specs: tuple[Spec, ...]
    t: np.ndarray
    ee_error_ratio: np.ndarray
    blowup_time: np.ndarray
    limit_violation_time: np.ndarray
    q: np.ndarray | None
    wall_s: float
    evaluations: int

    @property
    def final_error(self) -> np.ndarray:
        """Error ratio at the end, shape (n,)."""
        return self.ee_error_ratio[-1]

    @property
    def max_error(self) -> np.ndarray:
        """Largest error ratio over the motion, shape (n,)."""
        return self.ee_error_ratio.max(axis=0)


class BatchSimulator:
    """Integrates batches of simulations of one plan.

    Args:
        setup: The plan, the nominal arm and its feed-forward (from
            :func:`rrp_arm.scenarios.prepare`).
        num_threads: Threads for Pinocchio's parallel algorithms.
    """

    def __init__(self, setup: Setup, num_threads: int = DEFAULT_THREADS) -> None:
        if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1:
            raise ParameterError("num_threads", num_threads, "an integer >= 1")
        self.setup = setup
        self.threads = num_threads
        self.t = np.asarray(setup.samples.t)
        self.h = float(self.t[1] - self.t[0])
        control = setup.config.control
        if not math.isclose(control.period, self.h, rel_tol=1e-9):
            raise ParameterError(
                "period", control.period, f"the output step {self.h:g} s for batched runs"
            )
        self.nominal_pool = pin.ModelPool(setup.arm.model, num_threads)
        ff = FeedForward(setup.arm, setup.plan)
        # Feed-forward at every stage time t_k, t_k + h/2 (exact: from the plan, no interpolation).
        half_grid = np.arange(2 * len(self.t) - 1) * (self.h / 2)
        self.tau_ff = np.array([ff(t) for t in half_grid]).T  # (3, 2T - 1)
        s = setup.samples
        self.q_ref, self.qd_ref, self.qdd_ref = s.q.T, s.qd.T, s.qdd.T  # (3, T)
        c = setup.config.control
        H_diag = np.diag(pin.crba(setup.arm.model, setup.arm.model.createData(), s.q[0])).copy()
        self.pd_kp = (c.kp * H_diag)[:, None]
        self.pd_kd = (c.kd * H_diag)[:, None]
        self.ct_kp, self.ct_kd = c.kp, c.kd

    def _start(self, dz: float) -> np.ndarray:
        if dz == 0.0:
            return np.array(self.setup.samples.q[0])
        point = np.asarray(self.setup.plan.A) + np.array([0.0, 0.0, dz])
        try:
            return inverse_kinematics(self.setup.config.arm, point)
        except ReachError as exc:
            raise PlanError(f"the start offset dz = {dz:g} m: {exc}") from None

    def run(
        self,
        specs: Sequence[Spec],
        *,
        keep_states: bool = False,
        progress: Callable[[int, int], None] | None = None,
    ) -> BatchResult:
        """Integrate every simulation of ``specs`` over the plan's grid.

        Args:
            specs: The simulations.
            keep_states: Also return the joint positions at every sample.
            progress: Called as ``progress(step, steps)`` every 50 steps.

        Returns:
            The batch's results.

        Raises:
            UnknownNameError: A controller is unknown.
            PlanError: A start offset is unreachable.
        """
        specs = tuple(specs)
        n = len(specs)
        for s in specs:
            if s.controller not in CONTROLLER_NAMES:
                raise UnknownNameError("controller", s.controller, CONTROLLER_NAMES)
        q = np.array([self._start(s.dz) for s in specs]).T.copy()  # (3, n)
        v = np.zeros((3, n))
        v[:, [s.dz == 0.0 for s in specs]] = self.setup.samples.qd[0][:, None]

        kinds = np.array([s.controller for s in specs])
        open_loop = np.flatnonzero(kinds == "open-loop")
        pd_cols = np.flatnonzero(kinds == "pd")
        ct_cols = np.flatnonzero(kinds == "computed-torque")
        groups = self._groups(specs)

        steps = len(self.t) - 1
        params = self.setup.config.arm
        p_plan = self.setup.samples.p
        length = self.setup.plan.length
        error = np.empty((steps + 1, n))
        error[0] = _tip_error(params, q, p_plan[0], length)
        states = np.empty((steps + 1, n, 3)) if keep_states else None
        if keep_states:
            states[0] = q.T
        alive = np.ones(n, dtype=bool)
        blowup = np.full(n, np.nan)
        violation = np.full(n, np.nan)
        _mark_violation(violation, q, 0.0)
        tau = np.empty((3, n))
        held = np.zeros((3, n))
        a = np.empty((3, n))

        def accel(qs: np.ndarray, vs: np.ndarray, efforts: np.ndarray) -> np.ndarray:
            for pool, cols in groups:
                if cols is None:
                    pin.abaInParallel(self.threads, pool, qs, vs, efforts, a)
                else:
                    a[:, cols] = np.reshape(  # a one-column batch comes back as a vector
                        pin.abaInParallel(
                            self.threads, pool, qs[:, cols], vs[:, cols], efforts[:, cols]
                        ),
                        (3, -1),
                    )
            return a.copy()

        h = self.h
        start = time.perf_counter()
        for k in range(steps):
            if pd_cols.size or ct_cols.size:
                self._feedback(k, q, v, pd_cols, ct_cols, held)
            stage_tau = []
            for j in (2 * k, 2 * k + 1, 2 * k + 1, 2 * k + 2):  # t, t + h/2, t + h/2, t + h
                tau[:] = held
                tau[:, open_loop] = self.tau_ff[:, j : j + 1]
                stage_tau.append(tau.copy())
            a1 = accel(q, v, stage_tau[0])
            q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
            a2 = accel(q2, v2, stage_tau[1])
            q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = accel(q3, v3, stage_tau[2])
            q4, v4 = q + h * v3, v + h * a3
            a4 = accel(q4, v4, stage_tau[3])
            q_new = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v_new = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)

            # Blow-up guard: a run past it (or non-finite) is frozen at its last state.
            speed = np.sqrt(np.sum(v_new**2, axis=0))
            bad = alive & ~(np.isfinite(speed) & (speed <= QD_BLOWUP))
            blowup[bad] = self.t[k + 1]
            alive &= ~bad
            q = np.where(alive, q_new, q)
            v = np.where(alive, v_new, v)
            _mark_violation(violation, q, self.t[k + 1])
            error[k + 1] = np.where(alive, _tip_error(params, q, p_plan[k + 1], length), error[k])
            if keep_states:
                states[k + 1] = q.T
            if progress is not None and (k + 1) % 50 == 0:
                progress(k + 1, steps)
        wall_s = time.perf_counter() - start
        if progress is not None:
            progress(steps, steps)
        return BatchResult(
            specs=specs,
            t=self.t.copy(),
            ee_error_ratio=error,
            blowup_time=blowup,
            limit_violation_time=violation,
            q=states,
            wall_s=wall_s,
            evaluations=4 * steps,
        )

    def _groups(self, specs: tuple[Spec, ...]) -> list[tuple[pin.ModelPool, np.ndarray | None]]:
        """One ModelPool per distinct payload, with the columns that simulate it."""
        payloads = np.array([s.M for s in specs])
        groups = []
        for M in np.unique(payloads):
            cols = np.flatnonzero(payloads == M)
            arm = with_payload(self.setup.arm, float(M))
            pool = pin.ModelPool(arm.model, self.threads)
            groups.append((pool, None if len(cols) == len(specs) else cols))
        return groups

    def _feedback(self, k, q, v, pd_cols, ct_cols, held) -> None:
        """Sample the feedback controllers at step k (nominal model, rneaInParallel)."""
        q_d, qd_d, qdd_d = (r[:, k : k + 1] for r in (self.q_ref, self.qd_ref, self.qdd_ref))
        if pd_cols.size:
            qs = q[:, pd_cols]
            zero = np.zeros_like(qs)
            gravity = np.reshape(
                pin.rneaInParallel(self.threads, self.nominal_pool, qs, zero, zero), (3, -1)
            )
            held[:, pd_cols] = (
                self.pd_kp * (q_d - qs) + self.pd_kd * (qd_d - v[:, pd_cols]) + gravity
            )
        if ct_cols.size:
            qs, vs = q[:, ct_cols], v[:, ct_cols]
            a_ref = qdd_d + self.ct_kd * (qd_d - vs) + self.ct_kp * (q_d - qs)
            held[:, ct_cols] = np.reshape(
                pin.rneaInParallel(self.threads, self.nominal_pool, qs, vs, a_ref), (3, -1)
            )


def _tip_error(params, q: np.ndarray, p_plan: np.ndarray, length: float) -> np.ndarray:
    c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
    tip = np.array(cf.ee_position_entries(params, c1, s1, c2, s2, q[2]))  # (3, n)
    return np.sqrt(np.sum((tip - p_plan[:, None]) ** 2, axis=0)) / length


def _mark_violation(first: np.ndarray, q: np.ndarray, t: float) -> None:
    outside = np.any((q < Q_LOWER[:, None]) | (q > Q_UPPER[:, None]), axis=0)
    first[outside & np.isnan(first)] = t
