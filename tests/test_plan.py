import math

import numpy as np
import pinocchio as pin
import pytest

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.closed_form import inverse_kinematics_unchecked
from rrp_arm.exceptions import NonFiniteError, ParameterError, UnknownNameError
from rrp_arm.motion.plan import PlanError, line_plan
from rrp_arm.motion.timing import POLYNOMIALS, time_scaling

A = (0.35, 0.0, 0.50)
B = (0.0, 0.35, 0.70)


@pytest.fixture(scope="module")
def plan(params):
    return line_plan(params, A, B, T=2.0)


@pytest.fixture(scope="module")
def samples(plan):
    return plan.sample(1e-3)


def test_grid_has_both_ends(samples):
    assert samples.t.shape == (2001,)
    assert samples.t[0] == 0.0
    assert samples.t[-1] == 2.0
    np.testing.assert_allclose(np.diff(samples.t), 1e-3, rtol=1e-12)


def test_passes_through_A_and_B(params, samples):
    np.testing.assert_allclose(samples.p[0], A, atol=0)
    np.testing.assert_allclose(samples.p[-1], B, atol=1e-16)
    np.testing.assert_allclose(cf.ee_position(params, samples.q[0]), A, atol=1e-15)
    np.testing.assert_allclose(cf.ee_position(params, samples.q[-1]), B, atol=1e-15)


def test_joints_keep_the_tip_on_the_segment(params, samples):
    a, b = np.array(A), np.array(B)
    u = (b - a) / np.linalg.norm(b - a)
    tips = np.array([cf.ee_position(params, q) for q in samples.q])
    rel = tips - a
    off_line = rel - (rel @ u)[:, None] * u
    assert np.abs(off_line).max() <= 1e-12
    along = rel @ u
    assert along.min() >= -1e-12
    assert along.max() <= np.linalg.norm(b - a) + 1e-12
    assert np.all(np.diff(along) >= -1e-15)  # monotonic: the quintic never backs up


def test_rest_at_both_ends(samples):
    for k in (0, -1):
        np.testing.assert_allclose(samples.qd[k], 0.0, atol=1e-15)
        np.testing.assert_allclose(samples.qdd[k], 0.0, atol=1e-15)
        np.testing.assert_allclose(samples.pd[k], 0.0, atol=1e-15)
        np.testing.assert_allclose(samples.pdd[k], 0.0, atol=1e-15)


@pytest.mark.parametrize("t", [0.05, 0.4, 0.77, 1.0, 1.5, 1.93])
def test_rates_agree_with_central_differences(plan, t):
    h = 1e-5
    q_plus, qd_plus, _ = plan.joint(t + h)
    q_minus, qd_minus, _ = plan.joint(t - h)
    _, qd, qdd = plan.joint(t)
    np.testing.assert_allclose(qd, (np.subtract(q_plus, q_minus)) / (2 * h), rtol=0, atol=1e-9)
    np.testing.assert_allclose(qdd, (np.subtract(qd_plus, qd_minus)) / (2 * h), rtol=0, atol=1e-8)


@pytest.mark.parametrize("k", [1, 250, 800, 1000, 1600, 1999])
def test_joint_accelerations_give_the_planned_tip_acceleration_in_pinocchio(arm, samples, k):
    # Independent of the plan's own J̇: Pinocchio's classical acceleration of the ee point.
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, samples.q[k], samples.qd[k], samples.qdd[k])
    pin.updateFramePlacements(arm.model, data)
    a = pin.getFrameClassicalAcceleration(arm.model, data, arm.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(a.linear, samples.pdd[k], rtol=0, atol=1e-13)
    v = pin.getFrameVelocity(arm.model, data, arm.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(v.linear, samples.pd[k], rtol=0, atol=1e-14)


def test_joint_states_match_the_closed_form_inverse_kinematics(params, samples):
    np.testing.assert_allclose(
        inverse_kinematics_unchecked(params, samples.p), samples.q, rtol=0, atol=1e-15
    )


def test_constant_outside_the_duration(plan):
    for t, end in ((-1.0, 0), (2.5, -1)):
        q, qd, qdd = plan.joint(t)
        q_end, _, _ = plan.joint(0.0 if end == 0 else 2.0)
        np.testing.assert_array_equal(q, q_end)
        np.testing.assert_array_equal(qd, 0.0)
        np.testing.assert_array_equal(qdd, 0.0)


def test_samples_are_read_only(samples):
    with pytest.raises(ValueError):
        samples.q[0, 0] = 1.0


@pytest.mark.parametrize(
    ("profile", "tau", "expected"),
    [
        ("quintic", 0.5, (0.5, 1.875, 0.0)),
        ("cubic", 0.5, (0.5, 1.5, 0.0)),
        ("cubic", 0.0, (0.0, 0.0, 6.0)),
        ("quintic", 1.0, (1.0, 0.0, 0.0)),
    ],
)
def test_time_scaling_values(profile, tau, expected):
    np.testing.assert_allclose(time_scaling(profile, tau), expected, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("profile", POLYNOMIALS)
def test_time_scaling_holds_outside_and_keeps_nan(profile):
    # Before, at, inside and after both ends: the cubic's acceleration is −6 at τ = 1, 0 past it.
    tau = np.array([-1.0, -1e-12, 0.0, 1.0, 1.0 + 1e-12, 3.0, np.nan])
    end = time_scaling(profile, 1.0)
    expected = [(0.0, 0.0, 0.0)] * 2 + [time_scaling(profile, 0.0), end, (1.0, 0.0, 0.0)]
    expected = np.array([*expected, (1.0, 0.0, 0.0), (np.nan,) * 3], dtype=float)
    np.testing.assert_allclose(np.array(time_scaling(profile, tau)).T, expected, atol=1e-15)


@pytest.mark.parametrize("profile", POLYNOMIALS)
def test_reference_is_the_joint_states_as_columns(params, profile):
    plan = line_plan(params, A, B, T=2.0, profile=profile)
    t = np.concatenate([np.random.default_rng(3).uniform(-0.5, 2.5, 500), [0.0, 2.0]])
    ref = plan.reference(t)
    assert ref.shape == (len(t), 3, 3, 1) and not ref.flags.writeable
    for kind, states in enumerate(plan.joint(t)):
        np.testing.assert_array_equal(ref[:, kind, :, 0], states)
    np.testing.assert_array_equal(plan.reference(t[7]), ref[7])
    with pytest.raises(NonFiniteError, match="expected finite values in t"):
        plan.joint(np.nan)


def test_cubic_profile_rests_at_the_ends_but_jumps_in_acceleration(params):
    cubic = line_plan(params, A, B, T=2.0, profile="cubic")
    s = cubic.sample(1e-3)
    np.testing.assert_allclose(s.qd[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(s.pdd[0]), 6.0 / 4.0 * cubic.length, rtol=1e-14)


def test_limit_crossing_names_time_point_and_limit(params):
    # Both ends are feasible, but the line passes 0.163 m from joint 2, where the slider would
    # have to retract below d3 = 0 (it reaches 0 at sqrt(l2² + l4²) = 0.180 m).
    with pytest.raises(PlanError) as info:
        line_plan(params, (0.33, -0.1, 0.4), (-0.1, 0.33, 0.4))
    message = str(info.value)
    assert message.startswith("the path from A to B is not feasible at t = ")
    assert "d3 = " in message and "is below its lower limit 0 m" in message


def test_path_behind_the_base_leaves_theta1_limits(params):
    with pytest.raises(PlanError, match=r"theta1 = -?3\.\d+ rad is (above|below) its"):
        line_plan(params, (-0.3, 0.1, 0.5), (-0.3, -0.1, 0.5))


def test_path_through_the_base_axis_is_refused(params):
    with pytest.raises(PlanError, match="on the base axis"):
        line_plan(params, (0.3, 0.0, 0.6), (-0.3, 0.0, 0.6))


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"B": (0.9, 0.0, 0.4)}, PlanError, "B = (0.9000, 0.0000, 0.4000) m is not reachable: d3"),
        ({"T": 0.0}, ParameterError, "invalid parameter T=0.0: expected a duration > 0 [s]"),
        ({"T": -2.0}, ParameterError, "invalid parameter T=-2.0: expected a duration > 0 [s]"),
        ({"T": math.nan}, ParameterError, "invalid parameter T=nan"),
        ({"A": (0.35, 0.0)}, ParameterError, "expected three finite coordinates [m]"),
        ({"profile": "septic"}, UnknownNameError, "expected one of quintic, cubic"),
    ],
)
def test_bad_plans(params, kwargs, error, message):
    args = {"A": A, "B": B, "T": 2.0} | kwargs
    with pytest.raises(error) as info:
        line_plan(params, **args)
    assert message in str(info.value)


@pytest.mark.parametrize("dt", [0.0, -1e-3, 0.3, math.inf])
def test_bad_time_steps(plan, dt):
    with pytest.raises(ParameterError, match=r"invalid parameter dt="):
        plan.sample(dt)
