import dataclasses

import numpy as np
import pytest

from rrp_arm.control.base import CONTROLLERS, make_controller
from rrp_arm.exceptions import UnknownNameError
from rrp_arm.study.config import ControlConfig, RunConfig
from rrp_arm.study.scenarios import prepare, run_scenario


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def runs(setup):
    return {
        (name, c): run_scenario(setup, name, c)
        for name in ("perturbed-start", "heavy-payload")
        for c in ("pd", "computed-torque")
    }


@pytest.mark.parametrize("controller", ["pd", "computed-torque"])
def test_feedback_pulls_a_perturbed_start_back_onto_the_plan(runs, controller):
    r = runs[("perturbed-start", controller)]
    assert r.ee_error_ratio[0] == pytest.approx(0.01 / np.linalg.norm([0.35, 0.35, 0.2]))
    assert r.error_after(0.5) < 0.1 * r.ee_error_ratio[0]
    assert r.ee_error_ratio[-1] < 0.02 * r.ee_error_ratio[0]
    assert r.status == "converged"


@pytest.mark.parametrize("scenario", ["perturbed-start", "heavy-payload"])
def test_computed_torque_meets_the_target(runs, scenario):
    assert runs[(scenario, "computed-torque")].ee_error_ratio[-1] < 1e-3


def test_computed_torque_with_a_perfect_model_tracks_the_plan(setup):
    continuous = dataclasses.replace(
        setup.config, control=dataclasses.replace(setup.config.control, continuous=True)
    )
    r = run_scenario(dataclasses.replace(setup, config=continuous), "nominal", "computed-torque")
    assert r.ee_error_ratio.max() <= 1e-6


def test_sampled_feedback_holds_the_efforts_between_instants(setup):
    ct = make_controller("computed-torque", setup.arm, setup.plan)
    r = run_scenario(setup, "nominal", "computed-torque")
    # On the 1 ms grid each sample is an instant: the recorded effort is the controller's output
    # for the recorded state at that time.
    k = 700
    np.testing.assert_allclose(
        r.simulation.tau[k], ct.efforts(r.simulation.t[k], r.simulation.q[k], r.simulation.qd[k]),
        rtol=1e-12, atol=1e-12,
    )  # fmt: skip


def test_pd_gains_follow_the_inertia_at_the_start(setup):
    pd = make_controller("pd", setup.arm, setup.plan, ControlConfig(omega_n=10.0, zeta=0.5))
    import pinocchio as pin

    H = pin.crba(setup.arm.model, setup.arm.model.createData(), setup.samples.q[0])
    np.testing.assert_allclose(pd.kp, 100.0 * np.diag(H), rtol=1e-14)
    np.testing.assert_allclose(pd.kd, 10.0 * np.diag(H), rtol=1e-14)


def test_open_loop_ignores_the_state(setup):
    ol = make_controller("open-loop", setup.arm, setup.plan)
    a = ol.efforts(0.8, np.zeros(3), np.zeros(3))
    b = ol.efforts(0.8, np.ones(3), -np.ones(3))
    np.testing.assert_array_equal(a, b)
    assert not ol.feedback


def test_unknown_controller_lists_the_valid_ones(setup):
    with pytest.raises(UnknownNameError) as info:
        make_controller("pid", setup.arm, setup.plan)
    assert str(info.value) == f"unknown controller 'pid': expected one of {', '.join(CONTROLLERS)}"
