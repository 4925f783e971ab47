"""Plans as a path and a time scaling (docs/plans.md): paths, TOPP-RA, and ``rrp-arm plan``."""

import json
import os

import numpy as np
import pytest
from conftest import in_process

from rrp_arm.exceptions import DataError
from rrp_arm.motion.paths import LinePath
from rrp_arm.motion.plan import line_plan, timed_plan
from rrp_arm.motion.timing import Limits, limit_ratios
from rrp_arm.study.batch import Spec, run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.engine import prepare
from rrp_arm.study.planning import plan_timings
from rrp_arm.study.scenarios import run_study

A, B = (0.35, 0.0, 0.5), (0.0, 0.35, 0.7)
WAYPOINTS = {
    "path": "waypoints",
    "points": [list(A), [0.3, 0.2, 0.6], [0.1, 0.3, 0.65], list(B)],
    "T": 3.0,
}
JOINTS = {"path": "joints", "joints": [[0.0, -0.3, 0.2], [0.6, -0.1, 0.25], [1.2, 0.1, 0.15]]}
SMALL_SWEEP = {
    "dz_count": 3,
    "M_count": 2,
    "map_dz_count": 2,
    "map_M_count": 2,
    "controllers": ["computed-torque"],
    "map_controllers": ["open-loop"],
}


@pytest.fixture(scope="module")
def fast():
    return prepare(RunConfig(plan={"profile": "time-optimal"}))


@pytest.fixture(scope="module")
def timings(arm):
    return plan_timings(RunConfig(), arm)


def test_the_default_line_is_the_same_plan_by_the_general_route(params, arm):
    line = line_plan(params, A, B, T=2.0, profile="quintic")
    general = timed_plan([LinePath(params, A, B)], "quintic", 2.0, arm, 0.9, 0.001)
    for mine, theirs in zip(line.sample(0.001), general.sample(0.001), strict=True):
        assert np.array_equal(mine, theirs)


def test_the_time_optimal_plan_keeps_every_limit_at_every_sample(fast):
    s, arm = fast.samples, fast.arm
    # Efforts from the plan's own RNEA pass (the feed-forward), not the planner's.
    assert np.all(np.abs(fast.dynamics.tau) <= 0.9 * arm.effort_limit * (1 + 1e-3))
    assert np.all(np.abs(s.qd) <= 0.9 * arm.model.velocityLimit * (1 + 1e-3))
    assert len(s.t) == round(fast.plan.T / 0.001) + 1 and s.t[-1] == fast.plan.T


def test_the_time_optimal_scaling_at_one_time_is_its_value_on_an_array(fast):
    timing = fast.plan.segments[0].timing
    rng = np.random.default_rng(7)
    t = np.concatenate([rng.uniform(-0.1, timing.T + 0.1, 2000), timing.t_grid[:50], [timing.T]])
    one_at_a_time = np.array([timing.at(float(t_k)) for t_k in t]).T
    assert np.array_equal(one_at_a_time, np.array(timing.at(t)))  # to the bit


def test_the_time_optimal_plan_has_a_constraint_active_but_near_a_switch(fast):
    ratios = limit_ratios(fast.arm, Limits.of(fast.arm, 0.9), *fast.samples[4:])
    active = ratios.max(axis=0) >= 0.99
    busiest = ratios.argmax(axis=0)
    near_switch = np.zeros_like(active)
    for k in np.flatnonzero(np.diff(busiest) != 0):
        near_switch[max(k - 3, 0) : k + 5] = True
    assert active[~near_switch].all()
    assert active.mean() > 0.97


def test_the_default_lines_three_durations(timings, fast):
    assert timings.time_optimal.T == pytest.approx(0.812, abs=1e-9) == fast.plan.T
    assert timings.shortest["quintic"] == pytest.approx(1.389, abs=1e-3)
    assert timings.shortest["cubic"] == pytest.approx(1.111, abs=1e-3)
    assert timings.time_optimal.T / timings.shortest["quintic"] < 0.6
    assert [p["active"] for p in timings.phases][::2] == [
        ["effort theta1"],
        ["velocity theta1"],
        ["effort theta1"],
    ]


@pytest.mark.parametrize("profile", ["quintic", "cubic"])
def test_the_shortest_polynomial_is_the_shortest_that_keeps_the_limits(
    params, arm, timings, profile
):
    limits = Limits.of(arm, 0.9)
    T = timings.shortest[profile]
    for factor, keeps in ((1.0, True), (0.99, False)):
        samples = line_plan(params, A, B, T=T * factor, profile=profile).sample(T * factor / 4000)
        worst = limit_ratios(arm, limits, *samples[4:]).max()
        assert bool(worst <= 1 + 1e-6) is keeps


def test_computed_torque_tracks_the_time_optimal_line_unsaturated():
    results = run_study(RunConfig(plan={"profile": "time-optimal"}), ["nominal"], "computed-torque")
    run = results.runs["nominal"]["computed-torque"]
    assert run.ee_error_ratio[-1] <= 1e-5
    assert run.saturated_s == [0.0, 0.0, 0.0]


def test_the_open_loop_is_exact_across_the_time_optimal_plans_breaks(fast):
    run = run_study(fast.config, ["nominal"]).runs["nominal"]["open-loop"]
    assert run.ee_error_ratio.max() < 1e-11
    assert run.simulation.nfev < 20_000  # a restart at each of the 999 breaks, no more


@pytest.mark.parametrize("plan", [WAYPOINTS, JOINTS], ids=["waypoints", "joints"])
def test_a_path_of_ones_own_runs_through_run_sweep_and_view(tmp_path, capsys, plan):
    config = tmp_path / "motion.toml"
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in plan.items())
    sweep = "\n".join(f"{k} = {json.dumps(v)}" for k, v in SMALL_SWEEP.items())
    config.write_text(f"[plan]\n{body}\n\n[sweep]\n{sweep}\n")
    code, out, err = in_process(
        capsys,
        [
            *("run", "nominal", "--controller", "computed-torque", "--config", str(config)),
            *("--out", str(tmp_path / "run"), "--tables-only"),
        ],
    )
    assert (code, err) == (0, "")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    run = summary["scenarios"]["nominal"]["controllers"]["computed-torque"]
    assert run["final_ee_error_ratio"] < 1e-5 and run["contacts"] == []
    code, out, err = in_process(
        capsys,
        ["sweep", "--config", str(config), "--out", str(tmp_path / "sweep"), "--tables-only"],
    )
    assert (code, err) == (0, "")
    assert "9 simulations" in out
    # What ``rrp-arm view`` plays: the scenario's motion on the path's own plan.
    setup = prepare(RunConfig(plan=plan))
    result = run_study(setup.config, ["nominal"], "computed-torque").runs["nominal"][
        "computed-torque"
    ]
    np.testing.assert_allclose(result.p_world_ee[-1], setup.samples.p[-1], atol=1e-5)
    np.testing.assert_allclose(result.samples.p, setup.samples.p, rtol=0, atol=0)


def test_waypoints_rest_at_each_corner():
    setup = prepare(RunConfig(plan=WAYPOINTS))
    corners = [seg.start for seg in setup.plan.segments[1:]]
    assert len(corners) == 2
    for t in corners:
        q, qd, qdd = setup.plan.joint(t)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(setup.samples.p[-1], B, atol=1e-12)
    lengths = [seg.path.length for seg in setup.plan.segments]
    shares = 3.0 * np.array(lengths) / sum(lengths)
    np.testing.assert_allclose([seg.timing.T for seg in setup.plan.segments], shares, rtol=1e-12)


def test_a_csv_plan_of_our_simulation_reproduces_its_motion(tmp_path, capsys):
    code, *_ = in_process(
        capsys, ["run", "nominal", "--out", str(tmp_path / "run"), "--tables-only"]
    )
    assert code == 0
    log = tmp_path / "run" / "nominal" / "open-loop" / "simulation.csv"
    recorded = np.genfromtxt(log, delimiter=",", names=True)
    setup = prepare(RunConfig(plan={"path": "csv", "file": str(log), "spline_lam": 1e-12}))
    q = np.column_stack([recorded[f"q{k}"] for k in (1, 2, 3)])
    qd = np.column_stack([recorded[f"dq{k}"] for k in (1, 2, 3)])
    assert setup.plan.T == 2.0 and setup.plan.profile == "recorded"
    np.testing.assert_allclose(setup.samples.q, q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(setup.samples.qd, qd, rtol=0, atol=1e-6)
    run = run_study(setup.config, ["nominal"], "computed-torque").runs["nominal"]["computed-torque"]
    assert run.ee_error_ratio[-1] < 1e-5


@pytest.mark.parametrize(
    ("plan", "message"),
    [
        ({"path": "spiral"}, "[plan] path = 'spiral': expected one of 'line', 'waypoints'"),
        ({"profile": "fastest"}, "[plan] profile = 'fastest': expected one of 'quintic'"),
        ({"margin": 0.0}, "[plan] margin = 0.0: expected a finite number in (0, 1]"),
        ({"margin": 1.5}, "[plan] margin = 1.5: expected a finite number in (0, 1]"),
        ({"path": "waypoints", "points": [[0.35, 0.0, 0.5]]}, "[plan] points: 1 given, expected"),
        ({"points": [[0.35, 0.0, 0.5], [0.3, 0.2, 0.6]]}, "[plan] points is for path = 'wayp"),
        ({"path": "waypoints", "points": [list(A), [2.0, 0.0, 0.5]]}, "point 2 = (2.0000, 0.0000"),
        ({"path": "joints", "joints": [[0, 0, 0.2], [0, 3.0, 0.2]]}, "is above its upper limit"),
        ({"profile": "time-optimal", "T": 1.0}, "[plan] T: the time-optimal profile finds T"),
        ({"profile": "recorded"}, "[plan] profile = 'recorded' is for path = 'csv'"),
        ({"path": "csv"}, "[plan] file: expected the recorded motion's CSV file"),
    ],
)
def test_a_bad_plan_is_refused_in_one_line(tmp_path, capsys, plan, message):
    config = tmp_path / "bad.toml"
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in plan.items())
    config.write_text(f"[plan]\n{body}\n")
    code, out, err = in_process(capsys, ["plan", "--config", str(config)])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err, err


def test_a_static_load_beyond_a_limit_names_the_joint_the_place_and_the_load(tmp_path, capsys):
    config = tmp_path / "weak.toml"
    config.write_text(
        '[arm]\neffort_limit = [1.0, 2.0, 30.0]\n\n[plan]\nprofile = "time-optimal"\n'
    )
    code, out, err = in_process(capsys, ["plan", "--config", str(config)])
    assert code == 2 and out == ""
    assert err.startswith("rrp-arm: error: the path cannot be followed at any speed: at s = 0.0000")
    assert (
        "holding the arm still takes theta2 2.798 N·m, above 0.9 of its effort limit (1.8 N·m)"
        in err
    )


def test_plan_json_gives_the_three_durations(capsys):
    code, out, err = in_process(capsys, ["plan", "--json"])
    assert (code, err) == (0, "")
    doc = json.loads(out)
    assert doc["time_optimal"]["T"] == pytest.approx(0.812, abs=1e-9)
    assert doc["quintic"]["T"] == pytest.approx(1.389, abs=1e-3)
    assert doc["cubic"]["T"] == pytest.approx(1.111, abs=1e-3)
    assert doc["path"] == {"kind": "line", "length": pytest.approx(0.53385391), "segments": 1}
    assert doc["time_optimal"]["active"][0] == {
        "start": 0.0,
        "end": pytest.approx(0.188),
        "active": ["effort theta1"],
    }


def test_a_sweep_column_runs_on_the_time_optimal_plan(fast):
    batch = run_batch(fast, [Spec("computed-torque", 0.0, 0.5), Spec("open-loop", 0.002, 0.5)])
    assert batch.ee_error_ratio.shape == (len(fast.samples.t), 2)
    assert batch.final_error[0] <= 1e-5


def test_a_recording_retimed_follows_its_path_not_its_clock(tmp_path, capsys, arm):
    # A log of computed torque: at rest at both ends, settling by microns at the end.
    code, *_ = in_process(
        capsys,
        ["run", "nominal", "--controller", "computed-torque", "--out", str(tmp_path / "run")]
        + ["--tables-only"],
    )
    assert code == 0
    log = tmp_path / "run" / "nominal" / "computed-torque" / "simulation.csv"
    config = RunConfig(plan={"path": "csv", "file": str(log), "spline_lam": 1e-12})
    timings = plan_timings(config, arm)  # the recorded profile, retimed
    assert timings.time_optimal.T == pytest.approx(0.812, abs=2e-3)
    assert timings.configured["profile"] == "recorded" and timings.configured["T"] == 2.0
    fast = prepare(config.with_profile("time-optimal"))
    np.testing.assert_allclose(fast.samples.p[-1], B, atol=1e-5)


def test_plan_says_when_the_configured_plan_is_beyond_the_limits(tmp_path, capsys):
    config = tmp_path / "quick.toml"
    config.write_text("[plan]\nT = 0.6\n")
    code, out, err = in_process(capsys, ["plan", "--config", str(config), "--json"])
    assert (code, err) == (0, "")
    peak = json.loads(out)["configured"]["peak"]
    assert peak["constraint"] == "velocity theta1" and peak["t"] == pytest.approx(0.3)
    assert peak["ratio"] == pytest.approx(2.0833, abs=1e-4)  # 2 s / 0.6 s × 0.625 of the 2 s plan
    code, out, err = in_process(
        capsys,
        ["run", "nominal", "--config", str(config), "--out", str(tmp_path / "o")]
        + ["--tables-only"],
    )
    assert code == 0
    assert out.startswith("the plan asks more than the motors give (theta1 1.616 > 1): they clip")


def test_the_linearisation_restarts_at_the_time_optimal_plans_breaks(fast):
    from rrp_arm.sim.linearise import linearise

    lin = linearise(fast.arm, fast.plan, fast.samples)
    assert lin.nfev < 20_000
    assert lin.sigma_max == pytest.approx(136.30, rel=1e-3)


def _quintic_csv(path, t0=5.0):
    """A noise-free quintic of 2 s at 1 kHz, at rest at both ends (cross-validation's trap)."""
    t = np.arange(2001) / 1000.0
    s = (t / 2) ** 3 * (10 - 15 * (t / 2) + 6 * (t / 2) ** 2)
    rows = [
        ",".join(repr(float(x)) for x in (t0 + tk, sk, -0.5 + 0.3 * sk, 0.2 + 0.1 * sk))
        for tk, sk in zip(t, s, strict=True)
    ]
    path.write_text("t,q1,q2,q3\n" + "\n".join(rows) + "\n")
    return s


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        (
            '[plan]\npath = "joints"\njoints = [[1e308, 0, 0.2], [0, 0.3, 0.2]]\n',
            "in [-1000, 1000]",
        ),
        ('[plan]\npath = "csv"\nfile = "x.csv"\nspline_lam = 1e300\n', "in [0, 1e+06]"),
        (
            '[arm]\nvelocity_limit = [1e-300, 3, 1]\n\n[plan]\nprofile = "time-optimal"\n',
            "the time-optimal plan never ends, more than 100000 steps of [plan] dt = 0.001 s",
        ),
        (
            '[arm]\nvelocity_limit = [0.02, 3, 1]\n\n[plan]\npath = "waypoints"\n'
            "points = [[0.35, 0, 0.5], [0, 0.35, 0.7], [-0.35, 0, 0.5]]\n"
            'profile = "time-optimal"\n',
            "the plan takes 174.8 s, more than 100000 steps of [plan] dt = 0.001 s",
        ),
    ],
)
def test_extreme_plans_are_refused_in_one_line(tmp_path, capsys, toml, message):
    config = tmp_path / "extreme.toml"
    config.write_text(toml)
    argv = ["run", "nominal", "--config", str(config), "--out", str(tmp_path / "o")]
    code, out, err = in_process(capsys, argv)
    assert code == 2 and out == "" and not (tmp_path / "o").exists()
    assert err.count("\n") == 1 and message in err, err


def test_a_recording_that_cross_validation_bends_is_refused(tmp_path, capsys):
    log = tmp_path / "clean.csv"
    s = _quintic_csv(log)
    config = RunConfig(plan={"path": "csv", "file": str(log)})
    with pytest.raises(DataError, match=r"its spline strays .* from q1 at t = .*: expected at mos"):
        prepare(config)
    exact = prepare(RunConfig(plan={"path": "csv", "file": str(log), "spline_lam": 1e-12}))
    np.testing.assert_allclose(exact.samples.q[:, 0], s, rtol=0, atol=1e-8)


def test_a_recording_in_milliseconds_or_a_fifo_is_refused(tmp_path):
    log = tmp_path / "ms.csv"
    log.write_text("t,q1,q2,q3\n" + "".join(f"{k},0.{k},0.1,0.2\n" for k in range(10)))
    with pytest.raises(DataError, match=r"median time step of 1 s: expected .*not ms"):
        prepare(RunConfig(plan={"path": "csv", "file": str(log)}))
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(DataError, match="not a regular file"):
        prepare(RunConfig(plan={"path": "csv", "file": str(fifo)}))


def test_a_long_spline_is_parameterised_finely_enough(arm):
    rng = np.random.default_rng(3)
    n = 300
    joints = np.column_stack(
        [rng.uniform(-0.4, 0.4, n), rng.uniform(-0.3, 0.3, n), np.full(n, 0.25)]
    )
    config = RunConfig(
        plan={"path": "joints", "joints": joints.tolist(), "profile": "time-optimal"}
    )
    T = prepare(config).plan.T
    assert T == pytest.approx(55.2, rel=0.02)  # 1000 uniform stages gave 115.6 s; 50 000, 56.2 s


def test_the_schema_takes_the_profiles_the_planner_knows():
    from typing import get_args

    from rrp_arm.motion.timing import PROFILES
    from rrp_arm.study.schema import PlanConfig, ReportConfig

    assert get_args(PlanConfig.model_fields["profile"].annotation) == PROFILES
    (item,) = get_args(ReportConfig.model_fields["profiles"].annotation)
    assert set(get_args(item)) == set(PROFILES) - {"recorded"}
