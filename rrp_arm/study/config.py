"""Run configuration: the validated whole, built from TOML data on top of the defaults.

Tables (every key optional in a file; what is left out keeps its default)::

    [arm]              the nominal arm (rrp_arm.arm.parameters.ArmParameters)
    [plan]             the straight-line plan
    [solver]           the continuous integration (solve_ivp)
    [control]          the feedback design and its sampling
    [sweep]            the sensitivity sweeps' grids and controllers
    [identify]         how rrp-arm identify differentiates recorded positions
    [scenarios.NAME]   a scenario: a start offset and a payload (any NAME)

The keys are declared once, in :mod:`rrp_arm.study.schema`; a bad value is reported as
``[table] key = value: expected ...``, words derived from that schema.
"""

from __future__ import annotations

from typing import Any, Literal, get_args, get_origin

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    InstanceOf,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import ConfigError, ParameterError
from rrp_arm.motion.plan import grid_steps
from rrp_arm.sim.fixed_step import sampling_steps
from rrp_arm.study.schema import (
    DEFAULT_SCENARIOS,
    RESERVED_NAMES,
    SCENARIO_NAME,
    TABLES,
    ArmTable,
    ControlConfig,
    IdentifyConfig,
    PlanConfig,
    ScenarioConfig,
    SolverConfig,
    SweepConfig,
)

MAX_SWEEP_BYTES = 2 * 2**30
"""Most memory a sweep's batch may need for its error ratios [bytes]."""


class RunConfig(BaseModel):
    """Everything a run depends on.

    Attributes:
        arm: The nominal arm's parameters.
        plan: The plan.
        solver: The continuous integration.
        control: The feedback controllers.
        sweep: The sensitivity sweeps.
        identify: The identification's differentiator.
        scenarios: The scenarios by name, in file order (the three defaults first).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    arm: InstanceOf[ArmParameters] = Field(default_factory=ArmParameters)
    plan: PlanConfig = Field(default_factory=PlanConfig)
    solver: SolverConfig = Field(default_factory=SolverConfig)
    control: ControlConfig = Field(default_factory=ControlConfig)
    sweep: SweepConfig = Field(default_factory=SweepConfig)
    identify: IdentifyConfig = Field(default_factory=IdentifyConfig)
    scenarios: dict[str, ScenarioConfig] = Field(
        default_factory=lambda: {k: ScenarioConfig(**v) for k, v in DEFAULT_SCENARIOS.items()}
    )

    @field_validator("arm", mode="before")
    @classmethod
    def _arm(cls, value: Any) -> Any:
        if isinstance(value, ArmParameters):
            return value
        if not isinstance(value, dict):
            raise PydanticCustomError("explained", "[arm] must be a table")
        try:
            table = ArmTable.model_validate(value)
        except ValidationError as exc:  # keep the key in the message: [arm] is one field here
            raise PydanticCustomError("explained", explain(exc.errors()[0], value, "arm")) from None
        try:
            return ArmParameters(**table.model_dump())
        except ParameterError as exc:  # l4 > l: a bound across keys
            raise PydanticCustomError("explained", f"[arm] {exc}") from None

    @field_validator("scenarios", mode="before")
    @classmethod
    def _scenarios(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            return value
        for name in value:
            if not (isinstance(name, str) and SCENARIO_NAME.fullmatch(name)):
                raise ValueError(
                    f"scenario name {name!r}: expected letters, digits, '.', '_' or '-' "
                    "(at most 100, not starting with '.', '_' or '-')"
                )
            if name.lower() in RESERVED_NAMES:  # also on case-insensitive file systems
                raise ValueError(f"scenario name {name!r} is reserved for an output folder")
        # A table for a default scenario changes only the keys it names.
        merged: dict[str, Any] = dict(DEFAULT_SCENARIOS)
        for name, table in value.items():
            base = DEFAULT_SCENARIOS.get(name, {})
            merged[name] = {**base, **table} if isinstance(table, dict) else table
        return merged

    @model_validator(mode="after")
    def _sampling(self) -> RunConfig:
        # The grid must fit T, and the fixed-step engine steps at min(dt, period): the two must
        # be whole multiples of it.
        try:
            grid_steps(self.plan.T, self.plan.dt)
        except ParameterError as exc:
            raise PydanticCustomError("explained", f"[plan] {exc}") from None
        try:
            sampling_steps(self.plan.dt, self.control.period, self.plan.T)
        except ParameterError as exc:
            raise PydanticCustomError("explained", f"[control] {exc}") from None
        for name, scenario in self.scenarios.items():  # its payload's weight must be finite
            if scenario.M is not None:
                try:
                    self.arm.replace(M=scenario.M)
                except ParameterError as exc:
                    raise PydanticCustomError("explained", f"[scenarios.{name}] {exc}") from None
        # A sweep keeps the error ratio of every column at every sample: bound that memory.
        s, samples = self.sweep, round(self.plan.T / self.plan.dt) + 1
        columns = max(len(s.controllers) * max(s.dz_count, s.M_count),
                      len(s.map_controllers) * s.map_dz_count * s.map_M_count)  # fmt: skip
        if columns * samples * 8 > MAX_SWEEP_BYTES:
            raise PydanticCustomError(
                "explained", f"[sweep] a batch of {columns} simulations × {samples} samples needs "
                f"{columns * samples * 8 / 2**30:.3g} GiB: expected at most "
                f"{MAX_SWEEP_BYTES // 2**30} GiB (fewer points, or a coarser [plan] dt)",
            )  # fmt: skip
        return self

    def scenario_payload(self, name: str) -> float:
        """Payload of the simulated arm in a scenario [kg]."""
        M = self.scenarios[name].M
        return self.arm.M if M is None else M

    def with_changes(self, **tables: dict[str, Any]) -> RunConfig:
        """A copy with some keys of some tables changed, validated like a file.

        Example: ``config.with_changes(control={"continuous": True})``.
        """
        data = self.as_dict()
        for table, keys in tables.items():
            data[table] = {**data.get(table, {}), **keys}
        return from_dict(data, "<changes>")

    def as_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain data (for JSON and TOML)."""
        return {
            "arm": self.arm.as_dict(),
            "plan": _plain(self.plan.model_dump()),
            "solver": self.solver.model_dump(),
            "control": self.control.model_dump(),
            "sweep": self.sweep.model_dump(),
            "identify": self.identify.model_dump(),
            "scenarios": {
                name: {"start_offset": list(s.start_offset), "M": self.scenario_payload(name)}
                for name, s in self.scenarios.items()
            },
        }


def _plain(table: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in table.items()}


def from_dict(data: Any, source: str = "<config>") -> RunConfig:
    """Build a configuration from parsed TOML, on top of the defaults.

    Args:
        data: The parsed document.
        source: Name of the file, for messages.

    Returns:
        The configuration.

    Raises:
        ConfigError: An unknown table or key, a wrong type, or a value out of range; the message
            names the table and key, the value and what was expected.
    """
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(source, explain(exc.errors()[0], data)) from None


def explain(error: Any, data: Any, table: str | None = None) -> str:
    """One line for a pydantic error: ``[table] key = value: expected ...``.

    Args:
        error: One entry of ``ValidationError.errors()``.
        data: The document (or, with ``table``, that table) the error's location points into.
        table: The table ``data`` is, if not the whole document.

    Returns:
        The message.
    """
    loc = list(error["loc"])
    if error["type"] == "explained":  # a validator of ours wrote the whole message
        return str(error["msg"])
    if table is None:
        if not loc:
            return "expected a TOML document of tables"
        table = str(loc.pop(0))
        data = data.get(table) if isinstance(data, dict) else None
        if table == "scenarios" and loc:
            table = f"scenarios.{loc.pop(0)}"
            data = data.get(table.split(".", 1)[1]) if isinstance(data, dict) else None
    if table == "scenarios":  # the name of a scenario, or the table of them
        if error["type"] == "dict_type":
            return "[scenarios] must hold tables: [scenarios.NAME]"
        return str(error["msg"]).removeprefix("Value error, ")
    if table not in _TABLE_KEYS and not table.startswith("scenarios."):
        return f"unknown table [{_one_line(table)}]: expected one of {', '.join(_TOP)}"
    schema = TABLES["scenarios.NAME" if table.startswith("scenarios.") else table]
    if not loc:
        if error["type"] in ("model_type", "dict_type", "model_attributes_type"):
            return f"[{table}] must be a table"
        return f"[{table}] {str(error['msg']).removeprefix('Value error, ')}"
    key = str(loc[0])
    if key not in schema.model_fields:
        valid = ", ".join(schema.model_fields)
        return f"unknown key {_show(key)} in [{table}]: expected one of {valid}"
    value = data.get(key, error.get("input")) if isinstance(data, dict) else error.get("input")
    reason = str(error["msg"]).removeprefix("Value error, ")
    if error["type"] == "value_error":  # from a validator: its message says what is expected
        return f"[{table}] {key}: {reason}"
    return f"[{table}] {key} = {_show(value)}: expected {expected(schema.model_fields[key])}"


def _one_line(name: str) -> str:
    """A name with control characters escaped (a newline in a key must not break the line)."""
    return repr(str(name))[1:-1]


def _show(value: Any) -> str:
    """A value on one short line (repr escapes newlines)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def expected(field: FieldInfo) -> str:
    """What a key takes, in words, from its schema: kind, bounds and unit."""
    annotation = field.annotation
    args = [a for a in get_args(annotation) if a is not type(None)]
    origin = get_origin(annotation)
    if origin is Literal:
        kind = "one of " + ", ".join(repr(a) for a in args)
    elif origin is tuple:
        kind = f"{len(args)} numbers"
    elif origin is list:
        kind = "a list of controller names"
    elif annotation is bool:
        kind = "true or false"
    elif annotation is int:
        kind = "an integer"
    else:
        kind = "a finite number"
    bounds = {b: getattr(m, b) for m in field.metadata for b in ("gt", "ge", "lt", "le")
              if hasattr(m, b)}  # fmt: skip
    low = ("(", bounds["gt"]) if "gt" in bounds else ("[", bounds["ge"]) if "ge" in bounds else None
    high = (
        (")", bounds["lt"]) if "lt" in bounds else ("]", bounds["le"]) if "le" in bounds else None
    )
    if low and high:
        kind += f" in {low[0]}{low[1]:g}, {high[1]:g}{high[0]}"
    elif low:
        kind += f" {'>' if low[0] == '(' else '>='} {low[1]:g}"
    elif high:
        kind += f" {'<' if high[0] == ')' else '<='} {high[1]:g}"
    extra = field.json_schema_extra
    if isinstance(extra, dict) and "unit" in extra:
        kind += f" [{extra['unit']}]"
    return kind


_TABLE_KEYS = tuple(name for name in TABLES if "." not in name)
_TOP = (*_TABLE_KEYS, "scenarios")
