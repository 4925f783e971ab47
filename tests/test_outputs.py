"""`rrp-arm run`, `config` and `report`: the output layout, documents, atomic folders, bad input."""

import contextlib
import csv
import io
import json
import os
import re
import time
import tomllib
from functools import partial

import numpy as np
import pinocchio as pin
import pytest
from conftest import in_process

import rrp_arm
from rrp_arm.app.cli import main
from rrp_arm.arm.model import render_urdf
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.io import writers
from rrp_arm.io.layout import ESTIMATE_FIGURES, PLAN_FIGURES, SIMULATION_FIGURES
from rrp_arm.io.tables import PLAN_COLUMNS, SIMULATION_COLUMNS, json_text
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import TIMING_FIELDS, StudyResults, run_study

SCENARIOS = ("nominal", "perturbed-start", "heavy-payload", "friction")
CONTROLLERS = ("open-loop", "pd", "computed-torque", "adaptive")


def figures(names):
    return {f"{f}.{ext}" for f in names for ext in ("png", "svg")}


def quiet_main(argv: list[str]) -> tuple[int, str]:
    """The command line in this process, its output kept: (exit code, stderr)."""
    stderr = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
        code = main(argv)
    return code, stderr.getvalue()


@pytest.fixture(scope="module")
def results():
    return run_study(RunConfig())


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    """One `rrp-arm run` through the command line, tables only (the report has the figures)."""
    folder = tmp_path_factory.mktemp("run") / "out"
    code, err = quiet_main(["run", "--tables-only", "--out", str(folder)])
    assert code == 0, err
    return folder


def test_run_writes_the_documented_files(out):
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*SCENARIOS, ".rrp-arm", "plan", "summary.json"]
    )
    assert sorted(p.name for p in (out / ".rrp-arm").iterdir()) == ["lock", "manifest.json"]
    assert {p.name for p in (out / "plan").iterdir()} == {"plan.csv"}
    for name in SCENARIOS:
        assert [p.name for p in (out / name).iterdir()] == ["open-loop"]
        files = {p.name for p in (out / name / "open-loop").iterdir()}
        assert files == {"simulation.csv", "efforts.csv"}


def test_csv_columns_and_rows(out):
    with (out / "plan" / "plan.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == PLAN_COLUMNS
    assert len(rows) == 2002
    assert float(rows[1][0]) == 0.0 and float(rows[-1][0]) == 2.0
    with (out / "nominal" / "open-loop" / "simulation.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == SIMULATION_COLUMNS
    assert len(rows) == 2002
    assert all(len(r) == len(SIMULATION_COLUMNS) for r in rows)


def test_summary_json(out):
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["config", "plan", "scenarios", "versions"]
    assert summary["config"]["arm"] == ArmParameters().as_dict()
    assert summary["config"]["plan"] == {
        "path": "line",
        "A": [0.35, 0.0, 0.5],
        "B": [0.0, 0.35, 0.7],
        "points": [],
        "joints": [],
        "file": "",
        "spline_lam": 0.0,
        "profile": "quintic",
        "T": 2.0,
        "margin": 0.9,
        "dt": 0.001,
    }
    assert summary["plan"]["length"] == pytest.approx(0.5338539126, rel=1e-9)
    assert summary["plan"]["max_abs_tau"][2] > 8.0
    assert list(summary["scenarios"]) == list(SCENARIOS)
    for record in summary["scenarios"].values():
        assert list(record) == ["start_offset", "M", "friction", "controllers"]
        assert list(record["controllers"]) == ["open-loop"]
        assert list(record["controllers"]["open-loop"]) == [
            "status", "max_ee_error_ratio", "final_ee_error_ratio",
            "max_ee_error_ratio_after_0_5_s", "limit_violation_time", "limit_violation",
            "end_time", "nfev", "wall_s", "max_abs_tau", "saturated_s", "contacts", "final_q",
        ]  # fmt: skip
    assert summary["scenarios"]["perturbed-start"]["start_offset"] == [0.0, 0.0, 0.01]
    assert summary["scenarios"]["heavy-payload"]["M"] == 0.6
    assert summary["scenarios"]["friction"]["friction"] == [0.02, 0.3, 1.0]
    assert summary["scenarios"]["nominal"]["friction"] == [0.0, 0.0, 0.0]
    nominal = summary["scenarios"]["nominal"]["controllers"]["open-loop"]
    assert nominal["status"] == "tracked" and nominal["max_ee_error_ratio"] <= 1e-6
    assert nominal["limit_violation_time"] is None
    heavy = summary["scenarios"]["heavy-payload"]["controllers"]["open-loop"]
    assert heavy["status"] == "diverged"
    # With the stops: θ2 lands on its lower stop, then d3 runs out to its upper one; stopping
    # d3 throws θ2 off its stop (which cannot pull), and the two land again, smaller each time,
    # until the arm rests on both.
    assert heavy["limit_violation"] == "theta2 reached its lower stop -1.5708 rad"
    assert heavy["limit_violation_time"] == pytest.approx(0.629, abs=1e-3)
    pairs = [(c["joint"], c["limit"]) for c in heavy["contacts"]]
    assert pairs[:2] == [("theta2", "lower"), ("d3", "upper")] and len(pairs) <= 20
    assert set(pairs) == {("theta2", "lower"), ("d3", "upper")}
    sizes = [abs(c["impulse"]) for c in heavy["contacts"]]
    assert sizes[2] < sizes[0] and sizes[-1] < 1e-3 * max(sizes)
    assert heavy["contacts"][0]["t"] == heavy["limit_violation_time"]
    assert heavy["contacts"][0]["impulse"] > 0 > heavy["contacts"][1]["impulse"]  # pushed back
    assert heavy["final_q"][1:] == [-np.pi / 2, 0.5]
    assert summary["versions"]["rrp_arm"] == rrp_arm.__version__
    assert summary["versions"]["pin"] == pin.__version__
    assert summary["config"]["solver"] == {"rtol": 1e-10, "atol": 1e-12, "torque_interp": "exact"}


def test_a_controller_writes_the_same_bytes_alone_or_with_the_others(tmp_path, capsys):
    alone, together = tmp_path / "alone", tmp_path / "all"
    for folder, controller in ((alone, "pd"), (together, "all")):
        argv = ["run", "nominal", "--controller", controller, "--tables-only", "--out", str(folder)]
        code, _, err = in_process(capsys, argv)
        assert code == 0, err
    assert sorted(p.name for p in (together / "nominal").iterdir()) == sorted(CONTROLLERS)
    # Tables only: no figure and no animation page.
    assert {p.suffix for p in together.rglob("*") if p.is_file()} == {".csv", ".json", ""}
    for name in ("simulation.csv", "efforts.csv"):
        a = (alone / "nominal" / "pd" / name).read_bytes()
        assert a == (together / "nominal" / "pd" / name).read_bytes()
    assert (alone / "plan" / "plan.csv").read_bytes() == (
        together / "plan" / "plan.csv"
    ).read_bytes()


def test_a_scenario_defined_only_in_a_file_runs(tmp_path, capsys):
    (tmp_path / "mine.toml").write_text(
        "[scenarios.my-case]\nstart_offset = [0.0, 0.008, 0.0]\nM = 0.55\n"
    )
    out = tmp_path / "out"
    argv = ["run", "my-case", "--config", str(tmp_path / "mine.toml"), "--out", str(out),
            "--controller", "computed-torque", "--tables-only"]  # fmt: skip
    code, stdout, err = in_process(capsys, argv)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    record = summary["scenarios"]["my-case"]
    assert record["start_offset"] == [0.0, 0.008, 0.0] and record["M"] == 0.55
    ct = record["controllers"]["computed-torque"]
    assert ct["status"] == "converged" and ct["final_ee_error_ratio"] < 1e-3
    assert (out / "my-case" / "computed-torque" / "simulation.csv").exists()
    assert "my-case" in stdout


def test_outputs_are_byte_identical_between_runs(results, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder, study in ((a, results), (b, run_study(RunConfig()))):
        writers.write_output(folder, lambda stage, s=study: writers.write_study(s, stage,
                             plots=False, animations=False))  # fmt: skip
    assert (a / "plan" / "plan.csv").read_bytes() == (b / "plan" / "plan.csv").read_bytes()
    for name in SCENARIOS:
        f = "open-loop/simulation.csv"
        assert (a / name / f).read_bytes() == (b / name / f).read_bytes()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert _without_timing(sa) == _without_timing(sb)


def test_write_study_returns_the_document_it_wrote(results, tmp_path):
    # Built once: what is printed can come from the document summary.json holds.
    document = writers.write_study(results, tmp_path, plots=False, animations=False)
    written = (tmp_path / "summary.json").read_text(encoding="utf-8")
    assert written == json_text(document)


def test_existing_folder_is_refused_and_left_alone(out, capsys):
    before = (out / "summary.json").read_bytes()
    code, _, err = in_process(capsys, ["run", "nominal", "--out", str(out)])
    assert code == 2
    assert err.splitlines() == [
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
    single = StudyResults(results.setup, {"nominal": results.runs["nominal"]})
    writers.write_output(
        folder, lambda stage: writers.write_study(single, stage, plots=False), force=True
    )
    assert (folder / "notes.txt").read_text() == "mine"
    # A file the user put inside an output folder is theirs: it stays.
    assert (folder / "nominal" / "stale.csv").read_text() == "old"
    assert (folder / "nominal" / "open-loop" / "simulation.csv").exists()
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == [".rrp-arm"]
    assert sorted(p.name for p in (folder / ".rrp-arm").iterdir()) == ["lock", "manifest.json"]


def test_an_interrupted_run_leaves_no_folder(results, tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("rrp_arm.io.plots.plot_plan", fail)
    with pytest.raises(KeyboardInterrupt):
        writers.write_output(tmp_path / "out", lambda stage: writers.write_study(results, stage))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("args", "toml", "message"),
    [
        (["run", "wobbly"], None, "unknown scenario 'wobbly': expected one of nominal, "),
        (["run"], "[plan]\nT = 0\n", "[plan] T = 0: expected a finite number > 0 [s]"),
        (["run"], "[plan]\nT = -2.0\n", "[plan] T = -2.0: expected"),
        (
            ["run"],
            "[solver]\nrtol = 0\n",
            "[solver] rtol = 0: expected a finite number in [1e-13, 1)",
        ),
        (["run"], "[solver]\natol = -1.0\n", "[solver] atol = -1.0: expected"),
        (["run"], "[plan]\nB = [0.9, 0.0, 0.4]\n", "B = (0.9000, 0.0000, 0.4000) m is not"),
        (["run", "--config", "/no/such.toml"], None, "/no/such.toml: cannot read it"),
        (["run", "--torque-interp", "cubic"], None, "invalid choice: 'cubic'"),
        (["config", "--config", "/no/such.toml"], None, "/no/such.toml: cannot read it"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, args, toml, message):
    argv = list(args)
    if toml is not None:
        (tmp_path / "bad.toml").write_text(toml)
        argv += ["--config", str(tmp_path / "bad.toml")]
    if argv[0] == "run":
        argv += ["--out", str(tmp_path / "out")]
    code, out, err = in_process(capsys, argv)
    assert code == 2, out
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert message in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_urdf_of_another_arm_is_refused(tmp_path, capsys):
    other = tmp_path / "long.urdf"
    other.write_text(render_urdf(ArmParameters(l2=0.3)))
    argv = ["run", "nominal", "--urdf", str(other), "--out", str(tmp_path / "out")]
    code, _, err = in_process(capsys, argv)
    assert code == 2
    assert "the [arm] parameters put it at" in err
    assert not (tmp_path / "out").exists()


def test_config_prints_toml_that_reads_back(capsys):
    code, out, _ = in_process(capsys, ["config"])
    assert code == 0
    assert tomllib.loads(out)["solver"]["torque_interp"] == "exact"


def test_report_writes_check_and_markdown(report_dir):
    folder = report_dir
    check = json.loads((folder / "check.json").read_text())
    assert check["passed"] is True and check["samples"] == 1000 and check["edge_states"] == 12
    assert set(check["skew"]) == {"skew_cf", "skew_pin"}
    text = (folder / "report.md").read_text()
    assert "| nominal | (0, 0, 0) | 0.5 | tracked |" in text
    assert "| heavy-payload | computed-torque |" in text
    assert "**converged** when" in text
    assert "hits theta2's lower stop at t = 0.629 s, then d3's upper stop at t = 0.667 s" in text
    assert "## Sensitivity sweeps" in text and "(sweep/map_open-loop.png)" in text
    summary = json.loads((folder / "summary.json").read_text())
    # The command that wrote it and the versions, no date: report.md is reproducible too.
    versions = ", ".join(f"{name} {v}" for name, v in summary["versions"].items())
    assert versions.startswith(f"rrp_arm {rrp_arm.__version__}, pin {pin.__version__}")
    assert text.splitlines()[2].startswith(f"Written by `rrp-arm report` with {versions}; ")
    assert "make report" not in text and not re.search(r"\b20\d\d-\d\d-\d\d\b", text)
    for name in ("perturbed-start", "heavy-payload"):
        ct = summary["scenarios"][name]["controllers"]["computed-torque"]
        assert ct["final_ee_error_ratio"] < 1e-3
    assert (folder / "sweep" / "map_computed-torque.csv").exists()
    sweep_figures = ("dz", "M", "map_open-loop", "map_computed-torque", "linearisation",
                     "gamma_adaptive")  # fmt: skip
    assert figures(sweep_figures) <= {p.name for p in (folder / "sweep").iterdir()}
    # Every documented file, and nothing else.
    assert {p.name for p in (folder / "plan").iterdir()} == {"plan.csv"} | figures(PLAN_FIGURES)
    for name in SCENARIOS:
        assert sorted(p.name for p in (folder / name).iterdir()) == sorted(CONTROLLERS)
        for controller in CONTROLLERS:
            files = {p.name for p in (folder / name / controller).iterdir()}
            expected = {"simulation.csv", "efforts.csv", "animation.html"}
            expected |= figures(SIMULATION_FIGURES)
            if controller == "adaptive":
                expected |= figures(ESTIMATE_FIGURES)
            assert files == expected, (name, controller)


def test_the_report_runs_the_scenarios_on_the_time_optimal_plan_too(report_dir):
    fast = json.loads((report_dir / "time-optimal" / "summary.json").read_text())
    assert fast["plan"]["T"] == 0.812 and fast["config"]["plan"]["profile"] == "time-optimal"
    assert sorted(fast["scenarios"]) == sorted(SCENARIOS)
    ct = fast["scenarios"]["nominal"]["controllers"]["computed-torque"]
    assert ct["final_ee_error_ratio"] <= 1e-5 and ct["saturated_s"] == [0.0, 0.0, 0.0]
    text = (report_dir / "report.md").read_text()
    assert "## The scenarios on the time-optimal plan" in text
    assert "in T = 0.812 s (time-optimal by TOPP-RA within 0.9 of each velocity" in text
    assert "(time-optimal/plan/torques.png)" in text
    for name in SCENARIOS:
        assert sorted(p.name for p in (report_dir / "time-optimal" / name).iterdir()) == sorted(
            CONTROLLERS
        )
        for controller in CONTROLLERS:  # tables only: `rrp-arm run` on the profile draws them
            run = report_dir / "time-optimal" / name / controller
            assert sorted(p.name for p in run.iterdir()) == ["efforts.csv", "simulation.csv"]


def _without_timing(document):
    if isinstance(document, dict):
        return {k: _without_timing(v) for k, v in document.items() if k not in TIMING_FIELDS}
    if isinstance(document, list):
        return [_without_timing(v) for v in document]
    return document


def test_run_and_check_write_the_reports_csv_and_json_bytes(
    report_dir, report_config, tmp_path, capsys
):
    # The report's study and checker, made again by `run --controller all` and `check` in this
    # process, not the report's: the same bytes (the sweeps' own reproducibility, whatever the
    # process count, is test_batch's).
    again = tmp_path / "again"
    code, _, err = in_process(capsys, ["run", "--controller", "all", "--tables-only", "--config",
                                       str(report_config), "--out", str(again)])  # fmt: skip
    assert code == 0, err
    files = sorted(
        p.relative_to(report_dir)
        for p in report_dir.rglob("*.csv")
        if not {"sweep", "identify", "time-optimal"} & set(p.parts)
    )
    assert len(files) == 33  # the plan, and 16 simulations' states and efforts
    assert sorted(p.relative_to(again) for p in again.rglob("*.csv")) == files
    for name in files:
        assert (again / name).read_bytes() == (report_dir / name).read_bytes(), name
    check = tmp_path / "check.json"
    assert in_process(capsys, ["check", "--json-out", str(check)])[0] == 0
    for name, b in (("summary.json", again / "summary.json"), ("check.json", check)):
        a = json.loads((report_dir / name).read_text())
        b = json.loads(b.read_text())
        assert _without_timing(a) == _without_timing(b), name
        # Only the timing fields differ, and the rest is byte-for-byte the same layout.
        assert json.dumps(_without_timing(a)) == json.dumps(_without_timing(b))


def _mark(folder, name: str) -> None:
    (folder / name).write_text(str(os.getpid()))


def _wait_for(path, seconds: float = 30.0) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists():
        if time.monotonic() > deadline:
            raise AssertionError(f"{path.name} never appeared")
        time.sleep(0.01)


def test_jobs_go_to_whichever_process_is_free(tmp_path):
    # The first job ends only once the last has run: dealt out in turn, its own process would
    # hold later jobs and never get there. Every job runs once.
    n = 9
    jobs = [lambda: (_wait_for(tmp_path / "job8"), _mark(tmp_path, "job0"))]
    jobs += [partial(_mark, tmp_path, f"job{k}") for k in range(1, n)]
    writers.run_jobs(jobs, processes=2)
    pids = {k: (tmp_path / f"job{k}").read_text() for k in range(n)}
    assert len(pids) == n
    assert all(pids[k] != pids[0] for k in range(1, n))  # all taken by the other process


def test_a_failing_job_fails_the_call(tmp_path):
    def fail() -> None:
        raise ValueError("job failed")

    # Raised here if this process took it, or reported from the child that did.
    with pytest.raises((ValueError, RuntimeError), match="job failed"):
        writers.run_jobs([partial(_mark, tmp_path, "a"), fail, partial(_mark, tmp_path, "b")], 2)


def test_after_a_failed_job_no_new_job_starts(tmp_path):
    def fail() -> None:
        _mark(tmp_path, "failed")
        raise ValueError("job failed")

    # The failing job ends the call: the jobs queued after it never start. The other process
    # is busy until then (and a moment more, for the failing one to close the queue).
    def first() -> None:
        _wait_for(tmp_path / "failed")
        time.sleep(0.5)

    later = [partial(_mark, tmp_path, f"later{k}") for k in range(6)]
    with pytest.raises((ValueError, RuntimeError), match="job failed"):
        writers.run_jobs([fail, first, *later], processes=2)
    assert not list(tmp_path.glob("later*"))
