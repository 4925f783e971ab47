"""Controllers on batches of states: the interface, the control laws and their registry."""

from rrp_arm.control.base import Controller, Gains
from rrp_arm.control.laws import PD, Adaptive, ComputedTorque, OpenLoop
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
