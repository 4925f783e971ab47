import numpy as np
import pytest
from conftest import random_states

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.closed_form import ReachError, inverse_kinematics, inverse_kinematics_unchecked
from rrp_arm.arm.parameters import ArmParameters


def _on_branch(q):
    # The report's branch: the tip in front of link 2 (positive reach), slider pointing out.
    p = ArmParameters()
    return p.l2 * np.cos(q[1]) - (q[2] + p.l4) * np.sin(q[1]) > 1e-3


BRANCH_STATES = [s[0] for s in random_states(seed=11, n=60) if _on_branch(s[0])]


def test_enough_states_on_the_branch():
    assert len(BRANCH_STATES) >= 25


@pytest.mark.parametrize("q", BRANCH_STATES)
def test_inverse_kinematics_round_trips(params, q):
    p = cf.ee_position(params, q)
    q_back = inverse_kinematics(params, p)
    np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cf.ee_position(params, q_back), p, rtol=0, atol=1e-15)


def test_vectorised_form_matches(params):
    points = np.array([[0.35, 0.0, 0.5], [0.0, 0.35, 0.7], [-0.2, 0.1, 0.3]])
    q = inverse_kinematics_unchecked(params, points)
    for point, qk in zip(points, q, strict=True):
        np.testing.assert_allclose(cf.ee_position(params, qk), point, atol=1e-15)


@pytest.mark.parametrize(
    ("point", "reason"),
    [
        ((0.0, 0.0, 0.6), "it lies on the base axis, where θ1 is undefined"),
        (
            (0.05, 0.0, 0.42),
            "it is 0.0539 m from joint 2, closer than link 2 (l2 = 0.1500 m) allows",
        ),
        ((0.9, 0.0, 0.4), "d3 = 0.787412 m is above its upper limit 0.5 m"),
        ((0.35, 0.0, -0.3), "theta2 = -2.48509 rad is below its lower limit -1.5708 rad"),
        ((0.158, 0.0, 0.4), "d3 = -0.0503613 m is below its lower limit 0 m"),
        ((np.nan, 0.0, 0.4), "expected three finite coordinates [m]"),
    ],
)
def test_unreachable_points_are_refused_with_the_reason(params, point, reason):
    with pytest.raises(ReachError) as info:
        inverse_kinematics(params, np.array(point))
    assert info.value.reason == reason
    assert str(info.value).startswith("point (")
