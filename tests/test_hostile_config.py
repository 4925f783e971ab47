"""Hostile configurations: each is accepted, or refused in one line with rrp-arm's own error.

Hypothesis writes hostile files: random tables (the real ones and others), keys (real and not),
types (numbers from 1e-320 to 1e308, integers beyond any float, booleans, strings, arrays, nested
tables) and magnitudes. The command line must answer exit 0, or exit 2 with one line on stderr and
nothing on stdout; never a traceback, never exit 1 or 3. The API, given hostile values, raises a
ConfigError, ParameterError or UnknownNameError, never pydantic's, numpy's or Python's own.
"""

from __future__ import annotations

import pytest
import tomlkit
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rrp_arm._validation import as_real, declared
from rrp_arm.app.cli import main
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import ConfigError, ParameterError, UnknownNameError
from rrp_arm.study.config import RunConfig, from_dict, load_config
from rrp_arm.study.schema import TABLES

REAL_KEYS = {name.split(".")[0]: list(declared(schema)) for name, schema in TABLES.items()}
EXAMPLES = 300  # in every run of the suite, CI included

FINITE = (0.0, 1e-320, 1e-300, 1e-12, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e12, 1e300, 1e308)
magnitudes = st.sampled_from([*FINITE, float("inf"), float("nan")])
numbers = st.one_of(
    st.builds(lambda m, s: s * m, magnitudes, st.sampled_from([1.0, -1.0])),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, 1, -1, 3, 2**63 - 1, 10**400]),
)
scalars = st.one_of(numbers, st.booleans(), st.text(max_size=8))
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


@st.composite
def tables(draw) -> dict:
    doc: dict = {}
    names = draw(st.lists(st.sampled_from([*REAL_KEYS, "planner", "x"]), max_size=4, unique=True))
    for name in names:
        if name == "scenarios":
            scenario = draw(st.sampled_from(["nominal", "my-case", "a b", "plan", ".x"]))
            doc["scenarios"] = {scenario: draw(table_of(REAL_KEYS["scenarios"]))}
        else:
            doc[name] = draw(table_of(REAL_KEYS.get(name, ["k"])))
    if draw(st.booleans()):
        doc["junk"] = draw(values)
    return doc


def table_of(keys: list[str]):
    return st.dictionaries(st.sampled_from([*keys, "bogus"]), values, max_size=4)


def toml_text(doc: dict) -> str:
    # 10**400 has no TOML writer: put it in by hand where it stands.
    text = tomlkit.dumps(_without_huge(doc))
    return text.replace("424242424242", "1" + "0" * 400)


def _without_huge(value):
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**63 - 1:
        return 424242424242
    if isinstance(value, dict):
        return {k: _without_huge(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_without_huge(v) for v in value]
    return value


def answer(capsys, argv: list[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


QUIET = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]


@settings(max_examples=EXAMPLES, derandomize=True, deadline=None, suppress_health_check=QUIET)
@given(doc=tables())
def test_any_configuration_is_accepted_or_refused_in_one_line(capsys, tmp_path, doc):
    try:
        text = toml_text(doc)
    except Exception:  # not expressible as TOML (a key tomlkit refuses): nothing to test
        return
    # One file, written anew for each example (a folder made and removed each time costs more
    # than the command).
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    code, out, err = answer(capsys, ["config", "--config", str(path)])
    assert code in (0, 2), (text, err)
    assert "Traceback" not in err
    if code == 2:
        assert out == "", text
        assert len(err.splitlines()) == 1 and err.startswith("rrp-arm: error: "), err


@settings(max_examples=40, derandomize=True, deadline=None, suppress_health_check=QUIET)
@given(arm=table_of(REAL_KEYS["arm"]))
def test_any_arm_is_checked_or_refused_in_one_line(capsys, tmp_path, arm):
    path = tmp_path / "arm.toml"  # one file, written anew for each example
    try:
        path.write_text(toml_text({"arm": arm}), encoding="utf-8")
    except Exception:
        return
    code, out, err = answer(capsys, ["check", "--samples", "2", "--config", str(path)])
    assert code in (0, 1, 2), err  # 1: a check failed for an extreme arm, reported as such
    assert "Traceback" not in err and "internal error" not in err
    if code == 2:
        assert len(err.splitlines()) == 1, err


# The public API's hostile classes: each refused with the package's own error, in one line.


def _one_line(error: Exception) -> str:
    assert "\n" not in str(error) and "pydantic" not in str(error), str(error)
    return str(error)


def test_run_config_with_a_table_that_is_not_a_table():
    with pytest.raises(ConfigError) as info:
        RunConfig(arm="x")
    assert _one_line(info.value) == "<config>: [arm] must be a table"
    with pytest.raises(ConfigError, match=r"unknown table \[bogus\]: expected one of arm, plan"):
        RunConfig(bogus={})


def test_load_config_of_something_not_a_path():
    with pytest.raises(ConfigError) as info:
        load_config(123)
    assert _one_line(info.value) == "123: expected the path of a TOML file"


def test_arm_parameters_with_an_integer_beyond_floats():
    with pytest.raises(ParameterError) as info:
        ArmParameters(l1=10**400)
    assert _one_line(info.value).endswith("0: expected a finite number")
    assert info.value.field == "l1"


def test_scenario_payload_of_an_unknown_scenario():
    with pytest.raises(UnknownNameError) as info:
        RunConfig().scenario_payload("nope")
    assert _one_line(info.value) == (
        "unknown scenario 'nope': expected one of nominal, perturbed-start, heavy-payload, friction"
    )


def test_a_plan_too_long_to_simulate_is_blamed_on_the_plan():
    with pytest.raises(ConfigError) as info:
        from_dict({"plan": {"T": 1e300, "dt": 1e299}})
    assert _one_line(info.value).startswith("<config>: [plan] T = 1e+300: expected a motion that")
    # A period too short for a sane plan is still the period's fault.
    with pytest.raises(ConfigError, match=r"^<config>: \[control\] invalid parameter period"):
        from_dict({"control": {"period": 1e-12}})


@pytest.mark.parametrize(
    ("scenarios", "first", "second"),
    [
        ({"NOMINAL": {}}, "nominal", "NOMINAL"),
        ({"My-Case": {}, "my-case": {}}, "My-Case", "my-case"),
    ],
)
def test_scenario_names_that_differ_only_in_case(scenarios, first, second):
    with pytest.raises(ConfigError) as info:
        from_dict({"scenarios": scenarios})
    assert _one_line(info.value) == (
        f"<config>: scenario names {first!r} and {second!r} differ only in case: expected names "
        "that do not share an output folder on any file system"
    )


def test_as_real_with_an_integer_beyond_floats():
    # The argument checks of the other public functions (plan durations, tolerances, gains).
    with pytest.raises(ParameterError) as info:
        as_real("T", 10**400, "a duration > 0 [s]", gt=0.0)
    assert _one_line(info.value).endswith("0: expected a duration > 0 [s]")
