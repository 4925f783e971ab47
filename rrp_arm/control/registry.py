"""Controllers by name, as ``--controller`` and ``[sweep]`` take them: unknown names are errors."""

from __future__ import annotations

from typing import TypeVar

from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.control.base import Controller, Gains
from rrp_arm.exceptions import ParameterError, UnknownNameError
from rrp_arm.motion.plan import Plan

_REGISTRY: dict[str, type[Controller]] = {}
C = TypeVar("C", bound=type[Controller])


def register(cls: C) -> C:
    """Class decorator: make a controller available under ``cls.name``.

    Raises:
        ParameterError: The name is taken by another class, or is ``"all"``.
    """
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name or name == "all":
        raise ParameterError("name", name, "a controller name other than 'all'")
    if _REGISTRY.get(name, cls) is not cls:
        raise ParameterError("name", name, "a controller name not registered yet")
    _REGISTRY[name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove a controller."""
    _REGISTRY.pop(name, None)


def controller_names() -> tuple[str, ...]:
    """Registered controller names, in registration order."""
    return tuple(_REGISTRY)


def controller_class(name: str) -> type[Controller]:
    """The class registered under ``name``.

    Raises:
        UnknownNameError: It is not registered.
    """
    return _REGISTRY[check_controller(name)]


def check_controller(name: str) -> str:
    """Return ``name`` if it is a registered controller.

    Raises:
        UnknownNameError: It is not.
    """
    if name not in _REGISTRY:
        raise UnknownNameError("controller", name, controller_names())
    return name


def make_controller(
    name: str, nominal: ParallelDynamics, plan: Plan, gains: Gains | None = None
) -> Controller:
    """The controller registered as ``name`` for the nominal arm and the plan (default gains).

    Raises:
        UnknownNameError: The name is not registered.
    """
    return controller_class(name)(nominal, plan, gains if gains is not None else Gains())
