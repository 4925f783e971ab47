"""Run configuration: defaults, TOML files, and the complete default file.

Layout (every key optional in a file; what is left out keeps its default)::

    [arm]                  l1, l2, l, l4, d, rho, M, g     (rrp_arm.parameters.ArmParameters)
    [plan]                 A, B, T, profile, dt
    [solver]               rtol, atol, torque_interp
    [control]              omega_n, zeta, period, continuous
    [scenarios.<name>]     start_offset, M                  (name: nominal, perturbed-start,
                                                             heavy-payload)
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from rrp_arm.exceptions import ParameterError, RRPArmError, UnknownNameError
from rrp_arm.parameters import ArmParameters
from rrp_arm.plan import PROFILES

SCENARIO_NAMES: tuple[str, ...] = ("nominal", "perturbed-start", "heavy-payload")
TORQUE_INTERPS: tuple[str, ...] = ("exact", "linear")
CONTROLLER_NAMES: tuple[str, ...] = ("open-loop", "pd", "computed-torque")
"""Controllers the simulated arm can run (open loop: the feed-forward efforts alone)."""


class ConfigError(RRPArmError, ValueError):
    """A configuration file cannot be used.

    Attributes:
        source: The file.
        reason: What is wrong, naming the table and key.
    """

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: {reason}")


def _positive(name: str, value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, value, what)
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(name, value, what)
    return float(value)


def _tolerance(name: str, value: Any) -> float:
    value = _positive(name, value, "a tolerance in (0, 1)")
    if value >= 1:
        raise ParameterError(name, value, "a tolerance in (0, 1)")
    return value


def _vector3(name: str, value: Any, what: str) -> tuple[float, float, float]:
    ok = isinstance(value, list | tuple) and len(value) == 3
    ok = ok and all(not isinstance(v, bool) and isinstance(v, int | float) for v in value)
    if not ok or not all(math.isfinite(v) for v in value):
        raise ParameterError(name, value, what)
    return tuple(float(v) for v in value)


@dataclass(frozen=True)
class PlanConfig:
    """The task-space plan.

    Attributes:
        A: Start point, world frame [m].
        B: End point, world frame [m].
        T: Duration [s].
        profile: Time scaling, ``"quintic"`` or ``"cubic"``.
        dt: Output sample step [s]; T must be a whole number of steps.
    """

    A: tuple[float, float, float] = (0.35, 0.0, 0.50)
    B: tuple[float, float, float] = (0.0, 0.35, 0.70)
    T: float = 2.0
    profile: str = "quintic"
    dt: float = 0.001

    def __post_init__(self) -> None:
        """Check types and ranges (reachability is the plan's job)."""
        object.__setattr__(self, "A", _vector3("A", self.A, "three finite coordinates [m]"))
        object.__setattr__(self, "B", _vector3("B", self.B, "three finite coordinates [m]"))
        object.__setattr__(self, "T", _positive("T", self.T, "a duration > 0 [s]"))
        object.__setattr__(self, "dt", _positive("dt", self.dt, "a time step > 0 [s]"))
        if self.profile not in PROFILES:
            raise UnknownNameError("profile", self.profile, PROFILES)


@dataclass(frozen=True)
class SolverConfig:
    """The forward-dynamics integration.

    Attributes:
        rtol: Relative tolerance of ``solve_ivp``, in (0, 1).
        atol: Absolute tolerance of ``solve_ivp``, in (0, 1).
        torque_interp: ``"exact"`` (feed-forward evaluated from the plan at every solver time,
            DOP853 with rtol/atol) or ``"linear"`` (the report's method: 1 ms samples linearly
            interpolated, RK45, rtol 1e-8, max step 1e-4 s, atol as given).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    torque_interp: str = "exact"

    def __post_init__(self) -> None:
        """Check the tolerances and the method name."""
        object.__setattr__(self, "rtol", _tolerance("rtol", self.rtol))
        object.__setattr__(self, "atol", _tolerance("atol", self.atol))
        if self.torque_interp not in TORQUE_INTERPS:
            raise UnknownNameError("torque_interp", self.torque_interp, TORQUE_INTERPS)


@dataclass(frozen=True)
class ScenarioConfig:
    """How one scenario departs from the plan.

    Attributes:
        start_offset: Offset of the start point from A, world frame [m]. Non-zero: the arm starts
            at rest at the inverse kinematics of A + offset; zero: on the plan.
        M: Payload of the simulated arm [kg]; None means the nominal ``[arm] M``. The
            feed-forward torques always use the nominal payload.
    """

    start_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    M: float | None = None

    def __post_init__(self) -> None:
        """Check the offset and the payload."""
        offset = _vector3("start_offset", self.start_offset, "three finite offsets [m]")
        object.__setattr__(self, "start_offset", offset)
        if self.M is not None:
            if isinstance(self.M, bool) or not isinstance(self.M, int | float):
                raise ParameterError("M", self.M, "a payload mass >= 0 [kg]")
            if not (math.isfinite(self.M) and self.M >= 0):
                raise ParameterError("M", self.M, "a payload mass >= 0 [kg]")
            object.__setattr__(self, "M", float(self.M))


@dataclass(frozen=True)
class ControlConfig:
    """The feedback controllers' design and sampling (see :mod:`rrp_arm.control`).

    Attributes:
        omega_n: Natural frequency of the error dynamics [rad/s]. 50 rad/s (8 Hz) is fast
            against the 2 s motion and the open-loop divergence (a few per second), and slow
            against 1 kHz sampling (ω_n T = 0.05), so the zero-order hold costs little phase.
        zeta: Damping ratio [-]; 1 is critically damped, no overshoot.
        period: Sample period of the feedback [s] (1 ms: 1 kHz), efforts held in between.
        continuous: Evaluate the feedback continuously instead (no sampling).
    """

    omega_n: float = 50.0
    zeta: float = 1.0
    period: float = 0.001
    continuous: bool = False

    def __post_init__(self) -> None:
        """Check that the numbers are positive and ``continuous`` is a boolean."""
        object.__setattr__(self, "omega_n", _positive("omega_n", self.omega_n, "a number > 0"))
        object.__setattr__(self, "zeta", _positive("zeta", self.zeta, "a number > 0"))
        object.__setattr__(self, "period", _positive("period", self.period, "a period > 0 [s]"))
        if not isinstance(self.continuous, bool):
            raise ParameterError("continuous", self.continuous, "true or false")

    @property
    def kp(self) -> float:
        """Proportional gain of the error dynamics ω_n² [1/s²]."""
        return self.omega_n**2

    @property
    def kd(self) -> float:
        """Derivative gain of the error dynamics 2ζω_n [1/s]."""
        return 2.0 * self.zeta * self.omega_n


def _default_scenarios() -> dict[str, ScenarioConfig]:
    return {
        "nominal": ScenarioConfig(),
        "perturbed-start": ScenarioConfig(start_offset=(0.0, 0.0, 0.01)),
        "heavy-payload": ScenarioConfig(M=0.6),
    }


@dataclass(frozen=True)
class RunConfig:
    """Everything a run depends on.

    Attributes:
        arm: The nominal arm's parameters.
        plan: The plan.
        solver: The integration.
        control: The feedback controllers.
        scenarios: The scenarios by name (all of :data:`SCENARIO_NAMES`).
    """

    arm: ArmParameters = field(default_factory=ArmParameters)
    plan: PlanConfig = field(default_factory=PlanConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    scenarios: dict[str, ScenarioConfig] = field(default_factory=_default_scenarios)

    def scenario_payload(self, name: str) -> float:
        """Payload of the simulated arm in a scenario [kg]."""
        M = self.scenarios[name].M
        return self.arm.M if M is None else M

    def as_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain data (for JSON and TOML)."""
        return {
            "arm": self.arm.as_dict(),
            "plan": {f.name: _plain(getattr(self.plan, f.name)) for f in fields(self.plan)},
            "solver": {f.name: getattr(self.solver, f.name) for f in fields(self.solver)},
            "control": {f.name: getattr(self.control, f.name) for f in fields(self.control)},
            "scenarios": {
                name: {"start_offset": list(s.start_offset), "M": self.scenario_payload(name)}
                for name, s in self.scenarios.items()
            },
        }


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _check_keys(source: str, table: str, given: dict, valid: list[str]) -> None:
    for key in given:
        if key not in valid:
            raise ConfigError(
                source, f"unknown key {key!r} in [{table}]: expected one of {', '.join(valid)}"
            )


def from_dict(data: dict[str, Any], source: str = "<config>") -> RunConfig:
    """Build a configuration from parsed TOML, on top of the defaults.

    Args:
        data: The parsed document.
        source: Name of the file, for messages.

    Returns:
        The configuration.

    Raises:
        ConfigError: An unknown table or key, a wrong type, or a value out of range; the message
            names the table and key (and lists the valid ones for an unknown name).
    """
    tables = ["arm", "plan", "solver", "control", "scenarios"]
    _check_keys(source, "top level", data, tables)
    for table in tables:
        if table in data and not isinstance(data[table], dict):
            raise ConfigError(source, f"[{table}] must be a table")
    defaults = RunConfig()

    def build(table: str, cls, base, given: dict):
        valid = [f.name for f in fields(cls)]
        _check_keys(source, table, given, valid)
        try:
            return replace(base, **given)
        except (ParameterError, UnknownNameError) as exc:
            raise ConfigError(source, f"[{table}] {exc}") from None

    arm = build("arm", ArmParameters, defaults.arm, data.get("arm", {}))
    plan = build("plan", PlanConfig, defaults.plan, data.get("plan", {}))
    solver = build("solver", SolverConfig, defaults.solver, data.get("solver", {}))
    control = build("control", ControlConfig, defaults.control, data.get("control", {}))
    scenarios = dict(defaults.scenarios)
    given_scenarios = data.get("scenarios", {})
    for name, table in given_scenarios.items():
        if name not in SCENARIO_NAMES:
            raise ConfigError(
                source,
                f"unknown scenario [scenarios.{name}]: expected one of "
                + ", ".join(SCENARIO_NAMES),
            )
        if not isinstance(table, dict):
            raise ConfigError(source, f"[scenarios.{name}] must be a table")
        scenarios[name] = build(f"scenarios.{name}", ScenarioConfig, scenarios[name], table)
    return RunConfig(arm=arm, plan=plan, solver=solver, control=control, scenarios=scenarios)


def load_config(path: str | os.PathLike[str] | None) -> RunConfig:
    """Read a TOML configuration file (the defaults when ``path`` is None).

    Args:
        path: The file.

    Returns:
        The configuration.

    Raises:
        ConfigError: The file cannot be read, is not TOML, or holds a bad value.
    """
    if path is None:
        return RunConfig()
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, f"cannot read it: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(source, "not a TOML file: not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, f"not valid TOML: {exc}") from None
    return from_dict(data, source)


_COMMENTS = {
    "arm": {
        "l1": "link 1, the vertical rod from the base to joint 2 [m]",
        "l2": "link 2, from joint 2 to joint 3 [m]",
        "l": "rod of links 3+4, one body [m]",
        "l4": "tip offset: the end effector sits at d3 + l4 along joint 3's axis [m]",
        "d": "rod diameter [m]",
        "rho": "rod density [kg/m^3]",
        "M": "nominal point-mass payload at the tip, used for the feed-forward torques [kg]",
        "g": "gravity along -z of the world [m/s^2]",
    },
    "plan": {
        "A": "start point, world frame [m]",
        "B": "end point, world frame [m]",
        "T": "duration [s]",
        "profile": 'time scaling: "quintic" or "cubic"',
        "dt": "output sample step [s] (T must be a whole number of steps)",
    },
    "solver": {
        "rtol": "relative tolerance of solve_ivp, in (0, 1)",
        "atol": "absolute tolerance of solve_ivp, in (0, 1)",
        "torque_interp": '"exact" (tau from the plan at each solver time, DOP853) or "linear" '
        "(the report's method: 1 ms samples interpolated, RK45, rtol 1e-8, max step 1e-4 s)",
    },
    "control": {
        "omega_n": "natural frequency of the feedback's error dynamics [rad/s]",
        "zeta": "damping ratio of the error dynamics [-]",
        "period": "sample period of the feedback, efforts held in between [s]",
        "continuous": "evaluate the feedback continuously instead of sampling it",
    },
    "scenario": {
        "start_offset": "start point offset from A, world frame [m]; non-zero: start at rest "
        "at the inverse kinematics of A + offset",
        "M": "payload of the simulated arm [kg] (the torques are computed for [arm] M)",
    },
}


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def dump_toml(config: RunConfig) -> str:
    """The complete configuration as TOML, every key with a comment giving its unit.

    Args:
        config: The configuration to print.

    Returns:
        TOML text that :func:`load_config` reads back to the same configuration.
    """
    data = config.as_dict()
    lines = ["# rrp-arm run configuration: every key, with its value. Units in brackets.", ""]
    for table in ("arm", "plan", "solver", "control"):
        lines.append(f"[{table}]")
        for key, value in data[table].items():
            lines.append(f"{key} = {_toml_value(value)}  # {_COMMENTS[table][key]}")
        lines.append("")
    for name, table in data["scenarios"].items():
        lines.append(f"[scenarios.{name}]")
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value)}  # {_COMMENTS['scenario'][key]}")
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"
