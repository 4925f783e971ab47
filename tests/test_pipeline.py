"""`rrp-arm run`, `config` and `report`: outputs, atomic folders, and bad input."""

import csv
import json
import subprocess
import sys
import tomllib

import pinocchio as pin
import pytest

import rrp_arm
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.arm.urdf import render_urdf
from rrp_arm.io import pipeline
from rrp_arm.io.plots import FIGURES
from rrp_arm.io.tables import PLAN_COLUMNS, SIMULATION_COLUMNS
from rrp_arm.study.config import RunConfig

SCENARIOS = ("nominal", "perturbed-start", "heavy-payload")


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "rrp_arm", *args],
        capture_output=True,
        text=True,
        check=False,
        cwd=cwd,
    )


@pytest.fixture(scope="module")
def results():
    return pipeline.run(RunConfig())


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    """One full `rrp-arm run` through the command line, figures included."""
    folder = tmp_path_factory.mktemp("run") / "out"
    result = cli("run", "--out", str(folder))
    assert result.returncode == 0, result.stderr
    return folder


def test_run_writes_the_documented_files(out):
    assert sorted(p.name for p in out.iterdir()) == sorted([*SCENARIOS, "summary.json"])
    for name in SCENARIOS:
        files = {p.name for p in (out / name).iterdir()}
        expected = {"plan.csv", "simulation.csv", "efforts.csv", "animation.html"}
        expected |= {f"{f}.{ext}" for f in FIGURES for ext in ("png", "svg")}
        assert files == expected


def test_csv_columns_and_rows(out):
    with (out / "nominal" / "plan.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == PLAN_COLUMNS
    assert len(rows) == 2002
    assert float(rows[1][0]) == 0.0 and float(rows[-1][0]) == 2.0
    with (out / "nominal" / "simulation.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == SIMULATION_COLUMNS
    assert len(rows) == 2002
    assert all(len(r) == len(SIMULATION_COLUMNS) for r in rows)


def test_summary_json(out):
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary)[:3] == ["parameters", "plan", "scenarios"]
    assert summary["parameters"] == ArmParameters().as_dict()
    assert summary["plan"] == {"A": [0.35, 0.0, 0.5], "B": [0.0, 0.35, 0.7], "T": 2.0,
                               "profile": "quintic"}  # fmt: skip
    assert list(summary["scenarios"]) == list(SCENARIOS)
    for record in summary["scenarios"].values():
        assert list(record) == [
            "max_ee_error_ratio", "final_ee_error_ratio", "limit_violation_time", "status",
            "nfev", "wall_s", "controllers",
        ]  # fmt: skip
        assert list(record["controllers"]) == ["open-loop"]
        assert record["controllers"]["open-loop"]["max_abs_tau"][2] > 8.0
    nominal = summary["scenarios"]["nominal"]
    assert nominal["status"] == "tracked" and nominal["max_ee_error_ratio"] <= 1e-6
    assert nominal["limit_violation_time"] is None
    assert summary["scenarios"]["heavy-payload"]["status"] == "diverged"
    assert summary["versions"]["rrp_arm"] == rrp_arm.__version__
    assert summary["versions"]["pin"] == pin.__version__
    assert summary["config"]["solver"] == {"rtol": 1e-10, "atol": 1e-12, "torque_interp": "exact"}


def test_outputs_are_byte_identical_between_runs(results, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    pipeline.write_run(results, a, plots=False)
    pipeline.write_run(pipeline.run(RunConfig()), b, plots=False)
    for name in SCENARIOS:
        for f in ("plan.csv", "simulation.csv"):
            assert (a / name / f).read_bytes() == (b / name / f).read_bytes()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for s in (sa, sb):
        for record in s["scenarios"].values():
            for field in pipeline.TIMING_FIELDS:
                record.pop(field)
                for c in record["controllers"].values():
                    c.pop(field)
    assert sa == sb


def test_existing_folder_is_refused_and_left_alone(out):
    before = (out / "summary.json").read_bytes()
    result = cli("run", "nominal", "--out", str(out))
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"rrp-arm: error: cannot write {out}: the folder exists (use --force to replace what a "
        "run writes)"
    ]
    assert (out / "summary.json").read_bytes() == before


def test_force_replaces_only_what_the_run_writes(results, tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    (folder / "nominal").mkdir()
    (folder / "nominal" / "stale.csv").write_text("old")
    single = pipeline.RunResults(results.config, results.scenarios[:1])
    pipeline.write_run(single, folder, force=True, plots=False)
    assert (folder / "notes.txt").read_text() == "mine"
    assert not (folder / "nominal" / "stale.csv").exists()  # the run's own folder is replaced
    assert (folder / "nominal" / "plan.csv").exists()
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]


def test_an_interrupted_run_leaves_no_folder(results, tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "plot_plan", fail)
    with pytest.raises(KeyboardInterrupt):
        pipeline.write_run(results, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "toml", "message"),
    [
        (["run", "wobbly"], None, "unknown scenario 'wobbly': expected one of nominal, "),
        (["run"], "[plan]\nT = 0\n", "[plan] invalid parameter T=0: expected a duration > 0"),
        (["run"], "[plan]\nT = -2.0\n", "invalid parameter T=-2.0"),
        (["run"], "[solver]\nrtol = 0\n", "[solver] invalid parameter rtol=0: expected a"),
        (["run"], "[solver]\natol = -1.0\n", "[solver] invalid parameter atol=-1.0"),
        (["run"], "[plan]\nB = [0.9, 0.0, 0.4]\n", "B = (0.9000, 0.0000, 0.4000) m is not"),
        (["run", "--config", "/no/such.toml"], None, "/no/such.toml: cannot read it"),
        (["run", "--torque-interp", "cubic"], None, "invalid choice: 'cubic'"),
        (["config", "--config", "/no/such.toml"], None, "/no/such.toml: cannot read it"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, toml, message):
    argv = list(args)
    if toml is not None:
        (tmp_path / "bad.toml").write_text(toml)
        argv += ["--config", str(tmp_path / "bad.toml")]
    if argv[0] == "run":
        argv += ["--out", str(tmp_path / "out")]
    result = cli(*argv)
    assert result.returncode == 2, result.stdout
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert message in lines[0]
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()


def test_urdf_of_another_arm_is_refused(tmp_path):
    other = tmp_path / "long.urdf"
    other.write_text(render_urdf(ArmParameters(l2=0.3)))
    result = cli("run", "nominal", "--urdf", str(other), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert "the [arm] parameters put it at" in result.stderr
    assert not (tmp_path / "out").exists()


def test_config_prints_toml_that_reads_back():
    result = cli("config")
    assert result.returncode == 0
    assert tomllib.loads(result.stdout)["solver"]["torque_interp"] == "exact"


def test_report_writes_check_and_markdown(report_dir):
    folder = report_dir
    check = json.loads((folder / "check.json").read_text())
    assert check["passed"] is True and check["samples"] == 1000
    text = (folder / "report.md").read_text()
    assert "| nominal | 0.5 | tracked |" in text
    assert "| heavy-payload | computed-torque |" in text
    assert "## Sensitivity sweeps" in text and "(sweep/map_open-loop.png)" in text
    summary = json.loads((folder / "summary.json").read_text())
    for name in ("perturbed-start", "heavy-payload"):
        ct = summary["scenarios"][name]["controllers"]["computed-torque"]
        assert ct["final_ee_error_ratio"] < 1e-3
    assert (folder / "heavy-payload" / "pd" / "simulation.csv").exists()
    assert (folder / "sweep" / "map_computed-torque.csv").exists()
    for name in SCENARIOS:
        for figure in FIGURES:
            assert (folder / name / f"{figure}.png").exists()


def _without_timing(document):
    if isinstance(document, dict):
        return {
            k: _without_timing(v) for k, v in document.items() if k not in pipeline.TIMING_FIELDS
        }
    if isinstance(document, list):
        return [_without_timing(v) for v in document]
    return document


def test_two_reports_write_the_same_csv_and_json_bytes(report_dir, tmp_path):
    second = tmp_path / "again"
    result = cli("report", "--out", str(second))
    assert result.returncode == 0, result.stderr
    files = sorted(p.relative_to(report_dir) for p in report_dir.rglob("*.csv"))
    assert len(files) > 20
    for name in files:
        assert (second / name).read_bytes() == (report_dir / name).read_bytes(), name
    for name in sorted(p.relative_to(report_dir) for p in report_dir.rglob("*.json")):
        a, b = (json.loads((d / name).read_text()) for d in (report_dir, second))
        assert _without_timing(a) == _without_timing(b), name
        # Only the timing fields differ, and the rest is byte-for-byte the same layout.
        assert json.dumps(_without_timing(a)) == json.dumps(_without_timing(b))
