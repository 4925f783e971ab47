"""The one parameter set of the arm: every physical number comes from here.

The defaults are those of the report (section 2), plus ``l4``, which the report does not give: we
assume the end effector sits ``l4 = 0.10 m`` beyond joint 3's slider along its axis.
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass, fields
from numbers import Real

import numpy as np

from rrp_arm.exceptions import ParameterError

JOINT_NAMES: tuple[str, str, str] = ("theta1", "theta2", "d3")
"""Names of the actuated joints, in the order of q [rad, rad, m]."""

Q_LOWER: np.ndarray = np.array([-math.pi, -math.pi / 2, 0.0])
"""Lower joint limits [rad, rad, m]."""

Q_UPPER: np.ndarray = np.array([math.pi, math.pi / 2, 0.5])
"""Upper joint limits [rad, rad, m]."""

for _limits in (Q_LOWER, Q_UPPER):
    _limits.setflags(write=False)

# The URDF spec requires effort and velocity limits on actuated joints. The arm has no actuator
# model, so these are generous bounds that no scenario approaches, not design values.
EFFORT_LIMIT: tuple[float, float, float] = (1000.0, 1000.0, 1000.0)
"""Declared effort limits [N·m, N·m, N] (not modelled)."""

VELOCITY_LIMIT: tuple[float, float, float] = (100.0, 100.0, 100.0)
"""Declared velocity limits [rad/s, rad/s, m/s] (not modelled)."""


def rod_mass(length: float, d: float, rho: float) -> float:
    r"""Mass of a solid round rod.

    Args:
        length: Rod length [m].
        d: Rod diameter [m].
        rho: Density [kg/m³].

    Returns:
        :math:`\rho \, \mathrm{length} \, \pi d^2 / 4` [kg].
    """
    return rho * length * math.pi * (d * d) / 4.0  # d * d: inf on overflow, not an exception


@dataclass(frozen=True)
class ArmParameters:
    """Geometry, materials and payload of the RRP arm.

    Attributes:
        l1: Length of link 1, the vertical rod from the base to joint 2 [m].
        l2: Length of link 2, from joint 2 to joint 3 [m].
        l: Length of the rod of links 3+4, one rigid body [m].
        l4: Tip offset: the end effector sits at ``d3 + l4`` along joint 3's axis [m]
            (our assumption; the report does not give it). Must lie in ``[0, l]``.
        d: Diameter of every rod [m].
        rho: Density of the rods [kg/m³] (steel).
        M: Point-mass payload held at the tip [kg] (0 allowed).
        g: Magnitude of gravity, which acts along −z of the world [m/s²] (0 allowed).

    Raises:
        ParameterError: A value is not a finite real number, a length, diameter or density is not
            positive, ``M`` or ``g`` is negative, or ``l4`` lies outside ``[0, l]``.
    """

    l1: float = 0.40
    l2: float = 0.15
    l: float = 0.60  # noqa: E741 - the report's name for the rod of links 3+4
    l4: float = 0.10
    d: float = 0.015
    rho: float = 7800.0
    M: float = 0.5
    g: float = 9.81

    def __post_init__(self) -> None:
        """Check every field; store them as plain floats."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, Real):
                raise ParameterError(f.name, value, "a real number")
            if not math.isfinite(value):
                raise ParameterError(f.name, value, "a finite number")
            object.__setattr__(self, f.name, float(value))
        for name in ("l1", "l2", "l"):
            _require(name, getattr(self, name), lambda v: v > 0, "a length > 0 [m]")
        _require("d", self.d, lambda v: v > 0, "a diameter > 0 [m]")
        _require("rho", self.rho, lambda v: v > 0, "a density > 0 [kg/m³]")
        _require("M", self.M, lambda v: v >= 0, "a payload mass >= 0 [kg]")
        _require("g", self.g, lambda v: v >= 0, "a gravity magnitude >= 0 [m/s²]")
        _require("l4", self.l4, lambda v: 0 <= v <= self.l, f"a tip offset in [0, l={self.l}] [m]")
        # Each rod's mass and inertia m·length²/12 must be normal, finite floats: an overflow
        # makes the dynamics NaN, an underflow to zero makes H singular (a massless arm).
        for name, length, mass in (("l1", self.l1, self.m1), ("l2", self.l2, self.m2),
                                   ("l", self.l, self.m3)):  # fmt: skip
            inertia = mass * (length * length) / 12.0
            if not all(math.isfinite(x) and x >= sys.float_info.min for x in (mass, inertia)):
                raise ParameterError(
                    name, length, f"a rod whose mass and inertia are finite and > 0 (rho = "
                    f"{self.rho:g} kg/m³, d = {self.d:g} m give m = {mass:g} kg, "
                    f"m·{name}²/12 = {inertia:g} kg·m²)",
                )  # fmt: skip
        reach = self.l1 + self.l2 + self.l
        moment = (self.m1 + self.m2 + self.m3 + self.M) * self.g * reach
        if not (math.isfinite(reach) and math.isfinite(moment)):
            name = "M" if self.M > self.m1 + self.m2 + self.m3 else "g"
            raise ParameterError(
                name, getattr(self, name), f"a value whose weight moment on the arm is finite "
                f"(M·g·reach = {moment:g} N·m)",
            )  # fmt: skip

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

    def replace(self, **changes: float) -> ArmParameters:
        """Return a copy with some fields changed (validated like a new instance).

        Args:
            **changes: Field names and their new values.

        Returns:
            The new parameter set.

        Raises:
            ParameterError: A name is not a field, or a value is invalid.
        """
        valid = {f.name for f in fields(self)}
        for name in changes:
            if name not in valid:
                raise ParameterError(
                    name, changes[name], f"a field among {', '.join(sorted(valid))}"
                )
        return ArmParameters(**{**asdict(self), **changes})

    def as_dict(self) -> dict[str, float]:
        """The fields as a plain dict (for JSON and TOML)."""
        return asdict(self)


def _require(name: str, value: float, ok, expected: str) -> None:
    if not ok(value):
        raise ParameterError(name, value, expected)
