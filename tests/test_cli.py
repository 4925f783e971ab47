import json
import subprocess
import sys

import pytest
from conftest import COMMITTED_URDF, in_process

from rrp_arm.app.cli import main
from rrp_arm.arm.model import render_urdf
from rrp_arm.arm.parameters import ArmParameters


def test_check_json_passes(capsys):
    code, out, err = in_process(capsys, ["check", "--samples", "100", "--seed", "3", "--json"])
    assert code == 0, err
    doc = json.loads(out)
    assert (doc["samples"], doc["seed"], doc["passed"]) == (100, 3, True)
    assert all(entry["max_rel"] <= 1e-10 for entry in doc["checks"].values())


def test_check_table_and_json_out(tmp_path, capsys):
    out = tmp_path / "check.json"
    assert main(["check", "--samples", "20", "--json-out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "max rel error" in table
    assert json.loads(out.read_text())["samples"] == 20


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["check", "--samples", "0"], "expected an integer >= 1, got 0"),
        (["check", "--samples", "-3"], "expected an integer >= 1, got -3"),
        (["check", "--samples", "abc"], "expected an integer >= 1, got 'abc'"),
        (["check", "--seed", "-1"], "expected an integer >= 0, got -1"),
        (["check", "--urdf", "/no/such.urdf"], "/no/such.urdf: cannot read the URDF"),
        (["check", "--json-out", "/no/such/dir/c.json"], "the folder /no/such/dir does not exist"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    code, _, err = in_process(capsys, args)
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert message in lines[0]
    assert lines[0].startswith("rrp-arm")
    assert "Traceback" not in err


def test_check_against_a_different_urdf_exits_1(tmp_path, capsys):
    path = tmp_path / "heavier.urdf"
    path.write_text(render_urdf(ArmParameters(M=0.6)))
    code, out, _ = in_process(capsys, ["check", "--samples", "10", "--urdf", str(path), "--json"])
    assert code == 1
    assert json.loads(out)["passed"] is False


def test_urdf_to_stdout_and_file(tmp_path, capsys):
    code, stdout, _ = in_process(capsys, ["urdf"])
    assert code == 0
    assert stdout == COMMITTED_URDF.read_text()
    out = tmp_path / "arm.urdf"
    assert main(["urdf", "--out", str(out)]) == 0
    assert out.read_text() == COMMITTED_URDF.read_text()


def test_urdf_out_in_missing_folder_leaves_nothing(tmp_path, capsys):
    target = tmp_path / "missing" / "arm.urdf"
    code, _, _ = in_process(capsys, ["urdf", "--out", str(target)])
    assert code == 2
    assert not (tmp_path / "missing").exists()


def test_console_script_is_installed():
    result = subprocess.run(
        [sys.executable, "-c", "import importlib.metadata as m; print(m.entry_points())"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "rrp-arm" in result.stdout and "rrp_arm.__main__:main" in result.stdout


def test_run_and_sweep_work_right_after_make_report(tmp_path, monkeypatch, capsys):
    from rrp_arm.io.output import OutputFolder

    monkeypatch.chdir(tmp_path)
    with OutputFolder("out") as report:  # what `make report` leaves: out/, out/sweep/ its own
        for name in ("summary.json", "sweep/summary.json"):
            (report.stage / name).parent.mkdir(parents=True, exist_ok=True)
            (report.stage / name).write_text("the report's")
        report.commit()
    small = tmp_path / "small.toml"
    small.write_text(
        '[sweep]\ncontrollers = ["open-loop"]\nmap_controllers = ["open-loop"]\ndz_count = 1\n'
        "M_count = 1\nmap_dz_count = 1\nmap_M_count = 1\ngamma_count = 0\n"
    )
    assert main(["run", "nominal", "--tables-only"]) == 0
    assert main(["sweep", "--tables-only", "--config", str(small)]) == 0
    assert (tmp_path / "out-run" / "nominal" / "open-loop" / "simulation.csv").is_file()
    assert (tmp_path / "out-sweep" / "summary.json").is_file()
    assert (tmp_path / "out" / "sweep" / "summary.json").read_text() == "the report's"
    capsys.readouterr()
    # Once more, the one thing that will is named.
    assert main(["run", "nominal", "--tables-only"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "rrp-arm: error: cannot write out-run: the folder exists (use --force to replace what a "
        "run writes)"
    ]


@pytest.mark.parametrize(
    "argv", [["urdf", "--out"], ["check", "--samples", "3", "--json-out"]], ids=["urdf", "check"]
)
def test_an_existing_file_is_replaced_only_with_force_as_a_folder_is(tmp_path, capsys, argv):
    target = tmp_path / "mine.txt"
    target.write_text("mine")
    code, _, err = in_process(capsys, [*argv, str(target)])
    assert (code, err.splitlines()) == (
        2,
        [f"rrp-arm: error: cannot write {target}: the file exists (use --force to replace it)"],
    )
    assert target.read_text() == "mine"
    assert in_process(capsys, [*argv, str(target), "--force"])[0] == 0
    assert target.read_text() != "mine"
    # A link to nothing is an entry too: refused without --force, nothing made at its target.
    dangling = tmp_path / "link.out"
    dangling.symlink_to(tmp_path / "elsewhere.txt")
    code, _, err = in_process(capsys, [*argv, str(dangling)])
    assert code == 2 and "a symbolic link stands there (use --force" in err
    assert not (tmp_path / "elsewhere.txt").exists()


NOISY = """
import sys, warnings
import numpy as np
from rrp_arm.app import cli, commands
def noisy(config):
    np.array([1e308]) * 10.0  # overflow: numpy's RuntimeWarning
    warnings.warn("one of the package's own", stacklevel=1)
    return "ok\\n"
commands.dump_toml = noisy
sys.exit(cli.main(["config"]))
"""


def test_numpy_runtime_warnings_do_not_reach_stderr():
    result = subprocess.run([sys.executable, "-c", NOISY], capture_output=True, text=True)
    assert (result.returncode, result.stdout) == (0, "ok\n"), result.stderr
    assert result.stderr.splitlines() == ["rrp-arm: warning: one of the package's own"]
