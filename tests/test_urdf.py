import math

import numpy as np
import pytest
import yourdfpy
from conftest import COMMITTED_URDF, random_states

from rrp_arm.arm.dynamics import ArmDynamics
from rrp_arm.arm.model import load_arm, payload_display_radius, render_urdf
from rrp_arm.arm.parameters import JOINT_NAMES, ArmParameters


def test_committed_urdf_is_the_rendering_of_the_defaults():
    assert COMMITTED_URDF.read_text(encoding="utf-8") == render_urdf(ArmParameters()), (
        "urdf/rrp_arm.urdf drifted from the renderer: run `rrp-arm urdf --out urdf/rrp_arm.urdf`"
    )


def test_rendering_is_deterministic():
    assert render_urdf(ArmParameters(M=0.7)) == render_urdf(ArmParameters(M=0.7))


@pytest.fixture(scope="module")
def urdf_yourdfpy():
    return yourdfpy.URDF.load(str(COMMITTED_URDF), build_scene_graph=True, load_meshes=False)


def test_yourdfpy_loads_it_with_joints_limits_and_inertias(urdf_yourdfpy, params):
    robot = urdf_yourdfpy.robot
    assert urdf_yourdfpy.actuated_joint_names == list(JOINT_NAMES)
    joints = {j.name: j for j in robot.joints}
    assert joints["theta1"].type == "revolute"
    assert joints["d3"].type == "prismatic"
    np.testing.assert_array_equal(joints["theta2"].axis, [0.0, -1.0, 0.0])
    assert joints["d3"].limit.lower == 0.0
    assert joints["d3"].limit.upper == 0.5
    assert joints["theta2"].limit.upper == math.pi / 2
    links = {link.name: link for link in robot.links}
    # repr() round-trips: the URDF holds exactly the parameters' doubles.
    assert links["link1"].inertial.mass == params.m1
    assert links["link3"].inertial.mass == params.m3
    assert links["payload"].inertial.mass == params.M
    np.testing.assert_array_equal(
        np.diag(links["link3"].inertial.inertia), [params.m3 * params.l**2 / 12] * 2 + [0.0]
    )
    np.testing.assert_array_equal(
        np.diag(links["link2"].inertial.inertia), [0.0] + [params.m2 * params.l2**2 / 12] * 2
    )


def test_visual_geometry_is_rods_and_a_sphere(urdf_yourdfpy, params):
    links = {link.name: link for link in urdf_yourdfpy.robot.links}
    for name, length in (("link1", params.l1), ("link2", params.l2), ("link3", params.l)):
        cylinder = links[name].visuals[0].geometry.cylinder
        assert cylinder.radius == params.d / 2
        assert cylinder.length == length
    sphere = links["payload"].visuals[0].geometry.sphere
    assert sphere.radius == pytest.approx(payload_display_radius(params), rel=1e-15)
    # A steel sphere of 0.5 kg: (3 M / (4 π ρ))^(1/3).
    assert sphere.radius == pytest.approx(0.024827, abs=1e-6)


def test_massless_payload_has_no_visual(tmp_path):
    path = tmp_path / "massless.urdf"
    path.write_text(render_urdf(ArmParameters(M=0.0)))
    robot = yourdfpy.URDF.load(str(path), load_meshes=False).robot
    payload = next(link for link in robot.links if link.name == "payload")
    assert payload.visuals == []
    assert payload.inertial.mass == 0.0


@pytest.mark.parametrize(("q", "qd", "qdd", "f"), random_states(seed=1, n=10))
def test_yourdfpy_forward_kinematics_agrees_with_pinocchio(urdf_yourdfpy, arm, q, qd, qdd, f):
    urdf_yourdfpy.update_cfg(q)
    T_world_ee = urdf_yourdfpy.get_transform("ee", "base_link")
    dyn = ArmDynamics(arm)
    np.testing.assert_allclose(T_world_ee[:3, 3], dyn.ee_position(q), rtol=0, atol=1e-14)
    for link in ("link1", "link2", "link3"):
        T = urdf_yourdfpy.get_transform(link, "base_link")
        pin_frame = dyn.data.oMf[arm.model.getFrameId(link)]
        np.testing.assert_allclose(T[:3, :3], pin_frame.rotation, rtol=0, atol=1e-14)
        np.testing.assert_allclose(T[:3, 3], pin_frame.translation, rtol=0, atol=1e-14)


def test_rendered_and_committed_urdf_load_to_the_same_model(arm):
    rendered = load_arm()
    for i in range(arm.model.njoints):
        np.testing.assert_array_equal(
            rendered.model.inertias[i].matrix(), arm.model.inertias[i].matrix()
        )
