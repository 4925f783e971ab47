import numpy as np
import pinocchio as pin
import pytest
from conftest import COMMITTED_URDF, random_states

from rrp_arm.arm.dynamics import ArmDynamics
from rrp_arm.arm.model import load_arm, with_payload
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ModelError, ParameterError


def test_joints_limits_gravity_and_frames(arm):
    model = arm.model
    assert tuple(model.names)[1:] == JOINT_NAMES
    assert (model.nq, model.nv) == (3, 3)
    np.testing.assert_array_equal(model.lowerPositionLimit, Q_LOWER)
    np.testing.assert_array_equal(model.upperPositionLimit, Q_UPPER)
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -9.81])
    assert arm.payload_mass == 0.5
    assert model.frames[arm.ee_frame_id].name == "ee"
    np.testing.assert_array_equal(model.frames[arm.ee_frame_id].placement.translation, [0, 0, 0.1])
    assert len(arm.visual_model.geometryObjects) == 4


def test_total_mass(arm, params):
    data = arm.model.createData()
    total = pin.computeTotalMass(arm.model, data)
    assert total == pytest.approx(params.m1 + params.m2 + params.m3 + params.M, rel=1e-15)


def test_gravity_comes_from_the_caller():
    arm = load_arm(gravity=1.62)
    np.testing.assert_array_equal(arm.model.gravity.linear, [0.0, 0.0, -1.62])
    assert arm.gravity == 1.62
    with pytest.raises(ParameterError, match=r"invalid parameter g=-1"):
        load_arm(gravity=-1.0)


@pytest.mark.parametrize("M", [0.0, 0.3, 0.6, 2.0])
def test_payload_variant_equals_a_urdf_rendered_with_that_payload(arm, M):
    variant = with_payload(arm, M)
    rendered = load_arm(params=ArmParameters(M=M))
    assert variant.payload_mass == M
    for i in range(1, arm.model.njoints):
        np.testing.assert_allclose(
            variant.model.inertias[i].matrix(),
            rendered.model.inertias[i].matrix(),
            rtol=0,
            atol=1e-15,
        )
    a, b = ArmDynamics(variant), ArmDynamics(rendered)
    for q, qd, qdd, f in random_states(seed=2, n=5):
        np.testing.assert_allclose(
            a.inverse_dynamics(q, qd, qdd, f), b.inverse_dynamics(q, qd, qdd, f), rtol=1e-13
        )


def test_payload_variant_leaves_the_original_alone(arm):
    before = arm.model.inertias[3].matrix().copy()
    with_payload(arm, 0.6)
    np.testing.assert_array_equal(arm.model.inertias[3].matrix(), before)
    assert arm.payload_mass == 0.5


@pytest.mark.parametrize("M", [-0.1, float("nan"), float("inf"), "heavy"])
def test_payload_variant_rejects_bad_mass(arm, M):
    with pytest.raises(ParameterError, match=r"^invalid parameter M=.*: expected a payload mass"):
        with_payload(arm, M)


def test_missing_file(tmp_path):
    path = tmp_path / "missing.urdf"
    with pytest.raises(ModelError) as info:
        load_arm(path)
    assert str(info.value) == f"{path}: cannot read the URDF: No such file or directory"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("not xml at all", "not a URDF: invalid XML (syntax error: line 1, column 0)"),
        ("<sdf version='1.6'/>", "not a URDF: the root element is <sdf>, expected <robot>"),
    ],
)
def test_not_a_urdf(tmp_path, text, message):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        load_arm(path)
    assert str(info.value) == f"{path}: {message}"


def test_another_robot_is_refused(tmp_path):
    from conftest import example_robot_urdf

    pendulum = example_robot_urdf("double_pendulum.urdf")
    with pytest.raises(ModelError) as info:
        load_arm(pendulum)
    assert str(info.value) == (
        f"{pendulum}: expected the joints theta1, theta2, d3 (nq = 3), got joint1, joint2 (nq = 2)"
    )


def test_renamed_joint_is_refused(tmp_path):
    path = tmp_path / "renamed.urdf"
    path.write_text(COMMITTED_URDF.read_text().replace('name="d3"', 'name="slider"'))
    with pytest.raises(ModelError, match="got theta1, theta2, slider"):
        load_arm(path)


def test_prismatic_joint_turned_revolute_is_refused(tmp_path):
    path = tmp_path / "wrong_type.urdf"
    text = COMMITTED_URDF.read_text().replace(
        '<joint name="d3" type="prismatic">', '<joint name="d3" type="revolute">'
    )
    path.write_text(text)
    with pytest.raises(ModelError, match="joint 'd3' is a JointModelRZ, expected a JointModelPZ"):
        load_arm(path)
