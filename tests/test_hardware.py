"""The arm as hardware: effort limits the plant clips at, viscous damping, both in the URDF."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import in_process
from scipy.integrate import trapezoid

from rrp_arm.arm.dynamics import check_consistent
from rrp_arm.arm.model import load_arm, render_urdf
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import ModelError, ParameterError
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.config import from_dict
from rrp_arm.study.scenarios import prepare, run_scenario

T_GRID = np.arange(1001) * 1e-3
LIMIT = np.array([1.0, 8.0, 30.0])  # the documented defaults [N·m, N·m, N]


@pytest.fixture(scope="module")
def limited():
    return prepare(from_dict({}))


@pytest.fixture(scope="module")
def unlimited():
    return prepare(from_dict({"sim": {"saturate": False}}))


@pytest.mark.parametrize(
    ("changes", "controller", "limit"),
    [
        # Adaptive control from the perturbed start asks for 9.87 N·m at joint 2: it gets 8.
        ({}, "adaptive", LIMIT),
        # Computed torque, integrated in continuous time, asks for 5.15 N·m: a 4 N·m motor.
        (
            {"control": {"continuous": True}, "arm": {"effort_limit": [1.0, 4.0, 30.0]}},
            "computed-torque",
            np.array([1.0, 4.0, 30.0]),
        ),
    ],
    ids=["fixed-step", "continuous"],
)
def test_efforts_never_exceed_the_effort_limits(changes, controller, limit):
    run = run_scenario(prepare(from_dict(changes)), "perturbed-start", controller)
    peak = np.abs(run.simulation.tau).max(axis=0)
    assert np.all(peak <= limit)
    assert peak[1] == limit[1]
    assert run.saturated_s[0] == 0.0 and run.saturated_s[2] == 0.0
    assert 0.001 < run.saturated_s[1] < 0.5
    assert run.status == "converged"  # it recovers from the saturation


def test_without_saturation_the_numbers_are_the_unlimited_arms(unlimited):
    # The release before had no effort limits: these are its report's numbers.
    run = run_scenario(unlimited, "perturbed-start", "adaptive")
    np.testing.assert_allclose(
        np.abs(run.simulation.tau).max(axis=0), [0.145, 9.865, 15.841], atol=5e-4
    )
    assert run.ee_error_ratio[-1] == pytest.approx(6.028e-07, rel=1e-3)
    assert run.saturated_s[1] > 0.0  # beyond the limit, which it reports


@pytest.mark.parametrize("controller", ["open-loop", "pd", "computed-torque", "adaptive"])
def test_a_run_within_the_limits_is_the_same_to_the_bit(limited, unlimited, controller):
    a = run_scenario(limited, "nominal", controller).simulation
    b = run_scenario(unlimited, "nominal", controller).simulation
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_the_open_loop_is_clipped_in_continuous_time_too():
    # The plan needs 3.456 N·m at joint 2: a 3 N·m motor cannot hold the line.
    setup = prepare(from_dict({"arm": {"effort_limit": [1.0, 3.0, 30.0]}}))
    run = run_scenario(setup, "nominal", "open-loop")
    assert np.abs(run.simulation.tau[:, 1]).max() == 3.0
    assert run.saturated_s[1] > 0.1
    assert run.status == "diverged"


def test_damping_dissipates_exactly_its_power():
    # With no efforts and viscous friction b, dE/dt = −q̇ᵀ B q̇: the energy lost is its integral.
    b = np.array([0.02, 0.05, 0.4])
    arm = load_arm(params=ArmParameters(damping=tuple(b)))
    q0, qd0 = np.array([0.3, -0.4, 0.2]), np.array([1.5, -1.0, 0.4])
    sim = simulate(arm, lambda t, q, qd: np.zeros(3), q0, qd0, T_GRID)
    data = arm.model.createData()
    energy = np.array(
        [
            pin.computeKineticEnergy(arm.model, data, q, qd)
            + pin.computePotentialEnergy(arm.model, data, q)
            for q, qd in zip(sim.q, sim.qd, strict=True)
        ]
    )
    power = (sim.qd**2 * b).sum(axis=1)
    lost = energy[0] - energy[-1]
    assert lost == pytest.approx(trapezoid(power, sim.t), rel=1e-5)
    assert np.all(np.diff(energy) <= 1e-12)
    assert lost > 0.01


def test_the_urdf_carries_the_limits_and_the_damping():
    params = ArmParameters(
        effort_limit=(2.0, 9.0, 40.0), velocity_limit=(1.0, 2.0, 0.5), damping=(0.1, 0.2, 0.3)
    )
    model = load_arm(params=params).model
    np.testing.assert_array_equal(model.effortLimit, [2.0, 9.0, 40.0])
    np.testing.assert_array_equal(model.velocityLimit, [1.0, 2.0, 0.5])
    np.testing.assert_array_equal(model.damping, [0.1, 0.2, 0.3])
    assert '<limit lower="0" upper="0.5" effort="40.0" velocity="0.5" />' in render_urdf(params)


def test_a_urdf_whose_hardware_differs_from_the_arm_table_is_refused(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(render_urdf(ArmParameters(effort_limit=(1.0, 12.0, 30.0))))
    with pytest.raises(ModelError, match=r"its effort_limit is \[1.0, 12.0, 30.0\], \[arm\] "):
        check_consistent(load_arm(path), ArmParameters())


def test_a_urdf_motor_without_effort_is_refused(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(render_urdf().replace('effort="8.0"', 'effort="0"'))
    with pytest.raises(ModelError, match="joint 'theta2' has effort limit 0: expected > 0$"):
        load_arm(path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[arm]\neffort_limit = [1, -2, 3]\n",
            "[arm] effort_limit = [1, -2, 3]: expected 3 numbers > 0 [N*m, N*m, N]",
        ),
        ("[arm]\ndamping = [0, 0]\n", "[arm] damping = [0, 0]: expected 3 numbers"),
        ("[sim]\nsaturate = 1\n", "[sim] saturate = 1: expected true or false"),
    ],
)
def test_bad_hardware_is_refused_in_one_line(capsys, tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, out, err = in_process(
        capsys, ["run", "--config", str(path), "--out", str(tmp_path / "o")]
    )
    assert code == 2
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


def test_the_api_refuses_a_bad_limit():
    with pytest.raises(ParameterError, match=r"effort_limit\[2\]=-1"):
        ArmParameters(effort_limit=(1.0, 1.0, -1.0))
    with pytest.raises(ParameterError, match="effort_limit"):
        zero = np.zeros(3)
        simulate(load_arm(), lambda t, q, qd: zero, zero, zero, T_GRID, effort_limit=[1, 0, 1])
