"""Controllers on batches of states: one module per control law, registered by name."""

# isort: off
# Import order is registration order: the order of --controller all, the sweeps and the tables.
from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.open_loop import OpenLoop
from rrp_arm.control.pd import PD
from rrp_arm.control.computed_torque import ComputedTorque
from rrp_arm.control.adaptive import Adaptive

# isort: on
from rrp_arm.control.registry import (
    check_controller,
    controller_class,
    controller_names,
    make_controller,
    register,
    unregister,
)

__all__ = [
    "PD",
    "Adaptive",
    "ComputedTorque",
    "Controller",
    "Gains",
    "OpenLoop",
    "check_controller",
    "controller_class",
    "controller_names",
    "make_controller",
    "register",
    "unregister",
]
