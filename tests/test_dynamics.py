import re

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_states

from rrp_arm.arm import closed_form as cf
from rrp_arm.exceptions import NonFiniteError, ShapeError

STATES = random_states(seed=3, n=20)


@pytest.mark.parametrize(("q", "qd", "qdd", "f"), STATES)
def test_pinocchio_agrees_with_the_closed_form(dyn, params, q, qd, qdd, f):
    np.testing.assert_allclose(dyn.mass_matrix(q), cf.mass_matrix(params, q), rtol=1e-12, atol=0)
    np.testing.assert_allclose(dyn.gravity(q), cf.gravity_vector(params, q), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        dyn.coriolis_matrix(q, qd) @ qd,
        cf.coriolis_matrix(params, q, qd) @ qd,
        rtol=1e-11,
        atol=1e-15,
    )
    np.testing.assert_allclose(dyn.ee_position(q), cf.ee_position(params, q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(dyn.ee_jacobian(q), cf.ee_jacobian(params, q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        dyn.inverse_dynamics(q, qd, qdd, f),
        cf.inverse_dynamics(params, q, qd, qdd, f),
        rtol=1e-12,
        atol=1e-14,
    )
    tau = cf.inverse_dynamics(params, q, qd, qdd, f)
    np.testing.assert_allclose(dyn.forward_dynamics(q, qd, tau, f), qdd, rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize(("q", "qd", "qdd", "f"), STATES[:5])
def test_mass_matrix_derivative_matches_finite_differences(dyn, params, q, qd, qdd, f):
    h = 1e-6
    fd = (dyn.mass_matrix(q + h * qd) - dyn.mass_matrix(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(dyn.mass_matrix_derivative(q, qd), fd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        cf.mass_matrix_derivative(params, q, qd), dyn.mass_matrix_derivative(q, qd), atol=1e-15
    )


def test_jacobian_matches_finite_differences_of_the_position(params):
    q = np.array([0.4, -0.7, 0.25])
    h = 1e-7
    fd = np.column_stack(
        [
            (cf.ee_position(params, q + h * e) - cf.ee_position(params, q - h * e)) / (2 * h)
            for e in np.eye(3)
        ]
    )
    np.testing.assert_allclose(cf.ee_jacobian(params, q), fd, rtol=0, atol=1e-8)


def test_tip_force_enters_as_jacobian_transpose(dyn, params):
    q, qd, qdd = np.array([0.2, 0.3, 0.1]), np.zeros(3), np.zeros(3)
    f = np.array([1.0, -2.0, 3.0])
    delta = dyn.inverse_dynamics(q, qd, qdd) - dyn.inverse_dynamics(q, qd, qdd, f)
    np.testing.assert_allclose(delta, cf.ee_jacobian(params, q).T @ f, rtol=1e-13)


def test_static_reaction_at_joint_2_carries_the_weight_beyond_it(dyn, params):
    # At rest, link 1 holds links 2, 3+4 and the payload up against gravity: the force,
    # expressed in link 2's frame, turns into their weight along +z once rotated to the world.
    q = np.array([0.7, 0.4, 0.2])
    wrenches = dyn.joint_wrenches(q, np.zeros(3), np.zeros(3))
    pin.forwardKinematics(dyn.model, dyn.data, q)  # RNEA's LOCAL pass does not update oMi
    R_world_link2 = dyn.data.oMi[2].rotation
    weight = (params.m2 + params.m3 + params.M) * params.g
    np.testing.assert_allclose(
        R_world_link2 @ wrenches["theta2"].force, [0.0, 0.0, weight], rtol=1e-14, atol=1e-13
    )
    total = (params.m1 + params.m2 + params.m3 + params.M) * params.g
    np.testing.assert_allclose(wrenches["theta1"].force, [0.0, 0.0, total], rtol=1e-14, atol=1e-13)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda d: d.mass_matrix([0.0, 0.0]), "expected q of shape (3,), got (2,)"),
        (lambda d: d.gravity(np.zeros((3, 1))), "expected q of shape (3,), got (3, 1)"),
        (lambda d: d.coriolis_matrix(np.zeros(3), [1.0]), "expected qd of shape (3,), got (1,)"),
        (
            lambda d: d.inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 2.0]),
            "expected f_world_ee of shape (3,), got (2,)",
        ),
        (
            lambda d: d.forward_dynamics(np.zeros(3), np.zeros(3), np.zeros(4)),
            "expected tau of shape (3,), got (4,)",
        ),
        (lambda d: d.ee_position("abc"), "expected q of shape (3,), got a non-numeric str"),
    ],
)
def test_shapes_are_checked_with_the_shape_in_the_message(dyn, call, message):
    with pytest.raises(ShapeError) as info:
        call(dyn)
    assert str(info.value) == message


def test_nan_is_refused_not_propagated(dyn):
    with pytest.raises(
        NonFiniteError, match=r"^expected finite values in tau, got \[ 0. nan  0.\]$"
    ):
        dyn.forward_dynamics(np.zeros(3), np.zeros(3), [0.0, np.nan, 0.0])


@pytest.mark.parametrize(
    ("call", "what"),
    [
        (lambda d: d.mass_matrix([0.0, 0.0, 1e200]), "H(q)"),
        (lambda d: d.coriolis_matrix([0.0, 0.0, 1e200], [1.0, 1.0, 1.0]), "C(q, q̇)"),
        (lambda d: d.inverse_dynamics([0.0, 0.0, 1e200], np.ones(3), np.zeros(3)), "τ"),
        (lambda d: d.forward_dynamics(np.zeros(3), [1e300, 0.0, 0.0], np.zeros(3)), "q̈"),
    ],
)
def test_huge_finite_inputs_that_overflow_are_refused_not_returned_as_nan(dyn, call, what):
    with pytest.raises(NonFiniteError, match=rf"^expected finite values in {re.escape(what)} "):
        call(dyn)
