"""The section scripts are thin, but they must run and write the figures they promise."""

import json
import runpy
import subprocess
import sys

import pytest
from conftest import REPO


def run_script(monkeypatch, capsys, script: str, *args: str) -> tuple[int, str, str]:
    """``python scripts/<script> ARGS`` in this process: (exit code, stdout, stderr).

    The script runs as ``__main__`` with its folder first on the path, as Python runs it; the
    bad-config test below starts the real interpreter.
    """
    path = REPO / "scripts" / script
    monkeypatch.syspath_prepend(str(path.parent))
    monkeypatch.setattr(sys, "argv", [str(path), *args])
    try:
        runpy.run_path(str(path), run_name="__main__")
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(
    ("script", "files"),
    [
        ("inverse_dynamics.py", ["torques.png", "torques.svg"]),
        ("reaction_force.py", ["reaction_force.png", "reaction_force.svg"]),
        (
            "forward_dynamics.py",
            [f"{s}/{f}.png" for s in ("nominal", "heavy-payload") for f in ("joints", "ee_error")],
        ),
    ],
)
def test_section_script_writes_its_figures(tmp_path, monkeypatch, capsys, script, files):
    code, stdout, stderr = run_script(monkeypatch, capsys, script, "--out", str(tmp_path))
    assert code == 0, stderr
    for name in files:
        assert (tmp_path / name).stat().st_size > 10_000, name
    # Through the output contract: the files are rrp-arm's, listed in the folder's manifest.
    manifest = json.loads((tmp_path / ".rrp-arm" / "manifest.json").read_text())
    assert set(files) <= set(manifest["files"])
    assert {f"wrote {tmp_path / name}" for name in files} <= set(stdout.splitlines())


def test_section_script_refuses_a_bad_config_in_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plan]\nT = -1\n")
    result = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "reaction_force.py"), "--config", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1
    assert "[plan] T = -1: expected a finite number > 0 [s]" in result.stderr


def test_scripts_write_through_the_output_contract(tmp_path, monkeypatch, capsys):
    out = tmp_path / "sections"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, _, stderr = run_script(monkeypatch, capsys, "reaction_force.py", "--out", str(out))
    assert code == 2
    assert stderr.splitlines() == [
        f"error: cannot write {out}: the folder exists (use --force to replace what a run writes)"
    ]
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
