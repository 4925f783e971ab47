"""The validated run configuration: TOML files read and written, every refusal worded once."""

from __future__ import annotations

import os
import tomllib
from typing import Any

import tomlkit
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import ErrorDetails, PydanticCustomError

from rrp_arm._validation import declared, expected, meta, read_input_text
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import ConfigError, ParameterError, UnknownNameError
from rrp_arm.motion.plan import grid_steps
from rrp_arm.motion.timing import POLYNOMIALS
from rrp_arm.sim.fixed_step import sampling_steps
from rrp_arm.study.schema import (
    DEFAULT_SCENARIOS,
    RESERVED_NAMES,
    SCENARIO_NAME,
    TABLES,
    ControlConfig,
    IdentifyConfig,
    PlanConfig,
    ReportConfig,
    ScenarioConfig,
    SimConfig,
    SolverConfig,
    SweepConfig,
    Table,
)

MAX_SWEEP_BYTES = 2 * 2**30  # most memory a sweep's batch may need for its error ratios
HEADER = "rrp-arm run configuration: every key, with its value. Units in brackets."


def _refuse(message: str) -> PydanticCustomError:
    """An error whose message :func:`explain` passes on as it is."""
    return PydanticCustomError("explained", message)


class RunConfig(BaseModel):
    """Everything a run depends on: one attribute per table, ``scenarios`` by name in file order.

    Raises:
        ConfigError: A table or key is unknown, or a value is refused.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    arm: ArmParameters = Field(default_factory=ArmParameters)
    plan: PlanConfig = Field(default_factory=PlanConfig)
    solver: SolverConfig = Field(default_factory=SolverConfig)
    sim: SimConfig = Field(default_factory=SimConfig)
    control: ControlConfig = Field(default_factory=ControlConfig)
    sweep: SweepConfig = Field(default_factory=SweepConfig)
    identify: IdentifyConfig = Field(default_factory=IdentifyConfig)
    report: ReportConfig = Field(default_factory=ReportConfig)
    scenarios: dict[str, ScenarioConfig] = Field({}, validate_default=True)  # + the defaults

    def __init__(self, **tables: Any) -> None:
        """Validate the tables given (each its keys, or a validated table) over the defaults."""
        try:
            super().__init__(**tables)
        except ValidationError as exc:
            raise ConfigError("<config>", explain(exc.errors()[0], tables)) from None

    @field_validator("scenarios", mode="before")
    @classmethod
    def _scenarios(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            return value
        # A table for a default scenario changes only the keys it names.
        merged: dict[Any, Any] = dict(DEFAULT_SCENARIOS)
        for name, table in value.items():
            merged[name] = {**merged.get(name, {}), **table} if isinstance(table, dict) else table
        folders: dict[str, str] = {}
        for name in merged:
            if not (isinstance(name, str) and SCENARIO_NAME.fullmatch(name)):
                raise _refuse(
                    f"scenario name {name!r}: expected letters, digits, '.', '_' or '-' "
                    "(at most 100, not starting with '.', '_' or '-')"
                )
            # Each scenario has an output folder: their names must differ on any file system.
            if name.lower() in RESERVED_NAMES:
                raise _refuse(f"scenario name {name!r} is reserved for an output folder")
            if name.lower() in folders:
                raise _refuse(
                    f"scenario names {folders[name.lower()]!r} and {name!r} differ only in case: "
                    "expected names that do not share an output folder on any file system"
                )
            folders[name.lower()] = name
        return merged

    @model_validator(mode="after")
    def _across_tables(self) -> RunConfig:
        T, dt, period = self.plan.T, self.plan.dt, self.control.period
        try:  # the grid must fit T (found from the path, it is made to)
            if self.plan.profile in POLYNOMIALS:
                grid_steps(T, dt)
        except ParameterError as exc:
            raise _refuse(f"[plan] {exc}") from None
        try:  # the fixed-step engine steps at min(dt, period): both whole multiples of it
            sampling_steps(dt, period, T if self.plan.profile in POLYNOMIALS else max(dt, period))
        except ParameterError as exc:
            # A hold is stable only for omega_n·period < 2: when even a period that long
            # takes too many steps, the motion is too long, not the period too short.
            stable = min(dt, 2.0 / self.control.omega_n, T)
            try:
                sampling_steps(stable, stable, T)
            except ParameterError as too_long:
                raise _refuse(
                    f"[plan] T = {T!r}: expected a motion that a stable hold (period at most "
                    f"2/omega_n = {stable:g} s) covers in "
                    f"{too_long.expected.removeprefix('a period giving ')}"
                ) from None
            raise _refuse(f"[control] {exc}") from None
        for name, scenario in self.scenarios.items():  # its payload's weight must be finite
            if scenario.M is not None:
                try:
                    self.arm.replace(M=scenario.M)
                except ParameterError as exc:
                    raise _refuse(f"[scenarios.{name}] {exc}") from None
        # A sweep keeps the error ratio of every column at every sample: bound that memory.
        s, samples = self.sweep, round(T / dt) + 1
        columns = max(
            len(s.controllers) * max(s.dz_count, s.M_count),
            len(s.map_controllers) * s.map_dz_count * s.map_M_count,
        )
        if self.plan.profile in POLYNOMIALS and columns * samples * 8 > MAX_SWEEP_BYTES:
            raise _refuse(
                f"[sweep] a batch of {columns} simulations × {samples} samples needs "
                f"{columns * samples * 8 / 2**30:.3g} GiB: expected at most "
                f"{MAX_SWEEP_BYTES // 2**30} GiB (fewer points, or a coarser [plan] dt)"
            )
        return self

    def scenario_payload(self, name: str) -> float:
        """Payload of the simulated arm in a scenario [kg].

        Raises:
            UnknownNameError: The configuration has no scenario of that name.
        """
        if name not in self.scenarios:
            raise UnknownNameError("scenario", name, list(self.scenarios))
        M = self.scenarios[name].M
        return self.arm.M if M is None else M

    def scenario_friction(self, name: str) -> tuple[float, float, float]:
        """Coulomb friction of the simulated arm in a scenario [N·m, N·m, N].

        Raises:
            UnknownNameError: The configuration has no scenario of that name.
        """
        if name not in self.scenarios:
            raise UnknownNameError("scenario", name, list(self.scenarios))
        friction = self.scenarios[name].friction
        return self.arm.friction if friction is None else friction

    def with_changes(self, **tables: dict[str, Any]) -> RunConfig:
        """A copy with some keys of some tables changed (``scenarios``: tables by name).

        Raises:
            ConfigError: A table or key is unknown, or a value is refused.
        """
        current = dict(self)
        for name, keys in tables.items():
            table = current.get(name, {})
            current[name] = {**(table if isinstance(table, dict) else vars(table)), **keys}
        return RunConfig(**current)

    def with_profile(self, profile: str) -> RunConfig:
        """A copy whose plan is timed by ``profile`` (T left to a profile that finds it)."""
        if profile == self.plan.profile:
            return self
        T = self.plan.T if profile in POLYNOMIALS else PlanConfig().T
        return self.with_changes(plan={"profile": profile, "T": T})

    def as_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain data (for JSON and TOML): payloads resolved."""
        data = self.model_dump(mode="json")
        for name, scenario in data["scenarios"].items():
            scenario["M"] = self.scenario_payload(name)
            scenario["friction"] = list(self.scenario_friction(name))
        return data


def from_dict(data: Any, source: str = "<config>") -> RunConfig:
    """A configuration from parsed TOML, on top of the defaults (``source``: for messages).

    Raises:
        ConfigError: An unknown table or key, a wrong type, or a value out of range.
    """
    if not (isinstance(data, dict) and all(isinstance(name, str) for name in data)):
        raise ConfigError(source, "expected a TOML document of tables")
    try:
        return RunConfig(**data)
    except ConfigError as exc:
        raise ConfigError(source, exc.reason) from None


def explain(error: ErrorDetails, data: dict[str, Any]) -> str:
    """A pydantic error of validating ``data`` in one line: ``[table] key = value: expected …``."""
    loc, kind, cause = list(error["loc"]), error["type"], error.get("ctx", {}).get("error")
    reason = str(cause or error["msg"])  # a check's own words
    if kind == "explained":
        return reason
    table = str(loc.pop(0)) if loc else ""
    if table == "scenarios" and loc:
        table = f"scenarios.{loc.pop(0)}"
    schema = TABLES.get("scenarios.NAME" if table.startswith("scenarios.") else table)
    if table == "scenarios":
        return "[scenarios] must hold tables: [scenarios.NAME]"
    if schema is None:
        top = ", ".join(name for name in (*TABLES, "scenarios") if "." not in name)
        return f"unknown table [{repr(table)[1:-1]}]: expected one of {top}"
    fields = declared(schema)
    if not loc:  # the table itself: a check across its keys, or not a table
        return f"[{table}] {reason if kind == 'value_error' else 'must be a table'}"
    key = str(loc[0])
    if key not in fields:
        return f"unknown key {_show(key)} in [{table}]: expected one of {', '.join(fields)}"
    if kind == "value_error":  # a check of the key: its message says what is expected
        return f"[{table}] {reason if isinstance(cause, ParameterError) else f'{key}: {reason}'}"
    value: Any = data
    for part in error["loc"][: len(error["loc"]) - len(loc) + 1]:
        value = value.get(part, error["input"]) if isinstance(value, dict) else error["input"]
    return f"[{table}] {key} = {_show(value)}: expected {expected(fields[key])}"


def _show(value: Any) -> str:
    """A value on one short line."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def load_config(path: str | os.PathLike[str] | None) -> RunConfig:
    """Read a TOML configuration file (the defaults when ``path`` is None).

    Raises:
        ConfigError: The file cannot be read, is not TOML, or holds a bad value.
    """
    if path is None:
        return RunConfig()
    if not isinstance(path, str | os.PathLike):
        raise ConfigError(repr(path), "expected the path of a TOML file")
    source = str(path)
    try:
        text = read_input_text(path)
    except OSError as exc:
        raise ConfigError(source, f"cannot read it: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(source, "not a TOML file: not UTF-8 text") from None
    except ValueError as exc:
        raise ConfigError(source, f"cannot read it: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, f"not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(source, "not valid TOML: nested too deeply") from None
    return from_dict(data, source)


def _table(schema: type[Table] | type[ArmParameters], values: dict[str, Any]) -> Any:
    """A TOML table of the values, each commented with its meaning and unit."""
    table = tomlkit.table()
    for name, value in values.items():
        field = declared(schema)[name]
        unit = f" [{meta(field, 'unit')}]" if meta(field, "unit") else ""
        table.add(name, tomlkit.item(value).comment(f"{field.description}{unit}"))
    return table


def dump_toml(config: RunConfig) -> str:
    """The complete configuration as TOML, which :func:`load_config` reads back, keys commented."""
    data = config.as_dict()
    doc = tomlkit.document()
    doc.add(tomlkit.comment(HEADER))
    for name, schema in TABLES.items():
        if name != "scenarios.NAME":
            doc.add(name, _table(schema, data[name]))
    scenarios = tomlkit.table(is_super_table=True)
    for name, scenario in config.scenarios.items():
        # A payload left to [arm] M stays so: editing [arm] M in the printed file moves it too.
        values = scenario.model_dump(mode="json", exclude_none=True)
        scenarios.add(name, _table(TABLES["scenarios.NAME"], values))
    doc.add("scenarios", scenarios)
    return tomlkit.dumps(doc)


def config_markdown() -> list[str]:
    """Every key of every table as Markdown table lines: default, what it takes, meaning."""
    defaults = RunConfig().as_dict()
    lines = ["| key | default | takes | meaning |", "|---|---|---|---|"]
    for table, schema in TABLES.items():
        for name, field in declared(schema).items():
            if table == "scenarios.NAME":
                default = "see below"
            else:
                default = f"`{tomlkit.item(defaults[table][name]).as_string()}`"
            takes = expected(field).replace("|", "\\|")
            lines.append(f"| `[{table}] {name}` | {default} | {takes} | {field.description} |")
    return lines
