import tomllib
from pathlib import Path

import pytest

from rrp_arm._validation import declared
from rrp_arm.exceptions import ConfigError
from rrp_arm.study.config import RunConfig, config_markdown, dump_toml, from_dict, load_config
from rrp_arm.study.schema import DEFAULT_SCENARIOS, TABLES

REPO = Path(__file__).resolve().parent.parent


def test_default_toml_has_every_key_and_reads_back():
    text = dump_toml(RunConfig())
    doc = tomllib.loads(text)
    tables = ["arm", "plan", "solver", "sim", "control", "sweep", "identify", "report", "scenarios"]
    assert list(doc) == tables
    assert list(doc["control"]) == ["omega_n", "zeta", "period", "continuous", "gamma"]
    assert list(doc["arm"]) == [
        *("l1", "l2", "l", "l4", "d", "rho", "M", "g"),
        *("effort_limit", "velocity_limit", "damping", "friction"),
    ]
    assert list(doc["plan"]) == [
        "path",
        "A",
        "B",
        "points",
        "joints",
        "file",
        "spline_lam",
        "profile",
        "T",
        "margin",
        "dt",
    ]
    assert list(doc["solver"]) == ["rtol", "atol", "torque_interp"]
    assert list(doc["scenarios"]) == list(DEFAULT_SCENARIOS)
    assert doc["sweep"]["dz_count"] == 41 and doc["sweep"]["map_M_count"] == 21
    assert doc["scenarios"]["perturbed-start"]["start_offset"] == [0.0, 0.0, 0.01]
    assert doc["scenarios"]["heavy-payload"]["M"] == 0.6
    assert from_dict(doc).as_dict() == RunConfig().as_dict()
    for line in text.splitlines():
        if "=" in line:
            assert "#" in line, f"no comment on {line!r}"
    assert "[m]" in text and "[s]" in text and "[kg]" in text


def test_a_file_overrides_only_what_it_names(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text('[plan]\nT = 3.0\nprofile = "cubic"\n[scenarios.heavy-payload]\nM = 0.8\n')
    config = load_config(path)
    assert (config.plan.T, config.plan.profile, config.plan.dt) == (3.0, "cubic", 0.001)
    assert config.scenario_payload("heavy-payload") == 0.8
    assert config.scenario_payload("nominal") == 0.5
    assert config.arm == RunConfig().arm


def test_scenario_payload_follows_the_nominal_one_unless_given(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[arm]\nM = 0.7\n")
    config = load_config(path)
    assert config.scenario_payload("nominal") == 0.7
    assert config.scenario_payload("perturbed-start") == 0.7
    assert config.scenario_payload("heavy-payload") == 0.6


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[arm]\nmass = 1.0\n", "unknown key 'mass' in [arm]: expected one of l1, l2, l, l4, d,"),
        (
            "[planner]\n",
            "unknown table [planner]: expected one of arm, plan, solver, sim, control, sweep, "
            "identify, report, scenarios",
        ),
        (
            "[control]\nomega_n = 0\n",
            "[control] omega_n = 0: expected a finite number in (0, 10000] [rad/s]",
        ),
        ("[control]\ncontinuous = 1\n", "[control] continuous = 1: expected true or false"),
        ("[plan]\nT = 0.0\n", "[plan] T = 0.0: expected a finite number > 0 [s]"),
        ("[plan]\nT = -1\n", "[plan] T = -1: expected a finite number > 0 [s]"),
        ("[plan]\ndt = nan\n", "[plan] dt = nan: expected a finite number > 0 [s]"),
        ('[plan]\nT = "two"\n', "[plan] T = 'two': expected a finite number > 0 [s]"),
        ("[plan]\nA = [0.35, 0.0]\n", "[plan] A = [0.35, 0.0]: expected 3 numbers [m]"),
        (
            '[plan]\nprofile = "linear"\n',
            "[plan] profile = 'linear': expected one of 'quintic', 'cubic'",
        ),
        ("[solver]\nrtol = 0.0\n", "[solver] rtol = 0.0: expected a finite number in [1e-13, 1)"),
        ("[solver]\natol = -1e-9\n", "[solver] atol = -1e-09: expected a finite number in (0, 1)"),
        ("[solver]\nrtol = 2.0\n", "[solver] rtol = 2.0: expected a finite number in [1e-13, 1)"),
        ("[arm]\nl1 = -0.4\n", "[arm] l1 = -0.4: expected a finite number > 0 [m]"),
        ("[arm]\nM = inf\n", "[arm] M = inf: expected a finite number in [0, 1e+06] [kg]"),
        ("[scenarios.sweep]\n", "scenario name 'sweep' is reserved for an output folder"),
        ("[scenarios.identify]\n", "scenario name 'identify' is reserved for an output folder"),
        ('[sweep]\ncontrollers = ["pid"]\n', "[sweep] controllers: unknown controller 'pid'"),
        ("[sweep]\nM_min = 0.9\n", "[sweep] M_min = 0.9 is above M_max = 0.8"),
        ("[sweep]\ndz_count = 2.5\n", "[sweep] dz_count = 2.5: expected an integer in [1, 100000]"),
        ("[control]\nperiod = 0.0007\n", "[control] invalid parameter period=0.0007: expected"),
        (
            "[scenarios.nominal]\nM = -1\n",
            "[scenarios.nominal] M = -1: expected a finite number in [0, 1e+06] [kg]",
        ),
        ("[scenarios.nominal]\nspeed = 1\n", "unknown key 'speed' in [scenarios.nominal]"),
        ("arm = 3\n", "[arm] must be a table"),
        ("[plan\n", "not valid TOML"),
    ],
)
def test_bad_files_are_refused_naming_table_and_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert message in str(info.value)
    assert str(info.value).startswith(f"{path}: ")
    assert "\n" not in str(info.value)


def test_unreadable_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read it: No such file or directory"):
        load_config(tmp_path / "missing.toml")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_config(binary)


def test_a_file_defines_new_scenarios_and_keeps_the_defaults(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        "[scenarios.my-case]\nstart_offset = [0.0, 0.005, 0.0]\nM = 0.55\n"
        "[scenarios.perturbed-start]\nM = 0.7\n"
    )
    config = load_config(path)
    assert list(config.scenarios) == [*DEFAULT_SCENARIOS, "my-case"]
    assert config.scenarios["my-case"].start_offset == (0.0, 0.005, 0.0)
    assert config.scenario_payload("my-case") == 0.55
    # A default scenario's table changes only the keys it names.
    assert config.scenarios["perturbed-start"].start_offset == (0.0, 0.0, 0.01)
    assert config.scenario_payload("perturbed-start") == 0.7


def test_every_key_is_documented_in_the_schema_and_the_readme():
    lines = config_markdown()
    keys = [(table, name) for table, schema in TABLES.items() for name in declared(schema)]
    assert len(lines) == 2 + len(keys)
    for table, schema in TABLES.items():
        for name, field in declared(schema).items():
            assert field.description, f"[{table}] {name} has no description"
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    block = readme.partition("<!-- config:start -->\n")[2].partition("\n<!-- config:end -->")[0]
    assert block == "\n".join(lines), "README's configuration table drifted: run make report"


def test_with_changes_validates_like_a_file():
    config = RunConfig().with_changes(control={"continuous": True}, plan={"T": 3.0})
    assert config.control.continuous is True and config.plan.T == 3.0
    with pytest.raises(
        ConfigError, match=r"\[control\] zeta = -1: expected a finite number in \(0, 1000\]"
    ):
        RunConfig().with_changes(control={"zeta": -1})


def test_with_changes_validates_only_the_tables_it_changes():
    config = RunConfig()
    changed = config.with_changes(solver={"torque_interp": "linear"}, scenarios={"mine": {}})
    assert changed.solver.torque_interp == "linear" and changed.solver.rtol == config.solver.rtol
    assert changed.sweep is config.sweep and changed.arm is config.arm  # kept as validated
    assert list(changed.scenarios) == [*DEFAULT_SCENARIOS, "mine"]
    # The checks across tables run again: this period does not fit the plan.
    with pytest.raises(ConfigError, match=r"\[control\] invalid parameter period=0.0007"):
        config.with_changes(control={"period": 0.0007})
