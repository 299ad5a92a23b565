"""The cart's derivation: the closed forms of docs/cart-model.md, an independent Newton-Euler
formulation, the no-slip constraint, and where the seed document's algebra
slips."""

import random

import numpy as np
import pytest
import sympy as sp

from ballbot_codegen import emit_cart
from ballbot_codegen.canonical import Generators, TrigPoly
from ballbot_codegen.models import cart as model

m, I, c_x, c_y, l, r, b_w, b_a = model.PARAMS
alpha = model.Q[0]
a_dot, x_dot, y_dot = model.U
tau_1, tau_2 = model.TAU
s, c = sp.sin(alpha), sp.cos(alpha)


@pytest.fixture(scope="module")
def eq():
    return model.derive()


@pytest.fixture(scope="module")
def free(eq):
    return model.free_affine(eq)


@pytest.fixture(scope="module")
def no_slip(eq):
    return model.no_slip_affine(eq)


#: Forward speed and the rates of the no-slip model's independent speeds.
v, w_dot, v_dot = sp.symbols("v w_dot v_dot", real=True)
GENS = Generators(angles=(alpha,), linear=model.U + model.TAU + (v, w_dot, v_dot), param_angles=())


def canonical(expr):
    """The unique trig-polynomial form: {} exactly when expr is identically 0."""
    return TrigPoly.from_expr(GENS, expr).terms


def assert_same(a, b):
    a, b = sp.Matrix(a), sp.Matrix(b)
    assert a.shape == b.shape
    for i, (x, y) in enumerate(zip(a, b)):
        assert canonical(x - y) == {}, f"entry {i}: {x} != {y}"


#: The closed forms of docs/cart-model.md ("Lagrange's equations"), typed in.
SPEC_M = sp.Matrix([
    [I + m * (c_x**2 + c_y**2), -m * (c_x * s + c_y * c), m * (c_x * c - c_y * s)],
    [-m * (c_x * s + c_y * c), m, 0],
    [m * (c_x * c - c_y * s), 0, m],
])
SPEC_C_QDOT = sp.Matrix([0, -m * a_dot**2 * (c_x * c - c_y * s), -m * a_dot**2 * (c_x * s + c_y * c)])
SPEC_E = sp.Matrix([[l, -l], [c, c], [s, s]]) / r


def test_mass_matrix_is_the_spec_closed_form(eq):
    assert_same(eq.mass_matrix, SPEC_M)


def test_mass_matrix_is_symmetric_positive_definite(eq):
    M = eq.mass_matrix
    assert_same(M, M.T)
    # Sylvester: the leading minors are positive for m, I > 0.
    assert_same([M[0, 0]], [I + m * (c_x**2 + c_y**2)])
    assert_same([M[:2, :2].det()], [m * I + m**2 * (c_x * c - c_y * s) ** 2])
    assert_same([M.det()], [m**2 * I])


def test_velocity_terms_are_the_spec_closed_form(eq):
    assert_same(eq.velocity_terms, SPEC_C_QDOT)


def test_input_matrix_is_the_spec_closed_form_and_conjugate_to_the_wheel_speeds(eq):
    assert_same(eq.input_matrix, SPEC_E)
    # Wheel power tau . omega = (E tau) . q_dot: E = (d omega / d q_dot)^T.
    assert_same(eq.input_matrix, eq.wheel_speeds.jacobian(model.U).T)


def test_kinetic_energy_is_half_the_mass_matrix_form(eq):
    u = sp.Matrix(model.U)
    assert_same([eq.kinetic_energy], [(u.T * eq.mass_matrix * u)[0] / 2])


def test_friction_is_viscous_in_the_wheel_speeds_and_yaw(eq):
    w = eq.wheel_speeds
    power = (sp.Matrix(model.U).T * eq.friction_force)[0]
    assert_same([power], [-b_w * (w[0] ** 2 + w[1] ** 2) - b_a * a_dot**2])


def test_free_affine_form_solves_lagranges_equations(eq, free):
    assert_same(eq.mass_matrix * free.accelerations, eq.forcing)


def test_no_slip_affine_form_meets_the_constraint_with_an_ideal_force(eq, no_slip):
    qdd = no_slip.accelerations
    # A q_ddot = beta: the lateral speed of the axle centre does not change.
    assert_same(eq.constraint * qdd, [eq.constraint_bias])
    # M q_ddot - F is along A^T: the constraint force does no virtual work
    # on the motions the constraint allows.
    assert_same(model.speed_basis().T * (eq.mass_matrix * qdd - eq.forcing), sp.zeros(2, 1))


def test_affine_forms_conserve_energy_without_torque_or_friction(eq, free, no_slip):
    no_loss = {b_w: 0, b_a: 0}
    T = eq.kinetic_energy
    u = sp.Matrix(model.U)
    rolling = {x_dot: v * c, y_dot: v * s}
    for aff, subs in ((free, {}), (no_slip, rolling)):
        drift = aff.drift.xreplace(no_loss)
        rate = (sp.Matrix([T]).jacobian(model.Q) * u + sp.Matrix([T]).jacobian(model.U) * drift)[0]
        assert canonical(rate.xreplace(subs)) == {}


def newton_euler(contact: str):
    """Newton's and Euler's laws for the cart as one planar rigid body, in
    world vectors and independently of the Lagrangian: m R_ddot = sum of
    forces, I alpha_ddot = moments about the centre of mass. Returns the
    linear system `(K, b)` in (alpha_ddot, x_ddot, y_ddot[, lambda])."""
    a_dd, x_dd, y_dd, lam = sp.symbols("a_dd x_dd y_dd lam", real=True)
    rot = sp.Matrix([[c, -s], [s, c]])
    J = sp.Matrix([[0, -1], [1, 0]])
    e_x, e_y = rot[:, 0], rot[:, 1]
    p_dot, p_dd = sp.Matrix([x_dot, y_dot]), sp.Matrix([x_dd, y_dd])
    com = rot * sp.Matrix([c_x, c_y])
    # R_ddot of a body point: p_ddot + alpha_ddot J rc - alpha_dot^2 rc.
    R_dd = p_dd + a_dd * J * com - a_dot**2 * com
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]  # noqa: E731
    force = sp.zeros(2, 1)
    moment = -b_a * a_dot
    for (px, py), t in zip(model.WHEEL_POINTS, model.TAU):
        arm = rot * sp.Matrix([px, py])
        v_point = p_dot + a_dot * J * arm
        omega = e_x.dot(v_point) / r
        f = (t - b_w * omega) / r * e_x
        force += f
        moment += cross(arm - com, f)
    equations = []
    if contact == "no_slip":
        force += lam * e_y
        moment += cross(-com, lam * e_y)
        # d/dt (e_y . p_dot) = 0 with e_y_dot = -alpha_dot e_x.
        equations.append(e_y.dot(p_dd) - a_dot * e_x.dot(p_dot))
    equations += list(m * R_dd - force) + [I * a_dd - moment]
    unknowns = [a_dd, x_dd, y_dd] + ([lam] if contact == "no_slip" else [])
    return sp.linear_eq_to_matrix(equations, unknowns)


@pytest.mark.parametrize("contact", ["free", "no_slip"])
def test_newton_euler_agrees(contact, free, no_slip):
    ours = (free if contact == "free" else no_slip).accelerations
    K, rhs = newton_euler(contact)
    args = list(model.PARAMS) + list(model.Q) + list(model.U) + list(model.TAU)
    f_ours = sp.lambdify(args, list(ours))
    f_k = sp.lambdify(args, K)
    f_rhs = sp.lambdify(args, rhs)
    rng = random.Random(66)
    for _ in range(40):
        lt = rng.uniform(0.05, 0.3)
        params = [rng.uniform(0.5, 10), rng.uniform(0.005, 0.5), rng.uniform(-0.2, 0.2),
                  rng.uniform(-0.9, 0.9) * lt, lt, rng.uniform(0.02, 0.1), rng.uniform(0, 0.05),
                  rng.uniform(0, 0.05)]
        state = [rng.uniform(-4, 4), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-4, 4),
                 rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-1, 1), rng.uniform(-1, 1)]
        a = np.array(f_ours(*params, *state), dtype=float)
        b = np.linalg.solve(f_k(*params, *state), f_rhs(*params, *state)).ravel()[:3]
        assert np.max(np.abs(a - b)) < 1e-12 * max(1.0, np.max(np.abs(b)))


def test_no_slip_reduces_to_the_textbook_differential_drive(no_slip):
    """With the centre of mass on the centre line (c_y = 0) and no friction:
    m (v_dot - c_x w^2) = (tau_1 + tau_2) / r and
    (I + m c_x^2) w_dot + m c_x v w = l (tau_1 - tau_2) / r."""
    subs = {c_y: 0, b_w: 0, b_a: 0, x_dot: v * c, y_dot: v * s}
    qdd = no_slip.accelerations.xreplace(subs)
    w_dot = qdd[0]
    # v = e_x . p_dot, so v_dot = e_x . p_ddot + alpha_dot e_y . p_dot (= 0 here).
    v_dot = c * qdd[1] + s * qdd[2]
    assert canonical(m * (v_dot - c_x * a_dot**2) - (tau_1 + tau_2) / r) == {}
    assert canonical((I + m * c_x**2) * w_dot + m * c_x * v * a_dot - l * (tau_1 - tau_2) / r) == {}


def test_substituting_the_constraint_into_the_lagrangian_loses_a_term(eq, no_slip):
    """The classic mistake: q_dot = S (w, v) put into T, then Lagrange's
    equations in (w, v) as if they were coordinate rates. The reduced mass
    matrix is constant, so that gives (S^T M S) u_dot = S^T F, without the
    m c_x w v term of the yaw equation."""
    S = model.speed_basis()
    u_ind = sp.Matrix([a_dot, v])
    subs = dict(zip(model.U, S * u_ind))
    T_star = TrigPoly.from_expr(GENS, eq.kinetic_energy.xreplace(subs)).to_expr()
    assert alpha not in T_star.free_symbols  # the naive Lagrangian has no dT/dq terms
    naive = sp.Matrix([T_star]).jacobian(u_ind).jacobian(u_ind) * sp.Matrix([w_dot, v_dot]) - S.T * eq.forcing
    # The right equations, along the allowed motions: S^T (M q_ddot - F) = 0
    # with q_ddot = S u_dot + S_dot u.
    qdd = S * sp.Matrix([w_dot, v_dot]) + S.diff(alpha) * a_dot * u_ind
    right = S.T * (eq.mass_matrix * qdd - eq.forcing)
    assert_same((right - naive).xreplace(subs), [m * c_x * a_dot * v, 0])
    # ... and the emitted no-slip model solves the right equations.
    emitted = S.T * (eq.mass_matrix * no_slip.accelerations - eq.forcing)
    assert_same(emitted.xreplace(subs), sp.zeros(2, 1))


#: The seed document's final matrices (its M and C of M q_ddot + C q_dot = tau).
SEED_M = sp.Matrix([
    [m * (c_x**2 + c_y**2) - I, -m * (c_y * c - c_x * s), m * (c_x * c - c_y * s)],
    [-m * (c_y * c + c_x * s), m, 0],
    [m * (c_x * c - c_y * s), 0, m],
])
SEED_C = sp.Matrix([
    [0, c_x * c * (a_dot + 1) + c_y * s * (a_dot - 1), (c_y * c + c_x * s) * (a_dot + 1)],
    [-a_dot * (c_x * c - c_y * s), 0, 0],
    [-a_dot * (c_y * c + c_x * s), 0, 0],
]) * m


def test_seed_slips_where_the_docs_say(eq):
    M = eq.mass_matrix
    differs = {(i, j) for i in range(3) for j in range(3) if canonical(SEED_M[i, j] - M[i, j])}
    # M[0][0]: the sign of I; M[0][1]: a sign slip that also makes the seed's M asymmetric.
    assert differs == {(0, 0), (0, 1)}
    assert canonical(SEED_M[0, 0] - M[0, 0]) == canonical(-2 * I)
    assert canonical(SEED_M[0, 1] - SEED_M[1, 0]) != {}
    # The seed's C q_dot: its force rows are right, its yaw row carries the
    # (alpha_dot + 1) factors and should be zero.
    seed_c_qdot = SEED_C * sp.Matrix(model.U)
    assert_same(seed_c_qdot[1:, :], eq.velocity_terms[1:, :])
    assert canonical(eq.velocity_terms[0]) == {}
    assert canonical(seed_c_qdot[0]) != {}


def test_seed_sign_of_the_drift_creates_energy(eq, free):
    """f(X) = (q_dot, +M^-1 C q_dot), as the seed writes it, does not conserve
    energy; -M^-1 C q_dot does."""
    no_loss = {b_w: 0, b_a: 0}
    u = sp.Matrix(model.U)
    T = sp.Matrix([eq.kinetic_energy])
    minv = eq.mass_matrix.adjugate() / (m**2 * I)
    for sign, conserves in ((-1, True), (1, False)):
        drift = sign * minv * eq.velocity_terms
        rate = (T.jacobian(model.Q) * u + T.jacobian(model.U) * drift)[0]
        assert (canonical(rate) == {}) == conserves
    assert_same(free.drift.xreplace(no_loss), -minv * eq.velocity_terms)


def test_emitted_file_is_translation_invariant_and_deterministic():
    first = emit_cart.render()
    assert first == emit_cart.render()
    for name in ("mass_matrix", "free_drift", "no_slip_drift", "free_jacobians", "no_slip_jacobians"):
        assert f"pub fn {name}<T: Real>" in first
    # x and y never enter the dynamics.
    assert "q[1]" not in first and "q[2]" not in first
