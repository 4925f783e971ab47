r"""The open loop: the plan's feed-forward efforts :math:`\tau = \tau_{ff}(t)`, what the report did.

:math:`\tau_{ff}(t)` is the nominal model's RNEA at the plan's state at time t, evaluated in
closed form at every time an integrator asks for (no interpolation). The report's own method,
1 ms samples linearly interpolated, is :meth:`OpenLoop.interpolated`.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.registry import register
from rrp_arm.motion.feedforward import FeedForward, InterpolatedFeedForward
from rrp_arm.motion.plan import StraightLinePlan


@register
class OpenLoop(Controller):
    """The feed-forward efforts, whatever the state.

    Args:
        nominal: The nominal arm (the one the efforts are computed for).
        plan: The plan.
        gains: Unused (no feedback).
    """

    name = "open-loop"
    feedback = False
    _table_index: dict[float, int]  # τ_ff's rows (empty: none tabulated)
    _table_tau: np.ndarray  # (m, 3, 1), read-only
    _table_columns: dict[int, np.ndarray]  # (m, 3, n) views of it, per batch size n

    def __init__(self, nominal: ParallelDynamics, plan: StraightLinePlan, gains: Gains) -> None:
        super().__init__(nominal, plan, gains)
        self._source: Callable[[float], np.ndarray] = FeedForward(nominal.arm, plan)
        # Off the table, one RNEA per distinct time: a batch of any size asks for one time.
        self._at = lru_cache(maxsize=8)(self._tau)
        self._forget_efforts()

    def tabulate(self, times: np.ndarray) -> None:
        """Tabulate the plan at these times [s] and, for the exact feed-forward, τ_ff there.

        τ_ff of the whole chunk is one batched RNEA of the nominal arm (the interpolated
        feed-forward is computed when asked).
        """
        super().tabulate(times)
        self._forget_efforts()
        if self._table is not None and isinstance(self._source, FeedForward):
            q, qd, qdd = (np.ascontiguousarray(x.T) for x in self._table.states.transpose(1, 0, 2))
            self._table_tau = np.ascontiguousarray(self.nominal.rnea(q, qd, qdd).T)[:, :, None]
            self._table_tau.setflags(write=False)
            self._table_index = self._table.index

    def forget_tables(self) -> None:
        """Drop the plan's table and the efforts tabulated from it."""
        super().forget_tables()
        self._forget_efforts()

    def _forget_efforts(self) -> None:
        self._table_index, self._table_columns = {}, {}
        self._table_tau = np.empty((0, 3, 1))

    @classmethod
    def interpolated(
        cls, nominal: ParallelDynamics, plan: StraightLinePlan, t: np.ndarray, tau: np.ndarray
    ) -> OpenLoop:
        """The report's method: efforts sampled at times t, linearly interpolated in between.

        Args:
            nominal: The nominal arm.
            plan: The plan.
            t: Sample times [s], shape (m,).
            tau: Efforts at those times, shape (m, 3).
        """
        controller = cls(nominal, plan, Gains())
        controller._source = InterpolatedFeedForward(t, tau)
        return controller

    def _tau(self, t: float) -> np.ndarray:
        tau = np.asarray(self._source(t), dtype=float).reshape(3, 1)
        tau.setflags(write=False)
        return tau

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """τ_ff(t) for every column, shape (3, n) (read-only)."""
        n = q.shape[1]
        k = self._table_index.get(float(t))
        if k is None:
            tau = self._at(float(t))
            return tau if n == 1 else np.repeat(tau, n, axis=1)
        columns = self._table_columns.get(n)
        if columns is None:  # the table seen n times over, without a copy
            columns = np.broadcast_to(self._table_tau, (len(self._table_tau), 3, n))
            self._table_columns[n] = columns
        return columns[k]
