"""The report's comparison of 1a and 1b, redone exactly with sympy.

Section 1a derives the equations of motion from the bodies' kinetic and potential energies
(Lagrange); section 1b states H, C and G in closed form. Here the energies are built from the
geometry alone (positions and rotations of each body), and the closed form that the package uses
(``rrp_arm.arm.closed_form``) is evaluated on sympy symbols: every difference must simplify to zero,
for all parameter values, not only the defaults.
"""

from types import SimpleNamespace

import pytest

sp = pytest.importorskip("sympy")

from rrp_arm.arm import closed_form as cf  # noqa: E402

pytestmark = pytest.mark.slow  # sympy derivations: seconds each

t1, t2, d3 = sp.symbols("theta1 theta2 d3", real=True)
w1, w2, v3 = sp.symbols("dtheta1 dtheta2 dd3", real=True)
Q = sp.Matrix([t1, t2, d3])
QD = sp.Matrix([w1, w2, v3])
P = SimpleNamespace(
    **{name: sp.Symbol(name, positive=True) for name in ("l1", "l2", "l", "l4", "m1", "m2", "m3")},
    M=sp.Symbol("M", nonnegative=True),
    g=sp.Symbol("g", nonnegative=True),
)


def _rot_z(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _rot_about_minus_y(a):
    # Rotation by a about (0, −1, 0): the report's 1R2.
    return sp.Matrix([[sp.cos(a), 0, -sp.sin(a)], [0, 1, 0], [sp.sin(a), 0, sp.cos(a)]])


def _bodies():
    """(mass, centre of mass in the world, rotation world←body, body inertia at the centre)."""
    R1 = _rot_z(t1)
    R2 = R1 * _rot_about_minus_y(t2)
    p_joint2 = sp.Matrix([0, 0, P.l1])
    p_joint3 = p_joint2 + R2 * sp.Matrix([P.l2, 0, 0])
    z3 = R2 * sp.Matrix([0, 0, 1])  # link 3 has link 2's orientation (prismatic joint)
    rod_z = lambda m, L: sp.diag(m * L**2 / 12, m * L**2 / 12, 0)  # noqa: E731
    rod_x = lambda m, L: sp.diag(0, m * L**2 / 12, m * L**2 / 12)  # noqa: E731
    return [
        (P.m1, sp.Matrix([0, 0, P.l1 / 2]), R1, rod_z(P.m1, P.l1)),
        (P.m2, p_joint2 + R2 * sp.Matrix([P.l2 / 2, 0, 0]), R2, rod_x(P.m2, P.l2)),
        (P.m3, p_joint3 + (d3 + P.l4 - P.l / 2) * z3, R2, rod_z(P.m3, P.l)),
        (P.M, p_joint3 + (d3 + P.l4) * z3, R2, sp.zeros(3, 3)),
    ]


def _angular_velocity(R):
    """World angular velocity from Ṙ Rᵀ = [ω]×, with Ṙ = Σ ∂R/∂q_k q̇_k."""
    Rdot = sum((R.diff(q) * qd for q, qd in zip(Q, QD, strict=True)), sp.zeros(3, 3))
    W = sp.simplify(Rdot * R.T)
    return sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])


@pytest.fixture(scope="module")
def lagrangian():
    T = 0
    U = 0
    for m, c, R, I_body in _bodies():
        v = c.jacobian(Q) * QD
        omega = _angular_velocity(R)
        T += (m * v.dot(v) + omega.dot(R * I_body * R.T * omega)) / 2
        U += m * P.g * c[2]
    return sp.expand(T), sp.expand(U)


C1, S1, C2, S2 = sp.symbols("c1 s1 c2 s2", real=True)
_CIRCLE = {sp.cos(t1): C1, sp.sin(t1): S1, sp.cos(t2): C2, sp.sin(t2): S2}


def _is_zero(expr):
    """Whether expr is 0 for all angles and parameters: exactly, and without sp.simplify.

    With c = cos θ and s = sin θ, expr is a polynomial; reduced by s² = 1 − c² it has the form
    a + b s in each angle, which is 0 on the whole circle only if its coefficients are.
    """
    poly = sp.Poly(sp.expand(sp.expand_trig(sp.expand(expr)).subs(_CIRCLE)), S1, S2)
    reduced = sum(
        (
            coeff
            * S1 ** (a % 2)
            * (1 - C1**2) ** (a // 2)
            * S2 ** (b % 2)
            * (1 - C2**2) ** (b // 2)
            for (a, b), coeff in poly.terms()
        ),
        sp.Integer(0),
    )
    return sp.expand(reduced) == 0


def _symbolic(entries_fn, *args):
    c1, s1, c2, s2 = sp.cos(t1), sp.sin(t1), sp.cos(t2), sp.sin(t2)
    table = {"c1": c1, "s1": s1, "c2": c2, "s2": s2}
    return entries_fn(P, *(table.get(a, a) for a in args))


def test_H_from_kinetic_energy_equals_the_closed_form(lagrangian):
    T, _ = lagrangian
    H_lagrange = sp.hessian(T, QD)
    H_cf = sp.Matrix(_symbolic(cf.mass_matrix_entries, "c2", "s2", d3))
    for i in range(3):
        for j in range(3):
            assert _is_zero(H_lagrange[i, j] - H_cf[i, j]), f"H[{i},{j}] differs"


def test_G_from_potential_energy_equals_the_closed_form(lagrangian):
    _, U = lagrangian
    G_lagrange = sp.Matrix([U.diff(q) for q in Q])
    G_cf = sp.Matrix(_symbolic(cf.gravity_entries, "c2", "s2", d3))
    for i in range(3):
        assert _is_zero(G_lagrange[i] - G_cf[i]), f"G[{i}] differs"


def test_velocity_terms_of_lagrange_equal_christoffel_C_times_qd(lagrangian):
    # d/dt(∂T/∂q̇) − ∂T/∂q = H q̈ + (Σ_k ∂²T/∂q̇∂q_k q̇_k − ∂T/∂q): the bracket is C q̇.
    T, _ = lagrangian
    dT_dqd = sp.Matrix([T.diff(qd) for qd in QD])
    c_qd_lagrange = dT_dqd.jacobian(Q) * QD - sp.Matrix([T.diff(q) for q in Q])
    C_cf = sp.Matrix(_symbolic(cf.coriolis_matrix_entries, "c2", "s2", d3, (w1, w2, v3)))
    c_qd_cf = C_cf * QD
    for i in range(3):
        assert _is_zero(c_qd_lagrange[i] - c_qd_cf[i]), f"(C q̇)[{i}] differs"


def test_report_partials_of_H_are_the_derivatives_of_H():
    H = sp.Matrix(_symbolic(cf.mass_matrix_entries, "c2", "s2", d3))
    dH11_dq2, dH11_dq3, dH22_dq3 = _symbolic(cf.mass_matrix_partials, "c2", "s2", d3)
    assert _is_zero(H[0, 0].diff(t2) - dH11_dq2)
    assert _is_zero(H[0, 0].diff(d3) - dH11_dq3)
    assert _is_zero(H[1, 1].diff(d3) - dH22_dq3)


def test_jacobian_and_tip_position_follow_from_the_geometry():
    *_, (_, p_tip, _, _) = _bodies()
    r_cf = sp.Matrix(_symbolic(cf.ee_position_entries, "c1", "s1", "c2", "s2", d3))
    J_cf = sp.Matrix(_symbolic(cf.ee_jacobian_entries, "c1", "s1", "c2", "s2", d3))
    for i in range(3):
        assert _is_zero(p_tip[i] - r_cf[i])
        for j in range(3):
            assert _is_zero(p_tip.jacobian(Q)[i, j] - J_cf[i, j])


def test_the_comparison_catches_the_reports_typo_in_1a(lagrangian):
    # Section 1a writes link 3's rotational energy as m3 l²/24 θ̇2², dropping m3 l²/24 s2² θ̇1²;
    # the boxed H11 keeps that term. A Lagrangian built with the typo must not pass.
    T, _ = lagrangian
    _, _, R3, I3 = _bodies()[2]
    omega3 = _angular_velocity(R3)
    T_typo = T - omega3.dot(R3 * I3 * R3.T * omega3) / 2 + P.m3 * P.l**2 / 24 * w2**2
    H_typo = sp.hessian(sp.expand(T_typo), QD)
    H_cf = sp.Matrix(_symbolic(cf.mass_matrix_entries, "c2", "s2", d3))
    assert not _is_zero(H_typo[0, 0] - H_cf[0, 0])
    assert _is_zero(H_typo[0, 0] - H_cf[0, 0] + P.m3 * P.l**2 / 12 * sp.sin(t2) ** 2)
