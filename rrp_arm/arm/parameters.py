"""The arm's parameters (the report's section 2, plus an assumed l4 = 0.10 m) and joint limits."""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from typing import Annotated, Any, get_origin

import numpy as np
from annotated_types import Le
from pydantic import (
    ConfigDict,
    NonNegativeFloat,
    PositiveFloat,
    Strict,
    ValidationError,
    ValidationInfo,
    field_validator,
)
from pydantic.dataclasses import dataclass
from pydantic_core import ErrorDetails

from rrp_arm._validation import declared, expected, key
from rrp_arm.exceptions import ParameterError

Number = Annotated[float, Strict()]  #: an int or a float, never a bool or a string
Positive = Annotated[PositiveFloat, Strict()]
NonNegative = Annotated[NonNegativeFloat, Strict()]
# A stiffer viscous joint (b / H_ii far above the 1 kHz grid) makes a continuous run take hours.
MAX_DAMPING = 100.0  # [N·m·s/rad, N·s/m]
Damping = Annotated[NonNegativeFloat, Strict(), Le(MAX_DAMPING)]
JOINT_NAMES: tuple[str, str, str] = ("theta1", "theta2", "d3")  #: in the order of q
Q_LOWER: np.ndarray = np.array([-math.pi, -math.pi / 2, 0.0])  #: joint limits [rad, rad, m]
Q_UPPER: np.ndarray = np.array([math.pi, math.pi / 2, 0.5])  #: joint limits [rad, rad, m]

for _limits in (Q_LOWER, Q_UPPER):
    _limits.setflags(write=False)

MAX_M = 1e6  # largest payload [kg]: far beyond the arm, short of overflow


def rod_mass(length: float, d: float, rho: float) -> float:
    """Mass [kg] of a solid round rod of ``length`` [m], diameter ``d`` [m], density ``rho``."""
    return rho * length * math.pi * (d * d) / 4.0  # d * d: inf on overflow, not an exception


@dataclass(frozen=True, config=ConfigDict(extra="forbid", allow_inf_nan=False))
class ArmParameters:
    """Geometry, materials and payload of the RRP arm: the ``[arm]`` table of a configuration.

    Raises:
        ParameterError: A value is out of its bounds, or gives a rod mass or moment that overflows.
    """

    l1: Number = key(
        0.40, "link 1, the vertical rod from the base to joint 2", "m", "a length", gt=0
    )
    l2: Number = key(0.15, "link 2, from joint 2 to joint 3", "m", "a length", gt=0)
    l: Number = key(0.60, "rod of links 3+4, one body", "m", "a length", gt=0)  # noqa: E741
    l4: Number = key(
        0.10,
        "tip offset: the end effector sits at d3 + l4 along joint 3's axis (at most l)",
        "m",
        "a tip offset",
        ge=0,
    )
    d: Number = key(0.015, "rod diameter", "m", "a diameter", gt=0)
    rho: Number = key(7800.0, "rod density", "kg/m^3", "a density", gt=0)
    M: Number = key(
        0.5,
        "nominal point-mass payload at the tip: the feed-forward's and the controllers' model",
        "kg",
        "a payload mass",
        ge=0,
        le=MAX_M,
    )
    g: Number = key(9.81, "gravity along -z of the world", "m/s^2", "a gravity magnitude", ge=0)
    # Hardware (docs/hardware.md): the motors' limits are our assumption, about twice the
    # plan's peak efforts (0.145 N·m, 3.456 N·m, 12.14 N); the report's arm has no friction.
    effort_limit: tuple[Positive, Positive, Positive] = key(
        (1.0, 8.0, 30.0),
        "largest effort of each joint's motor, theta1, theta2, d3 (the plant clips at it)",
        "N*m, N*m, N",
        "three effort limits",
    )
    velocity_limit: tuple[Positive, Positive, Positive] = key(
        (3.0, 3.0, 1.0), "largest speed of each joint", "rad/s, rad/s, m/s", "three speeds"
    )
    damping: tuple[Damping, Damping, Damping] = key(
        (0.0, 0.0, 0.0),
        "viscous friction of each joint: effort -damping * joint speed",
        "N*m*s/rad, N*m*s/rad, N*s/m",
        "three damping coefficients",
    )
    friction: tuple[NonNegative, NonNegative, NonNegative] = key(
        (0.0, 0.0, 0.0),
        "Coulomb friction of each joint: it resists motion, and holds a joint at rest below it",
        "N*m, N*m, N",
        "three Coulomb friction efforts",
    )

    @field_validator("l4", mode="before")
    @classmethod
    def _on_the_rod(cls, l4: Any, info: ValidationInfo) -> Any:
        # Before l4's own bound, so that a negative l4 is told the whole range too.
        l = info.data.get("l")  # noqa: E741 - absent when l itself was refused
        if l is not None and isinstance(l4, int | float) and not isinstance(l4, bool):
            if not 0 <= l4 <= l:
                raise ParameterError("l4", l4, f"a tip offset in [0, l={l}] [m]")
        return l4

    def __post_init__(self) -> None:
        """Refuse a rod mass or inertia that is 0 or not finite, or a weight moment not finite."""
        for name, mass in (("l1", self.m1), ("l2", self.m2), ("l", self.m3)):
            length = getattr(self, name)
            inertia = mass * (length * length) / 12.0
            if not all(math.isfinite(x) and x >= sys.float_info.min for x in (mass, inertia)):
                raise ParameterError(
                    name,
                    length,
                    f"a rod whose mass and inertia are finite and > 0 (rho = {self.rho:g} kg/m³, "
                    f"d = {self.d:g} m give m = {mass:g} kg, m·{name}²/12 = {inertia:g} kg·m²)",
                )
        reach = self.l1 + self.l2 + self.l
        moment = (self.m1 + self.m2 + self.m3 + self.M) * self.g * reach
        if not (math.isfinite(reach) and math.isfinite(moment)):
            name = "M" if self.M > self.m1 + self.m2 + self.m3 else "g"
            raise ParameterError(
                name,
                getattr(self, name),
                f"a value whose weight moment on the arm is finite (M·g·reach = {moment:g} N·m)",
            )

    @property
    def m1(self) -> float:
        """Mass of link 1 [kg]."""
        return rod_mass(self.l1, self.d, self.rho)

    @property
    def m2(self) -> float:
        """Mass of link 2 [kg]."""
        return rod_mass(self.l2, self.d, self.rho)

    @property
    def m3(self) -> float:
        """Mass of the rod of links 3+4 [kg]."""
        return rod_mass(self.l, self.d, self.rho)

    def replace(self, **changes: Any) -> ArmParameters:
        """A copy with some fields changed, validated like a new instance (else ParameterError)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The fields as plain data (for JSON and TOML): numbers, and lists for the joints'."""
        fields = dataclasses.asdict(self).items()
        return {k: list(v) if isinstance(v, tuple) else v for k, v in fields}


def _parameter_error(error: ErrorDetails) -> ParameterError:
    cause = error.get("ctx", {}).get("error")
    if isinstance(cause, ParameterError):  # raised by a check of ours
        return cause
    name, value = str(error["loc"][0]) if error["loc"] else "", error["input"]
    fields = declared(ArmParameters)
    if name not in fields:
        return ParameterError(name, value, f"a field among {', '.join(sorted(fields))}")
    if get_origin(fields[name].annotation) is tuple:  # a joint's entry, or the whole triple
        entry = len(error["loc"]) > 1 and error["type"] != "missing"
        where = f"{name}[{error['loc'][1]}]" if entry else name
        return ParameterError(where, value, expected(fields[name], noun=True))
    if error["type"] == "float_type" and not isinstance(value, int) or isinstance(value, bool):
        return ParameterError(name, value, "a real number")
    if error["type"] in ("float_type", "finite_number"):  # an int beyond floats, inf, nan
        return ParameterError(name, value, "a finite number")
    return ParameterError(name, float(value), expected(fields[name], noun=True))


_validating_init = ArmParameters.__init__


@functools.wraps(_validating_init)
def _init(self: ArmParameters, *args: Any, **kwargs: Any) -> None:
    """Pydantic's validating ``__init__``, raising :class:`ParameterError` instead of its error."""
    try:
        _validating_init(self, *args, **kwargs)
    except ValidationError as exc:
        raise _parameter_error(exc.errors()[0]) from None


ArmParameters.__init__ = _init  # type: ignore[method-assign]
