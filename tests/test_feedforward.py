"""Sections 2 and 3: efforts and the joint-2 reaction along the plan."""

import numpy as np
import pytest

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.control import make_controller
from rrp_arm.motion.plan import joint_axis, line_plan, plan_dynamics
from rrp_arm.sim.simulate import interpolated_efforts

sp = pytest.importorskip("sympy")


@pytest.fixture(scope="module")
def plan(params):
    return line_plan(params, (0.35, 0.0, 0.5), (0.0, 0.35, 0.7))


@pytest.fixture(scope="module")
def samples(plan):
    return plan.sample(1e-3)


@pytest.fixture(scope="module")
def along_plan(arm, samples):
    return plan_dynamics(arm, samples)


def test_efforts_agree_with_the_closed_form(params, samples, along_plan):
    expected = np.array(
        [
            cf.inverse_dynamics(params, q, qd, qdd)
            for q, qd, qdd in zip(samples.q, samples.qd, samples.qdd, strict=True)
        ]
    )
    np.testing.assert_allclose(along_plan.tau, expected, rtol=1e-12, atol=1e-14)


def feed_forward(controller, plan, t):
    still = np.zeros((3, 1))
    return controller.efforts(t, still, still, plan.reference(t))[:, 0]


def test_exact_feed_forward_is_the_sampled_rnea(arm, plan, samples, along_plan):
    ff = make_controller("open-loop", ParallelDynamics(arm), plan)
    for k in (0, 137, 1000, 2000):
        tau = feed_forward(ff, plan, samples.t[k])
        np.testing.assert_allclose(tau, along_plan.tau[k], rtol=1e-14, atol=1e-14)


def test_interpolated_feed_forward_is_exact_on_the_samples_only(samples, along_plan, arm, plan):
    interp = interpolated_efforts(samples.t, along_plan.tau)
    np.testing.assert_allclose(interp(samples.t[500]), along_plan.tau[500], rtol=1e-15)
    between = 0.5 * (samples.t[500] + samples.t[501])
    exact = feed_forward(make_controller("open-loop", ParallelDynamics(arm), plan), plan, between)
    gap = np.abs(interp(between) - exact).max()
    assert 0 < gap < 1e-5  # linear interpolation error, O(dt²)
    # Held at the ends outside the samples.
    np.testing.assert_array_equal(interp(5.0), along_plan.tau[-1])


def test_joint_2_axis_is_the_declared_one(arm):
    np.testing.assert_array_equal(joint_axis(arm, "theta2"), [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(joint_axis(arm, "d3"), [0.0, 0.0, 1.0])


def _newton_euler_force_on_link2(params):
    """Σ m (a_com − g) over link 2, link 3+4 and the payload, rotated into link 2's frame.

    Built from the geometry with sympy, independently of Pinocchio and of the closed form.
    """
    t1, t2, d3 = q = sp.symbols("t1 t2 d3", real=True)
    qd = sp.symbols("w1 w2 v3", real=True)
    qdd = sp.symbols("a1 a2 a3", real=True)
    c1, s1, c2, s2 = sp.cos(t1), sp.sin(t1), sp.cos(t2), sp.sin(t2)
    R_world_link2 = sp.Matrix([[c1, -s1, 0], [s1, c1, 0], [0, 0, 1]]) * sp.Matrix(
        [[c2, 0, -s2], [0, 1, 0], [s2, 0, c2]]
    )
    x2, z2 = R_world_link2[:, 0], R_world_link2[:, 2]
    joint2 = sp.Matrix([0, 0, params.l1])
    joint3 = joint2 + params.l2 * x2
    bodies = [
        (params.m2, joint2 + params.l2 / 2 * x2),
        (params.m3, joint3 + (d3 + params.l4 - params.l / 2) * z2),
        (params.M, joint3 + (d3 + params.l4) * z2),
    ]
    g = sp.Matrix([0, 0, -params.g])
    Q, QD, QDD = sp.Matrix(q), sp.Matrix(qd), sp.Matrix(qdd)
    force = sp.zeros(3, 1)
    for m, c in bodies:
        J = c.jacobian(Q)
        Jdot = sum((J.diff(qk) * vk for qk, vk in zip(q, qd, strict=True)), sp.zeros(3, 3))
        force += m * (J * QDD + Jdot * QD - g)
    return sp.lambdify((q, qd, qdd), R_world_link2.T * force, "numpy")


def test_reaction_at_joint_2_matches_the_newton_euler_sum(params, samples, along_plan):
    force_on_link2 = _newton_euler_force_on_link2(params)
    axis = np.array([0.0, -1.0, 0.0])
    for k in range(0, len(samples.t), 20):
        expected = np.asarray(force_on_link2(samples.q[k], samples.qd[k], samples.qdd[k]))
        expected = expected.reshape(3)
        scale = np.linalg.norm(expected)
        np.testing.assert_allclose(along_plan.wrench2[k, :3], expected, rtol=0, atol=1e-10 * scale)
        assert abs(along_plan.f2_axis[k] - expected @ axis) <= 1e-10 * scale


def test_reaction_is_not_trivially_zero(along_plan):
    # Along the axis it is a few tenths of a newton; the full force carries the weight.
    assert 0.3 < np.abs(along_plan.f2_axis).max() < 1.0
    assert np.linalg.norm(along_plan.wrench2[:, :3], axis=1).min() > 10.0


def test_interpolated_efforts_are_np_interp_per_joint():
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(0.0, 2.0, 300))
    tau = rng.normal(0.0, 3.0, (300, 3))
    feed = interpolated_efforts(t, tau)
    times = np.concatenate([rng.uniform(-0.5, 2.5, 2000), t])  # outside, inside, on the knots
    expected = np.array([[np.interp(x, t, tau[:, k]) for k in range(3)] for x in times])
    np.testing.assert_allclose(np.array([feed(x) for x in times]), expected, rtol=0, atol=1e-14)
