r"""Controllers: the feed-forward alone, PD with gravity compensation, and computed torque.

All of them use the *nominal* model (the ``[arm]`` payload), whatever the simulated arm carries,
and track the plan's ``(q_d, q̇_d, q̈_d)``. With ``e = q_d − q`` and ``ė = q̇_d − q̇``:

- ``open-loop``: :math:`\tau = \tau_{ff}(t)`, the plan's efforts (what the report did);
- ``pd``: :math:`\tau = K_p e + K_d \dot e + G(q)`;
- ``computed-torque``:
  :math:`\tau = H(q)(\ddot q_d + K_d \dot e + K_p e) + C(q, \dot q)\dot q + G(q)`, which is one
  RNEA call at the reference acceleration.

Gains come from one natural frequency ω_n and damping ζ (``[control]``, see
:class:`rrp_arm.config.ControlConfig` for the defaults and why). Computed torque turns the error
dynamics into ``ë + K_d ė + K_p e = 0`` for a perfect model, so ``K_p = ω_n²``, ``K_d = 2ζω_n``
[1/s², 1/s]. PD has no model inverse: its gains are those same ones scaled by the diagonal of
the nominal H at the plan's start, ``K_p,i = ω_n² H_ii``, ``K_d,i = 2ζω_n H_ii`` (N·m/rad,
N/m, ...), the bandwidth each joint would have alone.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rrp_arm.config import CONTROLLER_NAMES, ControlConfig
from rrp_arm.exceptions import UnknownNameError
from rrp_arm.feedforward import FeedForward
from rrp_arm.model import ArmModel
from rrp_arm.plan import StraightLinePlan

CONTROLLERS = CONTROLLER_NAMES


class Controller:
    """Efforts from time and measured state; subclasses implement :meth:`efforts`.

    Args:
        name: One of :data:`CONTROLLERS`.
        nominal: The nominal arm (the controller's model).
        plan: The plan to track.
    """

    feedback = True

    def __init__(self, name: str, nominal: ArmModel, plan: StraightLinePlan) -> None:
        self.name = name
        self.model = nominal.model
        self.data = nominal.model.createData()
        self.plan = plan

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Efforts [N·m, N·m, N] at time t [s] for the state (q, q̇)."""
        raise NotImplementedError

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q̇_d, q̈_d) at time t."""
        q, qd, qdd = self.plan.state(t)
        return np.array(q), np.array(qd), np.array(qdd)


class OpenLoop(Controller):
    """The plan's feed-forward efforts, exactly, whatever the state (no feedback)."""

    feedback = False

    def __init__(self, nominal: ArmModel, plan: StraightLinePlan) -> None:
        super().__init__("open-loop", nominal, plan)
        self._ff = FeedForward(nominal, plan)

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """τ_ff(t)."""
        return self._ff(t)


class PD(Controller):
    """PD on the joint error plus the nominal model's gravity.

    Args:
        nominal: The nominal arm.
        plan: The plan.
        gains: ω_n and ζ; the joint gains are scaled by the diagonal of H at the plan's start.
    """

    def __init__(self, nominal: ArmModel, plan: StraightLinePlan, gains: ControlConfig) -> None:
        super().__init__("pd", nominal, plan)
        q0 = np.array(plan.state(0.0)[0])
        H_diag = np.diag(pin.crba(self.model, self.data, q0)).copy()
        self.kp = gains.kp * H_diag
        self.kd = gains.kd * H_diag

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """K_p e + K_d ė + G(q)."""
        q_d, qd_d, _ = self.reference(t)
        gravity = pin.computeGeneralizedGravity(self.model, self.data, q)
        return self.kp * (q_d - q) + self.kd * (qd_d - qd) + gravity


class ComputedTorque(Controller):
    """Computed torque with the nominal model: RNEA at the reference acceleration.

    Args:
        nominal: The nominal arm.
        plan: The plan.
        gains: ω_n and ζ of the error dynamics.
    """

    def __init__(self, nominal: ArmModel, plan: StraightLinePlan, gains: ControlConfig) -> None:
        super().__init__("computed-torque", nominal, plan)
        self.kp = np.full(3, gains.kp)
        self.kd = np.full(3, gains.kd)

    def efforts(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """H(q)(q̈_d + K_d ė + K_p e) + C(q, q̇)q̇ + G(q), as one RNEA call."""
        q_d, qd_d, qdd_d = self.reference(t)
        a_ref = qdd_d + self.kd * (qd_d - qd) + self.kp * (q_d - q)
        return pin.rnea(self.model, self.data, q, qd, a_ref)


def make_controller(
    name: str, nominal: ArmModel, plan: StraightLinePlan, gains: ControlConfig | None = None
) -> Controller:
    """Build a controller by name.

    Args:
        name: One of :data:`CONTROLLERS`.
        nominal: The nominal arm.
        plan: The plan to track.
        gains: Design of the feedback controllers (defaults if omitted).

    Returns:
        The controller.

    Raises:
        UnknownNameError: The name is not a controller.
    """
    gains = gains if gains is not None else ControlConfig()
    if name == "open-loop":
        return OpenLoop(nominal, plan)
    if name == "pd":
        return PD(nominal, plan, gains)
    if name == "computed-torque":
        return ComputedTorque(nominal, plan, gains)
    raise UnknownNameError("controller", name, CONTROLLERS)
