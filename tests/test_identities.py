import numpy as np
import pinocchio as pin
import pytest
from conftest import example_robot_urdf

from rrp_arm.exceptions import ParameterError
from rrp_arm.verify.identities import EXACT_RTOL, FD_RTOL, check_identities


def _models():
    from rrp_arm.arm.model import load_arm

    return {
        "rrp_arm": lambda: load_arm().model,
        "ur5": lambda: pin.buildModelFromUrdf(str(example_robot_urdf("ur5_robot.urdf"))),
        "double_pendulum": lambda: pin.buildModelFromUrdf(
            str(example_robot_urdf("double_pendulum.urdf"))
        ),
        "double_pendulum_continuous": lambda: pin.buildModelFromUrdf(
            str(example_robot_urdf("double_pendulum_continuous.urdf"))
        ),
    }


@pytest.mark.parametrize("name", list(_models()))
def test_identities_hold(name):
    model = _models()[name]()
    report = check_identities(model, samples=20, seed=0)
    assert report.failures() == []
    assert report.states == 20
    assert report.min_eigenvalue > 0
    assert report.aba_inverts_rnea <= EXACT_RTOL
    assert report.skew <= FD_RTOL
    assert report.energy_balance <= FD_RTOL


def test_continuous_joints_have_nq_different_from_nv():
    model = _models()["double_pendulum_continuous"]()
    assert (model.nq, model.nv) == (4, 2)


def test_a_non_physical_model_is_caught():
    # A body of negative mass makes H indefinite somewhere.
    model = _models()["double_pendulum"]()
    inertia = model.inertias[2]
    model.inertias[2] = pin.Inertia(-5.0 * inertia.mass, inertia.lever, inertia.inertia)
    report = check_identities(model, samples=20, seed=0)
    assert report.min_eigenvalue < 0
    assert any(line.startswith("min_eigenvalue") for line in report.failures())
    assert not report.passed


def test_seeded_reports_are_reproducible():
    model = _models()["ur5"]()
    assert check_identities(model, samples=3, seed=7) == check_identities(model, samples=3, seed=7)


@pytest.mark.parametrize("samples", [0, -1, 2.5, True])
def test_bad_sample_count(samples):
    with pytest.raises(ParameterError, match="expected an integer >= 1"):
        check_identities(pin.buildSampleModelManipulator(), samples=samples)


def test_sample_manipulator_with_free_flyer_style_joints():
    model = pin.buildSampleModelHumanoidRandom()
    report = check_identities(model, samples=5, seed=1)
    assert report.failures() == []
    assert np.isfinite(report.energy_balance)
