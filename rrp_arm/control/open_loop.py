r"""The open loop: the plan's feed-forward efforts :math:`\tau = \tau_{ff}(t)`, what the report did.

:math:`\tau_{ff}(t)` is the nominal model's RNEA at the plan's state at time t, which the
integrator hands in at every time it asks (no interpolation). The report's own method, efforts
sampled on the plan's grid and linearly interpolated, is :meth:`OpenLoop.interpolated`.
"""

from __future__ import annotations

import numpy as np

from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.registry import register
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
    _samples: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def interpolated(
        cls, nominal: ParallelDynamics, plan: StraightLinePlan, t: np.ndarray, tau: np.ndarray
    ) -> OpenLoop:
        """The report's method: efforts sampled at times t, linearly interpolated in between.

        Args:
            nominal: The nominal arm.
            plan: The plan.
            t: Sample times [s], increasing, shape (m,).
            tau: Efforts at those times [N·m, N·m, N], shape (m, 3); held outside the samples.
        """
        controller = cls(nominal, plan, Gains())
        controller._samples = (np.asarray(t, dtype=float), np.asarray(tau, dtype=float))
        return controller

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """τ_ff(t) for every column, shape (3, n) (read-only)."""
        if self._samples is None:
            tau = self.nominal.rnea(*ref)
        else:
            times, samples = self._samples
            tau = np.array([[np.interp(t, times, samples[:, j])] for j in range(3)])
        return np.broadcast_to(tau, q.shape)
