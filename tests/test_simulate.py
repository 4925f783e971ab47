import numpy as np
import pinocchio as pin
import pytest

from rrp_arm.arm.closed_form import QD_BLOWUP
from rrp_arm.arm.model import load_arm
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import prepare, run_scenario

T_GRID = np.arange(2001) * 1e-3


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def results(setup):
    return {
        name: run_scenario(setup, name) for name in ("nominal", "perturbed-start", "heavy-payload")
    }


def test_nominal_tracks_the_plan(results):
    r = results["nominal"]
    assert r.status == "tracked"
    assert r.simulation.completed
    assert r.ee_error_ratio.max() <= 1e-6
    assert r.simulation.limit_violation_time is None
    assert len(r.simulation.t) == 2001


@pytest.mark.parametrize("name", ["perturbed-start", "heavy-payload"])
def test_perturbed_and_heavy_runs_diverge_cleanly(results, name):
    r = results[name]
    assert r.status == "diverged"
    assert r.simulation.completed
    assert r.ee_error_ratio.max() > 0.01
    assert np.all(np.isfinite(r.simulation.q)) and np.all(np.isfinite(r.ee_error_ratio))
    assert len(r.simulation.t) == 2001


@pytest.mark.parametrize("name", ["perturbed-start", "heavy-payload"])
def test_limit_violation_time_is_the_first_exit(name):
    # Without stops the arm passes through its limits, and the first exit is located.
    sim = run_scenario(prepare(RunConfig().with_changes(sim={"stops": False})), name).simulation
    t_violation = sim.limit_violation_time
    assert t_violation is not None
    outside = np.any((sim.q < Q_LOWER - 1e-12) | (sim.q > Q_UPPER + 1e-12), axis=1)
    first_sample_outside = sim.t[np.argmax(outside)]
    # The event is located between samples: within one 1 ms step before the first sample out.
    assert first_sample_outside - 1e-3 <= t_violation <= first_sample_outside
    assert sim.limit_violation.startswith(("theta", "d3"))


def test_perturbed_start_is_at_rest_one_centimetre_above_A(results):
    r = results["perturbed-start"]
    np.testing.assert_allclose(r.p_world_ee[0], [0.35, 0.0, 0.51], atol=1e-14)
    np.testing.assert_array_equal(r.simulation.qd[0], 0.0)
    assert r.ee_error_ratio[0] == pytest.approx(0.01 / np.linalg.norm([0.35, 0.35, 0.2]))


def test_heavy_payload_simulates_0_6_kg_under_the_0_5_kg_torques(results):
    assert results["heavy-payload"].payload == 0.6
    assert results["heavy-payload"].arm.payload_mass == 0.6
    np.testing.assert_array_equal(
        results["heavy-payload"].simulation.tau, results["nominal"].simulation.tau
    )


def test_report_method_is_slower_and_less_accurate(setup, results):
    config = setup.config.with_changes(solver={"torque_interp": "linear"})
    linear = run_scenario(prepare(config), "nominal")
    assert linear.simulation.nfev > 50 * results["nominal"].simulation.nfev
    assert 1e-4 < linear.ee_error_ratio.max() < 0.02  # the report saw < 2 %
    assert linear.ee_error_ratio.max() > 1e4 * results["nominal"].ee_error_ratio.max()


def _energy(model, data, q, qd):
    return pin.computeKineticEnergy(model, data, q, qd) + pin.computePotentialEnergy(model, data, q)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_free_motion_conserves_energy(gravity):
    arm = load_arm(gravity=gravity)
    q0, qd0 = np.array([0.3, -0.4, 0.2]), np.array([1.5, -1.0, 0.4])
    sim = simulate(arm, lambda t, q, qd: np.zeros(3), q0, qd0, T_GRID)
    assert sim.completed
    data = arm.model.createData()
    energy = np.array(
        [_energy(arm.model, data, q, qd) for q, qd in zip(sim.q, sim.qd, strict=True)]
    )
    scale = np.abs(energy).max()
    assert np.abs(energy - energy[0]).max() <= 1e-8 * scale
    assert np.ptp(sim.q[:, 0]) > 0.5  # it did move


def test_blow_up_ends_cleanly_with_a_status():
    arm = load_arm()
    sim = simulate(
        arm,
        lambda t, q, qd: np.array([0.0, 0.0, 1e5]),
        np.array([0.0, 0.0, 0.2]),
        np.zeros(3),
        T_GRID,
    )
    assert sim.stop_reason.startswith("blow-up at t = ")
    assert f"|qd| > {QD_BLOWUP:g}" in sim.stop_reason
    assert not sim.completed
    assert len(sim.t) < len(T_GRID)
    assert np.all(np.isfinite(sim.q)) and np.all(np.isfinite(sim.qd))
    assert np.linalg.norm(sim.qd, axis=1).max() <= QD_BLOWUP


@pytest.mark.parametrize(("key", "value"), [("atol", 1e-300), ("rtol", 1e-13)])
def test_documented_tolerances_that_crashed_end_in_a_status(key, value):
    # A solver that fails at its first step returned its outputs as plain lists.
    import warnings

    setup = prepare(RunConfig().with_changes(solver={key: value}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy warning reaches the user either
        r = run_scenario(setup, "perturbed-start")
    assert np.all(np.isfinite(r.simulation.q)) and len(r.simulation.t) >= 1
    assert r.status in ("diverged", "tracked", "converged") or "at t = " in r.status
