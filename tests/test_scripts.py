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
    # Through the output contract: the files are rrp-arm's, listed in the folder's manifest.
    manifest = json.loads((tmp_path / ".rrp-arm" / "manifest.json").read_text())
    assert set(files) <= set(manifest["files"])
    assert {f"wrote {tmp_path / name}" for name in files} <= set(result.stdout.splitlines())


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
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    script = [sys.executable, str(REPO / "scripts" / "reaction_force.py"), "--out", str(out)]
    refused = subprocess.run(script, capture_output=True, text=True, check=False)
    assert refused.returncode == 2
    assert refused.stderr.splitlines() == [
        f"error: cannot write {out}: the folder exists (use --force to replace what a run writes)"
    ]
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
