"""What every controller is: efforts for a batch of states, from the nominal model and the plan.

A controller maps time and a batch of measured states, each of shape (3, n), to efforts of shape
(3, n) [N·m, N·m, N]; a single simulation is n = 1. The single-run integrators and the batched
one call the same object, so a control law is written once.

``feedback = False`` marks a controller whose efforts do not depend on the state (the
feed-forward), a function of time only: integrators evaluate it at every stage time (the
fixed-step one once per distinct time). A feedback controller is sampled every ``[control]
period`` and held in between (zero-order hold), unless ``[control] continuous``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import numpy as np

from rrp_arm._validation import as_real
from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.exceptions import ParameterError
from rrp_arm.motion.plan import StraightLinePlan


@dataclass(frozen=True)
class Gains:
    """Design of the error dynamics ``ë + K_d ė + K_p e = 0``.

    Attributes:
        omega_n: Natural frequency [rad/s].
        zeta: Damping ratio [-].
        gamma: Adaptation gain of the adaptive controller's payload estimate [kg²/J].
    """

    omega_n: float = 50.0
    zeta: float = 1.0
    gamma: float = 10.0

    def __post_init__(self) -> None:
        """Refuse gains that are not finite and positive (γ: not negative)."""
        for name in ("omega_n", "zeta"):
            as_real(name, getattr(self, name), "a finite number > 0", gt=0.0)
        as_real("gamma", self.gamma, "a finite number >= 0 [kg²/J]", ge=0.0)
        # The gains are ω_n² and 2ζω_n: they must be finite too.
        if not (math.isfinite(self.kp) and math.isfinite(self.kd)):
            raise ParameterError(
                "omega_n", self.omega_n, f"gains ω_n² and 2ζω_n that are finite (ζ = {self.zeta:g})"
            )

    @property
    def kp(self) -> float:
        """Proportional gain ω_n² [1/s²]."""
        return self.omega_n * self.omega_n  # inf on overflow, not an exception

    @property
    def kd(self) -> float:
        """Derivative gain 2ζω_n [1/s]."""
        return 2.0 * self.zeta * self.omega_n


class Controller(ABC):
    """Efforts from time and a batch of measured states.

    Subclasses set :attr:`name` (the registry key) and implement :meth:`efforts`.

    Args:
        nominal: The controller's model of the arm (the nominal payload), on batches.
        plan: The plan to track.
        gains: The feedback design.
    """

    name: ClassVar[str]
    feedback: ClassVar[bool] = True
    stateful: ClassVar[bool] = False
    """Whether its efforts depend on its past (an estimate updated at every sample): such a
    controller runs sampled only, never under [control] continuous."""
    _table: PlanTable | None = None  # set by tabulate (a class default: a subclass's own
    # __init__ need not call this one's)

    def __init__(self, nominal: ParallelDynamics, plan: StraightLinePlan, gains: Gains) -> None:
        self.nominal = nominal
        self.plan = plan
        self.gains = gains

    def tabulate(self, times: np.ndarray) -> None:
        """Precompute what the efforts need at the times an integrator will ask for [s], (m,).

        The fixed-step integrator announces its stage times a chunk at a time; the plan's
        states there then come from one numpy pass (shared by the controllers of a batch)
        instead of one evaluation per call. At other times they are computed when asked.
        """
        self._table = plan_table(self.plan, times)

    def forget_tables(self) -> None:
        """Drop what :meth:`tabulate` made (the integrator does when a run ends, however)."""
        self._table = None

    def reset(self, n: int) -> None:  # noqa: B027 (an optional hook, not abstract)
        """Prepare for a run of ``n`` simulations (controllers with internal state size it)."""

    def column_gains(self, gamma: np.ndarray) -> None:
        """Give each column its own adaptation gain [kg²/J], shape (n,) (a γ sweep).

        Raises:
            ParameterError: The controller does not adapt.
        """
        raise ParameterError("gamma", "per column", f"a controller that adapts, not {self.name!r}")

    def estimates(self) -> dict[str, np.ndarray]:
        """What the controller has estimated so far, per column, each of shape (n,)."""
        return {}

    @abstractmethod
    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Efforts at time t [s] for the states (q, q̇), each of shape (3, n).

        Returns:
            Efforts [N·m, N·m, N], shape (3, n).
        """

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) at time t, each of shape (3, 1) (broadcasts over a batch), read-only."""
        table = self._table
        if table is not None:
            k = table.index.get(float(t))
            if k is not None:
                return table.q_d[k], table.qd_d[k], table.qdd_d[k]
        return _reference(self.plan, float(t))


@dataclass(frozen=True)
class PlanTable:
    """The plan's states at given times, each read-only of shape (3, 1).

    Attributes:
        index: Row of each time [s].
        states: (q_d, q̇_d, q̈_d) per row, shape (m, 3, 3).
        q_d: Joint positions per row [rad, rad, m].
        qd_d: Joint velocities per row.
        qdd_d: Joint accelerations per row.
    """

    index: dict[float, int]
    states: np.ndarray
    q_d: list[np.ndarray]
    qd_d: list[np.ndarray]
    qdd_d: list[np.ndarray]


def plan_table(plan: StraightLinePlan, times: np.ndarray) -> PlanTable:
    """The plan's states at ``times`` [s], shape (m,), in one numpy pass: a :class:`PlanTable`."""
    return _plan_table(plan, np.asarray(times, dtype=float).tobytes())


@lru_cache(maxsize=2)
def _plan_table(plan: StraightLinePlan, key: bytes) -> PlanTable:
    # Keyed by the times' bytes: the controllers of a batch ask for the same chunk in turn.
    times = np.frombuffer(key)
    states = np.stack(plan.joint(times), axis=1)  # (m, q/q̇/q̈, joint)
    states.setflags(write=False)
    # Each row's three (3, 1) views made once: a lookup is then a list index per array.
    columns = states[:, :, :, None]
    return PlanTable(dict(zip(times.tolist(), range(len(times)), strict=True)), states,
                     *(list(columns[:, kind]) for kind in range(3)))  # fmt: skip


@lru_cache(maxsize=8)
def _reference(plan: StraightLinePlan, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # Shared: the controllers of a batch are sampled at the same times on the same plan.
    # One array, three read-only views: a third of the numpy calls of three arrays.
    states = np.array(plan.state(t))[:, :, None]
    states.setflags(write=False)
    return states[0], states[1], states[2]
