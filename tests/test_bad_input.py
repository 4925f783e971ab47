"""Every entry point refuses bad input with one line, exit code 2, and nothing left behind.

The command line is called in-process (``rrp_arm.app.cli.main``): the same code path as the console
script, without the start-up cost of a new interpreter per case.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import COMMITTED_URDF, example_robot_urdf

from rrp_arm.app.cli import main
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.arm.model import load_arm
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.control import make_controller
from rrp_arm.motion.plan import line_plan
from rrp_arm.sim.simulate import simulate

UNWRITABLE = "/sys/rrp-arm-out"  # even root cannot create entries in sysfs


def refused(capsys, argv: list[str]) -> str:
    """Run the CLI; assert exit code 2 and a single stderr line; return that line."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    assert code == 2, captured
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("rrp-arm"), lines[0]
    assert "Traceback" not in captured.err
    return lines[0]


def toml(tmp_path, text: str) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


BAD_TOML = [
    ("[arm]\nl1 = -0.4\n", "[arm] l1 = -0.4: expected a finite number > 0 [m]"),
    ("[arm]\nd = 0.0\n", "[arm] d = 0.0: expected a finite number > 0 [m]"),
    ("[arm]\nrho = nan\n", "[arm] rho = nan: expected a finite number > 0 [kg/m^3]"),
    ("[arm]\nM = inf\n", "[arm] M = inf: expected a finite number in [0, 1e+06] [kg]"),
    ('[arm]\ng = "9.81"\n', "[arm] g = '9.81': expected a finite number >= 0 [m/s^2]"),
    ("[arm]\nl4 = 0.7\n", "[arm] invalid parameter l4=0.7: expected a tip offset in [0, l=0.6]"),
    ("[arm]\nmass = 1\n", "unknown key 'mass' in [arm]: expected one of l1, l2, l, l4, d, rho,"),
]
BAD_RUN_TOML = [
    ("[plan]\nT = 0.0\n", "[plan] T = 0.0: expected a finite number > 0 [s]"),
    ("[plan]\ndt = -0.001\n", "[plan] dt = -0.001: expected a finite number > 0 [s]"),
    ("[plan]\ndt = 0.0007\n", "invalid parameter dt=0.0007: expected a time step that divides T"),
    ("[solver]\nrtol = 1.5\n", "[solver] rtol = 1.5: expected a finite number in [1e-13, 1)"),
    ("[solver]\natol = 0\n", "[solver] atol = 0: expected a finite number in (0, 1)"),
    (
        '[solver]\ntorque_interp = "cubic"\n',
        "[solver] torque_interp = 'cubic': expected one of 'exact', 'linear'",
    ),
    ("[control]\nperiod = -1\n", "[control] period = -1: expected a finite number > 0 [s]"),
    ("[plan]\nA = [0.0, 0.0, 0.6]\n", "A = (0.0000, 0.0000, 0.6000) m is not reachable: it lies"),
    ("[plan]\nB = [0.35, 0.0, -0.3]\n", "theta2 = -2.48509 rad is below its lower limit"),
    (
        "[plan]\nA = [0.33, -0.1, 0.4]\nB = [-0.1, 0.33, 0.4]\n",
        "the path from A to B is not feasible at t = 0.8618 s",
    ),
    ("[scenarios.perturbed-start]\nstart_offset = [0, 0, 0.5]\n", "the start of 'perturbed-start'"),
    ('[scenarios."my case"]\n', "scenario name 'my case': expected letters, digits"),
    ("[scenarios.plan]\n", "scenario name 'plan' is reserved for an output folder"),
]


@pytest.mark.parametrize(("text", "message"), BAD_TOML)
@pytest.mark.parametrize("command", ["check", "urdf", "run", "sweep", "view", "config"])
def test_bad_arm_in_any_command(capsys, tmp_path, command, text, message):
    out = tmp_path / "out"
    argv = [command, "--config", toml(tmp_path, text)]
    if command in ("run", "sweep"):
        argv += ["--out", str(out)]
    if command == "view":
        argv += ["--no-open"]
    assert message in refused(capsys, argv)
    assert not out.exists()


@pytest.mark.parametrize(
    ("command", "text", "message"),
    [
        (command, text, message)
        for command in ("run", "sweep")
        for text, message in BAD_RUN_TOML
        # The sweeps use their own start offsets, not the scenarios'.
        if not (command == "sweep" and "start_offset" in text)
    ],
)
def test_bad_plan_solver_or_scenario(capsys, tmp_path, command, text, message):
    out = tmp_path / "out"
    line = refused(capsys, [command, "--config", toml(tmp_path, text), "--out", str(out)])
    assert message in line
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [tmp_path / "bad.toml"]  # no staging folder left


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["check", "--samples", "0"], "argument --samples: expected an integer >= 1, got 0"),
        (["check", "--samples", "2.5"], "argument --samples: expected an integer >= 1, got '2.5'"),
        (["check", "--seed", "-1"], "argument --seed: expected an integer >= 0, got -1"),
        (["view", "--speed", "nan"], "argument --speed: expected a number > 0, got nan"),
        (["view", "--speed", "-2"], "argument --speed: expected a number > 0, got -2"),
        (["view", "--speed", "fast"], "argument --speed: expected a number > 0, got 'fast'"),
        (["view", "--port", "0"], "argument --port: expected an integer >= 1, got 0"),
        (["view", "--port", "70000", "--no-open"], "invalid port 70000: expected 1 to 65535"),
        (["run", "wobbly"], "unknown scenario 'wobbly': expected one of nominal, perturbed-start"),
        (["run", "--controller", "pid"], "argument --controller: invalid choice: 'pid'"),
        (["view", "wobbly"], "unknown scenario 'wobbly': expected one of nominal"),
        (["config", "--config", "/no/such.toml"], "/no/such.toml: cannot read it"),
    ],
)
def test_bad_flags(capsys, argv, message):
    assert message in refused(capsys, argv)


@pytest.mark.parametrize(
    ("command", "case"),
    [
        (command, case)
        for command in (["check"], ["run", "nominal"], ["sweep"], ["view", "--no-open"])
        for case in ("missing", "not-xml", "other-robot", "other-arm")
        # The checker reports another arm as a failed check (exit 1, tests/test_cli.py).
        if not (command == ["check"] and case == "other-arm")
    ],
)
def test_bad_urdf(capsys, tmp_path, command, case):
    if case == "missing":
        path, message = tmp_path / "missing.urdf", "cannot read the URDF: No such file"
    elif case == "not-xml":
        path, message = tmp_path / "bad.urdf", "not a URDF: invalid XML"
        path.write_text("{not: xml}")
    elif case == "other-robot":
        path = example_robot_urdf("double_pendulum.urdf")
        message = "expected the joints theta1, theta2, d3 (nq = 3), got joint1, joint2 (nq = 2)"
    else:
        path = tmp_path / "long.urdf"
        path.write_text(COMMITTED_URDF.read_text().replace('xyz="0 0 0.4"', 'xyz="0 0 0.5"'))
        message = "the [arm] parameters put it at"
    out = tmp_path / "out"
    argv = [*command, "--urdf", str(path)]
    if command[0] in ("run", "sweep"):
        argv += ["--out", str(out)]
    assert message in refused(capsys, argv)
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "nominal", "--out", UNWRITABLE],
        ["sweep", "--out", UNWRITABLE],
        ["urdf", "--out", f"{UNWRITABLE}/arm.urdf"],
        ["check", "--samples", "5", "--json-out", f"{UNWRITABLE}/check.json"],
    ],
)
def test_unwritable_output(capsys, argv):
    line = refused(capsys, argv)
    assert "cannot write /sys/rrp-arm-out" in line


@pytest.mark.parametrize("command", [["run", "nominal"], ["sweep"], ["report"]])
def test_existing_folder_is_refused_and_untouched(capsys, tmp_path, command):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    line = refused(capsys, [*command, "--out", str(out)])
    assert line == (
        f"rrp-arm: error: cannot write {out}: the folder exists (use --force to replace what a "
        "run writes)"
    )
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
    assert (out / "mine.txt").read_text() == "keep me"


def test_output_path_that_is_a_file(capsys, tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    line = refused(capsys, ["run", "nominal", "--out", str(target), "--force"])
    assert line.endswith("it exists and is not a folder")
    assert target.read_text() == "x"


def test_singular_mass_matrix_is_a_status_not_a_crash():
    import dataclasses

    from rrp_arm.study.batch import Spec, run_batch
    from rrp_arm.study.config import RunConfig
    from rrp_arm.study.scenarios import prepare

    arm = load_arm()
    for j in (1, 2, 3):  # massless bodies: ABA divides by zero
        arm.model.inertias[j] = pin.Inertia.Zero()
    setup = dataclasses.replace(prepare(RunConfig().with_changes(plan={"T": 0.1})), arm=arm)
    specs = [Spec("open-loop", 0.0, 0.5, continuous=True), Spec("pd", 0.0, 0.5)]
    continuous, sampled = run_batch(setup, specs, trajectories=True).runs
    # The fixed-step engine finds it after its first step, solve_ivp at its first evaluation.
    for sim, t_found in ((continuous, "0.0000"), (sampled, "0.0010")):
        assert sim.stop_reason.startswith(f"singular mass matrix at t = {t_found} s")
        assert np.all(np.isfinite(sim.q)) and np.all(np.isfinite(sim.tau))
        assert len(sim.t) == 1


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"q0": [0.0, 0.0]}, "expected q0 of shape (3,), got (2,)"),
        ({"qd0": [0.0, np.nan, 0.0]}, "expected finite values in qd0"),
        ({"t_grid": np.array([0.0])}, "invalid parameter t_grid=(1,): expected at least two"),
        ({"t_grid": np.array([0.0, 0.2, 0.1])}, "expected strictly increasing times [s]"),
        ({"rtol": 0.0}, "invalid parameter rtol=0.0: expected a tolerance in (0, 1)"),
        ({"atol": 2.0}, "invalid parameter atol=2.0: expected a tolerance in (0, 1)"),
        ({"max_step": float("nan")}, "invalid parameter max_step=nan: expected a largest step"),
        ({"method": "XYZ"}, "unknown method 'XYZ': expected one of RK45, RK23, DOP853"),
    ],
)
def test_simulate_checks_its_arguments(kwargs, message):
    from rrp_arm.exceptions import RRPArmError

    args = {"q0": [0.0, -0.8, 0.2], "qd0": np.zeros(3), "t_grid": np.arange(11) * 1e-3}
    args |= kwargs
    with pytest.raises(RRPArmError) as info:
        simulate(load_arm(), lambda t, q, qd: np.zeros(3), **args)
    assert message in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"period": -1e-3}, "invalid parameter period=-0.001: expected a sample period > 0"),
        ({"period": 7e-4}, "expected a whole multiple or divisor of the output step 0.001 s"),
        ({"t": np.array([0.0, 0.001, 0.003])}, "expected a uniform output grid [s]"),
        ({"q0": np.zeros((2, 1))}, "expected q0 of shape (3, 1), got (2, 1)"),
    ],
)
def test_the_fixed_step_engine_checks_its_arguments(kwargs, message):
    from rrp_arm.exceptions import RRPArmError
    from rrp_arm.sim.fixed_step import integrate
    from rrp_arm.sim.plant import PayloadPlant

    plan = line_plan(ArmParameters(), (0.35, 0.0, 0.5), (0.0, 0.35, 0.7))
    arm = load_arm()
    pd = make_controller("pd", ParallelDynamics(arm), plan)
    args = {"q0": np.array([[0.0], [-0.8], [0.2]]), "qd0": np.zeros((3, 1))}
    args |= {"t": np.arange(11) * 1e-3, "period": 1e-3} | kwargs
    with pytest.raises(RRPArmError) as info:
        integrate(PayloadPlant(arm, [0.5]), [(pd, np.array([0]))], plan, **args)
    assert message in str(info.value)


def test_mesh_loading_errors_keep_their_reason(capsys, tmp_path):
    text = COMMITTED_URDF.read_text()
    start = text.index("<cylinder")
    end = text.index("/>", start) + 2
    broken = tmp_path / "mesh.urdf"
    broken.write_text(text[:start] + '<mesh filename="/nonexistent/x.stl"/>' + text[end:])
    line = refused(capsys, ["check", "--samples", "2", "--urdf", str(broken)])
    assert "Could not load resource /nonexistent/x.stl" in line
    assert "From file:" not in line


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('<mass value="0.55', '<mass value="-0.55', "has mass -0.55"),
        # urdfdom reads "nan" as 0: refused all the same.
        ('<mass value="0.55', '<mass value="nan" other="0.55', "expected a finite mass > 0"),
    ],
)
def test_a_urdf_with_a_non_positive_mass_is_refused(capsys, tmp_path, old, new, message):
    text = COMMITTED_URDF.read_text()
    assert old in text
    bad = tmp_path / "bad.urdf"
    bad.write_text(text.replace(old, new, 1))
    line = refused(capsys, ["check", "--samples", "2", "--urdf", str(bad)])
    assert message in line


@pytest.mark.parametrize(
    ("toml_text", "message"),
    [
        ("[arm]\nl1 = 1e308\n", "expected a rod whose mass and inertia are finite and > 0"),
        ("[arm]\nrho = 1e-320\n", "m = 0 kg"),
        ("[arm]\nM = 1e308\n", "[arm] M = 1e+308: expected a finite number in [0, 1e+06] [kg]"),
        ("[control]\nomega_n = 1e200\n", "expected a finite number in (0, 10000] [rad/s]"),
        ("[plan]\ndt = 1e-9\n", "expected a time step giving at most 100000 steps"),
        ("[control]\nperiod = 1e-12\n", "expected a period giving at most 1000000 RK4 steps"),
        ("[sweep]\ndz_count = 100000000\n", "expected an integer in [1, 100000]"),
        ("[sweep]\ndz_count = 100000\n", "GiB: expected at most 2 GiB"),
        ("[control]\nperiod = 10\n", "expected a period no longer than the motion (2 s)"),
        ("[sweep]\ncontrollers = []\n", "[sweep] controllers: expected at least one controller"),
        ('[sweep]\nmap_controllers = ["pd", "pd"]\n', "expected each controller once"),
        ('[scenarios."Summary.JSON"]\n', "is reserved for an output folder"),
        ("[scenarios.h]\nM = 1e308\n", "expected a finite number in [0, 1e+06] [kg]"),
        ("[plan]\nB = [0.35, 0.0, 0.5]\n", "A and B are the same point"),
        ("[plan]\nA = [1e308, 1e308, 1e308]\n", "far beyond the arm's reach"),
        ("[scenarios.nominal]\nstart_offset = [1e308, 0, 0]\n", "far beyond the arm's reach"),
        ("a = " + "[" * 3000 + "]" * 3000 + "\n", "not valid TOML: nested too deeply"),
    ],
)
def test_overflow_and_absurd_sizes_are_refused_before_the_work(
    capsys, tmp_path, toml_text, message
):
    line = refused(
        capsys, ["run", "--config", toml(tmp_path, toml_text), "--out", str(tmp_path / "o")]
    )
    assert message in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("path", ["/dev/zero", "/tmp"])
def test_a_device_or_folder_as_input_is_refused(capsys, path):
    assert "cannot read it" in refused(capsys, ["config", "--config", path])
    assert "cannot read the URDF" in refused(capsys, ["check", "--urdf", path])


def test_huge_check_samples_are_refused(capsys):
    line = refused(capsys, ["check", "--samples", "1000000000"])
    assert "expected at most 1000000 random states" in line


def test_a_symlink_loop_as_output_is_refused(capsys, tmp_path):
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    assert "cannot write" in refused(capsys, ["run", "nominal", "--out", str(loop)])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["run", "nominal", "--torque-interp", "linear", "--controller", "pd"],
            "run: argument --torque-interp: applies to the open loop only, not to --controller pd",
        ),
        (
            ["view", "--zmq-url", "tcp://127.0.0.1:6000", "--port", "7001"],
            "view: argument --port: the server at --zmq-url has its own port",
        ),
        (["view", "--speed", "2"], "argument --speed: applies to a scenario's motion: name a"),
        (["view", "--controller", "pd"], "argument --controller: applies to a scenario's motion"),
        (["check", "--force"], "check: argument --force: applies to --json-out FILE, not given"),
        (["urdf", "--force"], "urdf: argument --force: applies to --out FILE, not given"),
    ],
)
def test_flags_that_do_not_apply_are_refused(capsys, monkeypatch, argv, message):
    def never(*args, **kwargs):
        raise AssertionError("the work started")

    monkeypatch.setattr("rrp_arm.study.scenarios.run_study", never)
    monkeypatch.setattr("rrp_arm.study.scenarios.prepare", never)
    assert message in refused(capsys, [*argv, "--out", "x"] if argv[0] == "run" else argv)
