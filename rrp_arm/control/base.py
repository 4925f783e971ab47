"""The controllers' interface: efforts (3, n) [N·m, N·m, N] from time, states (3, n) and plan."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rrp_arm._validation import as_real
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.exceptions import ParameterError
from rrp_arm.motion.plan import Plan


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
    """Efforts on the ``nominal`` arm; subclasses set :attr:`name` and implement :meth:`efforts`."""

    name: ClassVar[str]
    feedback: ClassVar[bool] = True
    """False: the efforts depend on time alone (a feed-forward), asked at every stage time."""
    stateful: ClassVar[bool] = False
    """Whether its efforts depend on its past (an estimate): it then runs sampled only."""

    def __init__(self, nominal: ParallelDynamics, plan: Plan, gains: Gains) -> None:
        self.nominal = nominal
        self.plan = plan
        self.gains = gains
        arm = nominal.arm
        self._friction = (arm.damping[:, None], arm.friction[:, None])
        self._frictionless = not (arm.damping.any() or arm.friction.any())

    def friction_efforts(self, qd_d: np.ndarray) -> np.ndarray | float:
        """The nominal arm's joint friction b q̇_d + F sign(q̇_d) at the plan's velocities (3, n).

        [N·m, N·m, N]; 0 for a frictionless nominal arm (``[arm] damping`` and ``friction``
        zero). Taken at the plan's velocity, not the measured one, it does not chatter where the
        plan rests; where the plan's own velocity reverses (a noisy recording), it reverses too.
        """
        if self._frictionless:
            return 0.0
        damping, coulomb = self._friction
        return damping * qd_d + coulomb * np.sign(qd_d)

    def reset(self, n: int) -> None:  # noqa: B027 (an optional hook, not abstract)
        """Prepare for a run of ``n`` simulations (controllers with internal state size it)."""

    def column_gains(self, gamma: np.ndarray) -> None:
        """Give each column its own adaptation gain [kg²/J], shape (n,).

        Raises:
            ParameterError: The controller does not adapt.
        """
        raise ParameterError("gamma", "per column", f"a controller that adapts, not {self.name!r}")

    def estimates(self) -> dict[str, np.ndarray]:
        """What the controller has estimated so far, per column, each of shape (n,)."""
        return {}

    def feedforward(self, t: np.ndarray, refs: np.ndarray) -> np.ndarray:
        """Feed-forward efforts (3, m) at times t [s] (m,), refs (m, 3, 3, 1) the plan there."""
        pairs = zip(t.tolist(), refs, strict=True)
        return np.hstack([self.efforts(s, ref[0], ref[1], ref) for s, ref in pairs])

    @abstractmethod
    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """Efforts (3, n) at time t [s] for measured states q, q̇ (3, n).

        ``ref`` is the plan's (q_d, q̇_d, q̈_d) at t, shape (3, 3, 1) (each broadcasts over n).
        """
