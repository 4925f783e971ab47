"""The section scripts are thin, but they must run and write the figures they promise."""

import json
import subprocess
import sys

import pytest
from conftest import REPO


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
def test_section_script_writes_its_figures(tmp_path, script, files):
    result = subprocess.run(
        [sys.executable, str(REPO / "scripts" / script), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    for name in files:
        assert (tmp_path / name).stat().st_size > 10_000, name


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


def test_scripts_write_through_the_output_contract(tmp_path):
    out = tmp_path / "sections"
    script = [sys.executable, str(REPO / "scripts" / "inverse_dynamics.py"), "--out", str(out)]
    first = subprocess.run(script, capture_output=True, text=True, check=False)
    assert first.returncode == 0, first.stderr
    assert first.stdout.splitlines() == [
        f"wrote {out / 'torques.png'}",
        f"wrote {out / 'torques.svg'}",
    ]
    manifest = json.loads((out / ".rrp-arm" / "manifest.json").read_text())
    assert sorted(manifest["files"]) == ["torques.png", "torques.svg"]
    again = subprocess.run(script, capture_output=True, text=True, check=False)
    assert again.returncode == 2
    assert again.stderr.splitlines() == [
        f"error: cannot write {out}: the folder exists (use --force to replace what a run writes)"
    ]
    forced = subprocess.run([*script, "--force"], capture_output=True, text=True, check=False)
    assert forced.returncode == 0, forced.stderr
