import tomllib

import pytest

from rrp_arm.study.config import (
    SCENARIO_NAMES,
    ConfigError,
    RunConfig,
    dump_toml,
    from_dict,
    load_config,
)


def test_default_toml_has_every_key_and_reads_back():
    text = dump_toml(RunConfig())
    doc = tomllib.loads(text)
    assert list(doc) == ["arm", "plan", "solver", "control", "scenarios"]
    assert list(doc["control"]) == ["omega_n", "zeta", "period", "continuous"]
    assert list(doc["arm"]) == ["l1", "l2", "l", "l4", "d", "rho", "M", "g"]
    assert list(doc["plan"]) == ["A", "B", "T", "profile", "dt"]
    assert list(doc["solver"]) == ["rtol", "atol", "torque_interp"]
    assert list(doc["scenarios"]) == list(SCENARIO_NAMES)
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
        ("[planner]\n", "unknown key 'planner' in [top level]: expected one of arm, plan,"),
        ("[control]\nomega_n = 0\n", "[control] invalid parameter omega_n=0: expected a number"),
        ("[control]\ncontinuous = 1\n", "[control] invalid parameter continuous=1: expected true"),
        ("[plan]\nT = 0.0\n", "[plan] invalid parameter T=0.0: expected a duration > 0 [s]"),
        ("[plan]\nT = -1\n", "[plan] invalid parameter T=-1: expected a duration > 0 [s]"),
        ("[plan]\ndt = nan\n", "[plan] invalid parameter dt=nan"),
        ('[plan]\nT = "two"\n', "[plan] invalid parameter T='two'"),
        ("[plan]\nA = [0.35, 0.0]\n", "[plan] invalid parameter A=[0.35, 0.0]"),
        ('[plan]\nprofile = "linear"\n', "unknown profile 'linear': expected one of quintic"),
        ("[solver]\nrtol = 0.0\n", "[solver] invalid parameter rtol=0.0: expected a tolerance"),
        ("[solver]\natol = -1e-9\n", "[solver] invalid parameter atol=-1e-09"),
        ("[solver]\nrtol = 2.0\n", "[solver] invalid parameter rtol=2.0"),
        ("[arm]\nl1 = -0.4\n", "[arm] invalid parameter l1=-0.4: expected a length > 0 [m]"),
        ("[arm]\nM = inf\n", "[arm] invalid parameter M=inf: expected a finite number"),
        ("[scenarios.wobbly]\n", "unknown scenario [scenarios.wobbly]: expected one of nominal,"),
        ("[scenarios.nominal]\nM = -1\n", "[scenarios.nominal] invalid parameter M=-1"),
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
