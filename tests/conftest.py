"""Shared fixtures: the default parameters, the arm loaded from its URDF, and seeded states."""

from __future__ import annotations

import importlib.metadata
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from rrp_arm.arm.dynamics import ArmDynamics
from rrp_arm.arm.model import ArmModel, load_arm
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters

REPO = Path(__file__).resolve().parent.parent

# Property-based tests: "ci" (the default, used by make test) is derandomized, so a run is
# reproducible; "long" explores more: pytest --hypothesis-profile=long (or HYPOTHESIS_PROFILE).
settings.register_profile(
    "ci",
    max_examples=30,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "long", max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
COMMITTED_URDF = REPO / "urdf" / "rrp_arm.urdf"


@pytest.fixture(scope="session")
def params() -> ArmParameters:
    return ArmParameters()


@pytest.fixture(scope="session")
def arm() -> ArmModel:
    """The arm as Pinocchio loads it from the committed URDF."""
    return load_arm(COMMITTED_URDF)


@pytest.fixture()
def dyn(arm: ArmModel) -> ArmDynamics:
    return ArmDynamics(arm)


def random_states(seed: int, n: int) -> list[tuple[np.ndarray, ...]]:
    """n seeded (q, qd, qdd, f_world_ee) inside the joint limits."""
    rng = np.random.default_rng(seed)
    return [
        (
            rng.uniform(Q_LOWER, Q_UPPER),
            rng.uniform(-2.0, 2.0, 3),
            rng.uniform(-5.0, 5.0, 3),
            rng.uniform(-20.0, 20.0, 3),
        )
        for _ in range(n)
    ]


def example_robot_urdf(filename: str) -> Path:
    """Path of a URDF that example-robot-data installs (it ships files, not a Python loader)."""
    dist = importlib.metadata.distribution("example-robot-data")
    matches = [f for f in dist.files or [] if f.name == filename]
    assert matches, f"{filename} is not in example-robot-data {dist.version}"
    return Path(dist.locate_file(matches[0]))


def in_process(capsys, argv: list[str]) -> tuple[int, str, str]:
    """Run the command line in this process: (exit code, stdout, stderr).

    The same code path as the console script, without a new interpreter's start-up per case;
    tests that need a process of its own (signals, races) start one.
    """
    from rrp_arm.app.cli import main

    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return int(code or 0), captured.out, captured.err


# Fixtures made once per worker that asks for them: keep their readers on one worker.
SHARED_FIXTURES = {"report_dir": "report", "out": "run"}
# Module-scoped fixtures that take seconds to make (a sympy derivation, a study): their
# module's readers on one worker too, unless a test already goes with a fixture above.
MODULE_FIXTURES = {
    "test_symbolic": "lagrangian",
    "test_outputs": "results",
    "test_simulate": "results",
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        names = getattr(item, "fixturenames", ())
        groups = [group for fixture, group in SHARED_FIXTURES.items() if fixture in names]
        module = getattr(getattr(item, "module", None), "__name__", "")
        if not groups and MODULE_FIXTURES.get(module) in names:
            groups = [f"{module}.{MODULE_FIXTURES[module]}"]
        for group in groups:
            item.add_marker(pytest.mark.xdist_group(group))


# The report the tests read: every stage, the γ sweep whole (its margin is asserted), the other
# sweeps on small grids (their physics is test_batch's; make report runs the full grids).
REPORT_CONFIG = {"sweep": {"dz_count": 5, "M_count": 6, "map_dz_count": 3, "map_M_count": 3}}


@pytest.fixture(scope="session")
def report_config(tmp_path_factory) -> Path:
    """The configuration file of :func:`report_dir` (the commands that remake it read it too)."""
    path = tmp_path_factory.mktemp("report_config") / "report.toml"
    lines = [f"[{table}]" + "".join(f"\n{k} = {v!r}" for k, v in keys.items())
             for table, keys in REPORT_CONFIG.items()]  # fmt: skip
    path.write_text("\n\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="session")
def report_dir(tmp_path_factory, report_config) -> Path:
    """One ``rrp-arm report`` (checker, scenarios, controllers, sweeps) for the tests."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("report") / "out"
    argv = ["report", "--config", str(report_config), "--out", str(out)]
    result = subprocess.run(
        [sys.executable, "-m", "rrp_arm", *argv],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return out
