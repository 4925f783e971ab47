"""Configuration files: read TOML, write the complete commented file, document every key.

tomllib reads; tomlkit writes, with each key's meaning and unit from the schema as its comment.
"""

from __future__ import annotations

import os
import tomllib
from typing import Any

import tomlkit

from rrp_arm._validation import declared, expected, meta, read_input_text
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import ConfigError
from rrp_arm.study.config import RunConfig, from_dict
from rrp_arm.study.schema import TABLES, Table

HEADER = "rrp-arm run configuration: every key, with its value. Units in brackets."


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
    table = tomlkit.table()
    for name, value in values.items():
        field = declared(schema)[name]
        unit = f" [{meta(field, 'unit')}]" if meta(field, "unit") else ""
        table.add(name, tomlkit.item(value).comment(f"{field.description}{unit}"))
    return table


def dump_toml(config: RunConfig) -> str:
    """The complete configuration as TOML, every key with a comment giving its meaning and unit.

    :func:`load_config` reads it back to the same configuration.
    """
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
