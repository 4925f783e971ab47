"""Hypothesis writes hostile configuration files; every one is accepted or refused in one line.

Random tables (the real ones and others), keys (real and not), types (numbers from 1e-320 to
1e308, integers beyond any float, booleans, strings, arrays, nested tables) and magnitudes: the
command line must answer exit 0, or exit 2 with one line on stderr and nothing on stdout; never
a traceback, never exit 1 or 3.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import tomlkit
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rrp_arm.app.cli import main
from rrp_arm.study.schema import TABLES

REAL_KEYS = {name.split(".")[0]: list(schema.model_fields) for name, schema in TABLES.items()}
EXAMPLES = 300  # in every run of the suite, CI included

magnitudes = st.sampled_from([0.0, 1e-320, 1e-300, 1e-12, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e12,
                              1e300, 1e308, float("inf"), float("nan")])  # fmt: skip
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
def test_any_configuration_is_accepted_or_refused_in_one_line(capsys, doc):
    try:
        text = toml_text(doc)
    except Exception:  # not expressible as TOML (a key tomlkit refuses): nothing to test
        return
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "hostile.toml"
        path.write_text(text, encoding="utf-8")
        code, out, err = answer(capsys, ["config", "--config", str(path)])
    assert code in (0, 2), (text, err)
    assert "Traceback" not in err
    if code == 2:
        assert out == "", text
        assert len(err.splitlines()) == 1 and err.startswith("rrp-arm: error: "), err


@settings(max_examples=40, derandomize=True, deadline=None, suppress_health_check=QUIET)
@given(arm=table_of(REAL_KEYS["arm"]))
def test_any_arm_is_checked_or_refused_in_one_line(capsys, arm):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "arm.toml"
        try:
            path.write_text(toml_text({"arm": arm}), encoding="utf-8")
        except Exception:
            return
        code, out, err = answer(capsys, ["check", "--samples", "2", "--config", str(path)])
    assert code in (0, 1, 2), err  # 1: a check failed for an extreme arm, reported as such
    assert "Traceback" not in err and "internal error" not in err
    if code == 2:
        assert len(err.splitlines()) == 1, err
