"""Friction identified beside the payload, from a simulated log of a sum of sines."""

import json

import numpy as np
import pinocchio as pin
import pytest
from conftest import in_process

from rrp_arm.arm.model import with_payload
from rrp_arm.exceptions import DataError
from rrp_arm.study.config import RunConfig
from rrp_arm.study.identify import Recording, identify
from rrp_arm.study.recording import MAX_GCV_SAMPLES
from rrp_arm.study.scenarios import prepare, run_scenario
from rrp_arm.study.schema import IdentifyConfig

M_TRUE = 0.6  # [kg]
COULOMB = np.array([0.05, 0.3, 1.0])  # F_c [N·m, N·m, N]
VISCOUS = np.array([0.02, 0.1, 0.5])  # b [N·m·s/rad, N·m·s/rad, N·s/m]
AMPLITUDE = np.array([[1.0, 0.5], [0.6, 0.3], [0.12, 0.08]])  # [rad, rad, m]
OMEGA = 2 * np.pi * np.array([[0.3, 0.7], [0.4, 0.9], [0.5, 1.1]])  # [rad/s]
PHASE = np.array([[0.0, 1.0], [0.5, 0.0], [0.2, 2.0]])  # [rad]


def motion(t):
    """q, q̇, q̈ of two sines per joint: θ1 within ±1.5 rad, θ2 ±0.9 rad, d3 in [0.05, 0.45] m."""
    phase = OMEGA * t[:, None, None] + PHASE
    q = np.sum(AMPLITUDE * np.sin(phase), axis=2) + [0.0, 0.0, 0.25]
    qd = np.sum(AMPLITUDE * OMEGA * np.cos(phase), axis=2)
    qdd = -np.sum(AMPLITUDE * OMEGA**2 * np.sin(phase), axis=2)
    return q, qd, qdd


def simulated(arm, t):
    """A log of the motion at times t [s]: q, q̇ and τ = RNEA (M_TRUE) + friction."""
    q, qd, qdd = motion(t)
    heavy = with_payload(arm, M_TRUE)
    data = heavy.model.createData()
    tau = np.array([pin.rnea(heavy.model, data, *x) for x in zip(q, qd, qdd, strict=True)])
    return t, q, qd, tau + COULOMB * np.sign(qd) + VISCOUS * qd


@pytest.fixture(scope="module")
def log(arm):
    """10 s at 1 kHz; each joint's speed changes sign at least 14 times."""
    return simulated(arm, np.arange(10001) * 1e-3)


def _errors(result):
    return (
        abs(result.M - M_TRUE) / M_TRUE,
        np.abs(np.array(result.coulomb) / COULOMB - 1.0),
        np.abs(np.array(result.viscous) / VISCOUS - 1.0),
    )


def test_the_log_reverses_every_joint_inside_its_limits(log):
    t, q, qd, _ = log
    assert np.all(q.min(axis=0) >= [-np.pi, -np.pi / 2, 0.0])
    assert np.all(q.max(axis=0) <= [np.pi, np.pi / 2, 0.5])
    assert np.all(np.sum(np.diff(np.sign(qd), axis=0) != 0, axis=0) >= 14)


def test_noise_free_each_coefficient_within_1_percent_and_M_within_0_1(arm, log):
    t, q, _, tau = log
    M_error, coulomb_error, viscous_error = _errors(identify(arm, Recording(t, q, tau)))
    assert M_error <= 1e-3  # measured 3.4e-7
    assert coulomb_error.max() <= 0.01 and viscous_error.max() <= 0.01  # measured ≤ 2e-6


def test_with_noise_within_5_percent_and_M_within_2(arm, log):
    t, q, _, tau = log
    covered = 0
    for seed in range(3):
        rng = np.random.default_rng(seed)
        noisy = Recording(t, q + rng.normal(0.0, 1e-5, q.shape), tau + rng.normal(0, 0.01, q.shape))
        result = identify(arm, noisy)
        M_error, coulomb_error, viscous_error = _errors(result)
        assert M_error <= 0.02  # measured ≤ 1.2e-4
        assert coulomb_error.max() <= 0.05 and viscous_error.max() <= 0.05  # measured ≤ 0.9 %
        truth = np.concatenate([[M_TRUE], COULOMB, VISCOUS])
        estimate = np.concatenate([[result.M], result.coulomb, result.viscous])
        stderr = np.concatenate([[result.M_stderr], result.coulomb_stderr, result.viscous_stderr])
        covered += int(np.sum(np.abs(estimate - truth) <= 2.0 * stderr))
    assert covered >= 18  # of 21: 2σ covers the truth in about 90 % of the estimates


def test_a_joint_that_never_moves_has_no_friction_estimate(arm, log):
    t, q, qd, tau = log
    held = np.where([True, False, False], 0.3, q)  # θ1 held: its friction is anywhere at rest
    heavy = with_payload(arm, M_TRUE)
    data = heavy.model.createData()
    qd, qdd = np.where([0, 1, 1], qd, 0.0), np.where([0, 1, 1], motion(t)[2], 0.0)
    rigid = np.array([pin.rnea(heavy.model, data, *x) for x in zip(held, qd, qdd, strict=True)])
    result = identify(arm, Recording(t, held, rigid + COULOMB * np.sign(qd) + VISCOUS * qd))
    assert np.isnan(result.coulomb[0]) and np.isnan(result.viscous_stderr[0])
    np.testing.assert_allclose(result.coulomb[1:], COULOMB[1:], rtol=1e-4)
    assert abs(result.M - M_TRUE) <= 1e-6


def test_a_recording_at_rest_is_refused_not_given_a_zero_error_bar(arm, log):
    # Efforts that no payload explains, the same at every sample: before friction was fitted,
    # each sample's score was zero and M came with a standard error of 0.
    t, q, _, tau = log
    still = Recording(
        t, np.tile(q[0], (len(t), 1)), np.tile(tau[0] + [0.0, 0.5, -2.0], (len(t), 1))
    )
    with pytest.raises(DataError, match="no joint moves faster than .identify. min_speed = 0.01"):
        identify(arm, still)


def test_uneven_samples_beyond_the_cross_validation_bound_need_a_lambda(arm):
    # SciPy's cross-validation costs 0.5 ms a sample in Python loops (276 s on 100,000 rows):
    # it is refused beyond MAX_GCV_SAMPLES, while a given lambda keeps the spline linear.
    n = MAX_GCV_SAMPLES + 1
    t, q, _, tau = simulated(arm, np.sort(np.random.default_rng(0).uniform(0.0, 5.0, n)))
    rec = Recording(t, q, tau)
    with pytest.raises(DataError, match=f"{n} uneven samples: expected at most {MAX_GCV_SAMPLES}"):
        identify(arm, rec)
    result = identify(arm, rec, IdentifyConfig(spline_lam=1e-9))
    assert result.differentiation == "smoothing spline, lambda 1e-09"
    assert abs(result.M - M_TRUE) <= 0.02 * M_TRUE


@pytest.mark.parametrize("scale", [1e3, 1e9])  # milliseconds, nanoseconds read as seconds
def test_times_not_in_seconds_are_refused(log, scale):
    t, q, _, tau = log
    with pytest.raises(DataError, match=r"median .* expected .* a median one of at most 0.1 s"):
        Recording(t[:200] * scale, q[:200], tau[:200])


def test_the_command_reads_joint_named_columns_and_prints_the_friction(arm, log, tmp_path, capsys):
    t, q, _, tau = log
    path = tmp_path / "log.csv"
    names = ["t", "theta1", "theta2", "d3", "tau_theta1", "tau_theta2", "tau_d3"]
    lines = (",".join(map(repr, row)) for row in np.column_stack([t, q, tau]).tolist())
    path.write_text(",".join(names) + "\n" + "\n".join(lines) + "\n")
    code, out, err = in_process(capsys, ["identify", str(path), "--json"])
    assert code == 0, err
    friction = json.loads(out)["friction"]
    np.testing.assert_allclose(friction["coulomb"]["value"], COULOMB, rtol=0.01)
    np.testing.assert_allclose(friction["viscous"]["value"], VISCOUS, rtol=0.01)
    assert all(e > 0.0 for kind in friction.values() for e in kind["stderr"])


def test_the_friction_scenario_log_gives_back_its_friction():
    # Computed torque on the built-in friction scenario: the simulated arm has the scenario's
    # Coulomb friction, the log its motion and the motors' efforts.
    setup = prepare(RunConfig())
    sim = run_scenario(setup, "friction", "computed-torque").simulation
    result = identify(setup.arm, Recording(sim.t, sim.q, sim.tau, qd=sim.qd))
    assert result.M == pytest.approx(0.5, rel=1e-3)
    np.testing.assert_allclose(result.coulomb, [0.02, 0.3, 1.0], rtol=0.02)
    np.testing.assert_allclose(result.viscous, 0.0, atol=0.02)  # it has none


@pytest.mark.parametrize("controller", ["computed-torque", "adaptive"])
def test_the_controllers_model_the_friction_configured_in_arm_and_not_a_scenarios(controller):
    # The same simulated friction, once declared in [arm] (the nominal model has it) and once
    # as the friction scenario's own (unmodelled): only the first is compensated.
    friction = [0.02, 0.3, 1.0]
    modelled = prepare(RunConfig(arm={"friction": friction, "damping": [0.01, 0.05, 0.2]}))
    ideal = prepare(RunConfig())
    error = {
        "modelled": run_scenario(modelled, "nominal", controller).ee_error_ratio,
        "unmodelled": run_scenario(ideal, "friction", controller).ee_error_ratio,
        "frictionless": run_scenario(ideal, "nominal", controller).ee_error_ratio,
    }
    assert error["modelled"][-1] < 2.0 * error["frictionless"][-1] + 1e-7
    assert error["modelled"].max() < 1e-5
    assert error["unmodelled"][-1] > 100 * error["modelled"][-1]


def test_the_report_says_whether_the_controllers_model_a_scenarios_friction(report_dir):
    from rrp_arm.io.report import report_markdown

    summary = json.loads((report_dir / "summary.json").read_text())
    check = json.loads((report_dir / "check.json").read_text())
    unmodelled = "Coulomb friction (0.02 N·m, 0.3 N·m, 1 N), which the controllers do not model"
    assert unmodelled in (report_dir / "report.md").read_text()
    # The same friction declared in [arm]: the nominal model's own.
    summary["config"]["arm"]["friction"] = [0.02, 0.3, 1.0]
    text = report_markdown(summary, check)
    assert "(0.02 N·m, 0.3 N·m, 1 N), the [arm] friction, which the controllers model." in text
    assert "do not model" not in text
