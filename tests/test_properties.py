"""Property-based checks over the parameter space (hypothesis).

Every arm the parameters can describe, not only the default one: the URDF rendered from random
parameters, loaded by Pinocchio, agrees with the closed form; the inverse kinematics
round-trips; the plan between random reachable points stays on its segment. Example counts:
the "ci" profile (30 per property, derandomized) runs in ``make test``; the "long" profile (500)
with ``pytest tests/test_properties.py --hypothesis-profile=long``.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.closed_form import ReachError, inverse_kinematics
from rrp_arm.arm.dynamics import ArmDynamics
from rrp_arm.arm.model import load_arm
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.motion.plan import PlanError, line_plan

RTOL = 1e-10


@st.composite
def arms(draw) -> ArmParameters:
    """Arms from a few centimetres to a couple of metres, light to heavy, any tip offset."""
    l = draw(st.floats(0.05, 2.0))  # noqa: E741 - the report's name
    return ArmParameters(
        l1=draw(st.floats(0.05, 2.0)),
        l2=draw(st.floats(0.02, 1.0)),
        l=l,
        l4=draw(st.floats(0.0, 1.0)) * l,
        d=draw(st.floats(0.002, 0.1)),
        rho=draw(st.floats(500.0, 20000.0)),
        M=draw(st.one_of(st.just(0.0), st.floats(0.0, 5.0))),
        g=draw(st.floats(0.0, 20.0)),
    )


unit = st.floats(0.0, 1.0)
states = st.tuples(*[unit] * 3)
signed = st.tuples(*[st.floats(-1.0, 1.0)] * 3)


def _within_limits(u) -> np.ndarray:
    return Q_LOWER + np.asarray(u) * (Q_UPPER - Q_LOWER)


def _err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)))


@given(p=arms(), u=states, v=signed, acc=signed, force=signed, tau=signed)
def test_rendered_urdf_agrees_with_the_closed_form(p, u, v, acc, force, tau):
    """Relative to each quantity's natural scale, not to its value, which can cancel to ~0."""
    dyn = ArmDynamics(load_arm(params=p))
    q = _within_limits(u)
    qd = 2.0 * np.asarray(v)
    qdd = 5.0 * np.asarray(acc)
    f = 20.0 * np.asarray(force)
    efforts = 10.0 * np.asarray(tau)
    H, C = cf.mass_matrix(p, q), cf.coriolis_matrix(p, q, qd)
    J = cf.ee_jacobian(p, q)
    n = np.linalg.norm
    weight = p.g * (p.m2 + p.m3 + p.M) * (p.l2 + p.l + p.l4)  # [N·m]: the size of G
    scale_c = n(C) * n(qd)
    scale_tau = n(H) * n(qdd) + scale_c + weight + n(J) * n(f)
    assert _err(dyn.mass_matrix(q), H) <= RTOL * n(H)
    assert _err(dyn.coriolis_matrix(q, qd) @ qd, C @ qd) <= RTOL * scale_c
    assert _err(dyn.gravity(q), cf.gravity_vector(p, q)) <= RTOL * weight
    assert _err(dyn.inverse_dynamics(q, qd, qdd, f), cf.inverse_dynamics(p, q, qd, qdd, f)) <= (
        RTOL * scale_tau
    )
    # q̈ comes out of a solve: its scale is ‖H⁻¹‖ times that of the efforts.
    scale_qdd = n(np.linalg.inv(H), 2) * (n(efforts) + scale_c + weight + n(J) * n(f))
    assert (
        _err(dyn.forward_dynamics(q, qd, efforts, f), cf.forward_dynamics(p, q, qd, efforts, f))
        <= RTOL * scale_qdd
    )


@given(p=arms(), u=states)
def test_inverse_kinematics_round_trips_where_reachable(p, u):
    q = _within_limits(u)
    reach = p.l2 * np.cos(q[1]) - (q[2] + p.l4) * np.sin(q[1])
    assume(reach > 1e-3 * (p.l2 + p.l))  # the report's branch, away from the base axis
    assume(q[2] + p.l4 > 1e-6)
    point = cf.ee_position(p, q)
    q_back = inverse_kinematics(p, point)
    size = p.l1 + p.l2 + p.l
    np.testing.assert_allclose(cf.ee_position(p, q_back), point, rtol=0, atol=1e-12 * size)
    np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-7)


@given(p=arms(), direction=signed, fraction=st.floats(0.0, 0.999))
def test_points_too_close_to_joint_2_are_refused(p, direction, fraction):
    d = np.asarray(direction)
    assume(np.linalg.norm(d[:2]) > 1e-3)
    # Closer to joint 2 than link 2 allows: no r = d3 + l4 ≥ 0 reaches it.
    point = np.array([0.0, 0.0, p.l1]) + fraction * p.l2 * d / np.linalg.norm(d)
    try:
        inverse_kinematics(p, point)
    except ReachError as exc:
        assert exc.reason.startswith(("it is ", "it lies on the base axis"))
    else:
        raise AssertionError(f"{point} was accepted")


@given(p=arms(), u=states)
def test_points_beyond_the_slider_are_refused(p, u):
    q = _within_limits(u)
    q[2] = Q_UPPER[2] * (1.0 + 0.5 * u[0]) + 1e-3  # past the slider's travel
    reach = p.l2 * np.cos(q[1]) - (q[2] + p.l4) * np.sin(q[1])
    assume(reach > 1e-3)
    try:
        inverse_kinematics(p, cf.ee_position(p, q))
    except ReachError as exc:
        assert "d3 = " in exc.reason and "above its upper limit 0.5 m" in exc.reason
    else:
        raise AssertionError("a point beyond the slider was accepted")


@settings(suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(p=arms(), ua=states, step=signed)
def test_plan_between_reachable_points_stays_on_the_segment(p, ua, step):
    # B near A in joint space, so that most straight lines between them are feasible.
    qa = _within_limits(ua)
    qb = np.clip(qa + 0.25 * (Q_UPPER - Q_LOWER) * np.asarray(step), Q_LOWER, Q_UPPER)
    for q in (qa, qb):
        assume(p.l2 * np.cos(q[1]) - (q[2] + p.l4) * np.sin(q[1]) > 1e-2 * (p.l2 + p.l))
    A, B = cf.ee_position(p, qa), cf.ee_position(p, qb)
    assume(np.linalg.norm(B - A) > 1e-3)
    try:
        plan = line_plan(p, tuple(A), tuple(B), T=1.0)
    except PlanError:
        assume(False)  # the straight line between them leaves the workspace: refused, fine
    samples = plan.sample(0.01)
    tips = np.array([cf.ee_position(p, q) for q in samples.q])
    u = (B - A) / np.linalg.norm(B - A)
    rel = tips - A
    off_line = rel - (rel @ u)[:, None] * u
    size = p.l1 + p.l2 + p.l
    assert np.abs(off_line).max() <= 1e-11 * size
    assert np.all(samples.q >= Q_LOWER - 1e-12) and np.all(samples.q <= Q_UPPER + 1e-12)
