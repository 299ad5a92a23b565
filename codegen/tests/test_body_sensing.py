"""The body's gyro and accelerometer readings (`model.body_sensing`, emitted
as `body_angular_velocity` and `specific_force`) against an independent
numeric computation.

The reference builds R = Rx(psi_x) Ry(psi_y) Rz(psi_z) numerically (the
convention of docs/model.md, "Frames and coordinates"), takes its time
derivatives along the motion exactly (the product rule on the three factors,
and a complex step of that for the second derivative), and gets q_ddot from
the Newton-Euler reference (newton_euler.py), which shares nothing with the
Kane derivation. Two routes to the point's acceleration: the second time
derivative of its world position p = C + R r, and the rigid-body formula
a_C + alpha x (R r) + omega x (omega x R r) with omega = vee(Rdot R^T).
"""

import numpy as np
import pytest
import sympy as sp

import newton_euler as ne
from ballbot_codegen import emit_ballbot
from ballbot_codegen.models import ballbot as model

H = 1e-30  # complex-step size
E_Z = np.array([0.0, 0.0, 1.0])
#: The generators' skew matrices: d/da Rx(a) = Rx(a) S_X, and so on.
S_X, S_Y, S_Z = (np.array(m, dtype=float) for m in (
    [[0, 0, 0], [0, 0, -1], [0, 1, 0]], [[0, 0, 1], [0, 0, 0], [-1, 0, 0]], [[0, -1, 0], [1, 0, 0], [0, 0, 0]]))

OTHER = dict(ne.default_params(), k_b=0.4, I_rx=0.31, I_ry=0.22, I_rz=0.09, m_w=0.4, J_ws=3e-3, J_wt=1e-3,
             theta_c=np.radians(45.0), l=0.6, g=3.71)
CASES = {
    "default": ne.default_params(),
    "other": OTHER,
    "three irregular wheels": dict(OTHER, beta=np.radians([80.0, 200.0, 325.0]), g=9.80665),
}


def rot(a, s):
    """exp(a S) for a unit axis generator S (works on complex a)."""
    return np.eye(3) + np.sin(a) * s + (1 - np.cos(a)) * (s @ s)


def rotation(psi):
    return rot(psi[0], S_X) @ rot(psi[1], S_Y) @ rot(psi[2], S_Z)


def rotation_rate(psi, psi_dot):
    """dR/dt by the product rule on R = A B C, d/dt A = A S_X psi_x_dot, ..."""
    a, b, c = rot(psi[0], S_X), rot(psi[1], S_Y), rot(psi[2], S_Z)
    return (a @ S_X @ b @ c * psi_dot[0] + a @ b @ S_Y @ c * psi_dot[1] + a @ b @ c @ S_Z * psi_dot[2])


def rotation_acceleration(psi, psi_dot, psi_ddot):
    """d^2R/dt^2: the complex step of `rotation_rate` along (psi_dot, psi_ddot)."""
    return rotation_rate(psi + 1j * H * psi_dot, psi_dot + 1j * H * psi_ddot).imag / H


def vee(s):
    return np.array([s[2, 1], s[0, 2], s[1, 0]])


def reference(p, q, q_dot, q_ddot, r):
    """(omega in B, specific force in B by p'' and by the rigid-body formula)."""
    psi, psi_dot, psi_ddot = q[2:], q_dot[2:], q_ddot[2:]
    R, R_dot = rotation(psi), rotation_rate(psi, psi_dot)
    R_ddot = rotation_acceleration(psi, psi_dot, psi_ddot)
    omega_b = vee(R.T @ R_dot)
    a_c = np.array([q_ddot[0], q_ddot[1], 0.0])
    gravity = np.array([0.0, 0.0, -p["g"]])
    by_position = R.T @ (a_c + R_ddot @ r - gravity)
    omega = lambda s, s_dot: vee(rotation_rate(s, s_dot) @ rotation(s).T)  # noqa: E731  (W)
    w = omega(psi, psi_dot)
    alpha = omega(psi + 1j * H * psi_dot, psi_dot + 1j * H * psi_ddot).imag / H
    rr = R @ r
    by_formula = R.T @ (a_c + np.cross(alpha, rr) + np.cross(w, np.cross(w, rr)) - gravity)
    return omega_b, by_position, by_formula


def random_states(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi, 1)])
        yield q, rng.uniform(-2, 2, 5), rng.uniform(-1, 1, 3), rng.uniform(-1.5, 1.5, 3)


@pytest.fixture(scope="module")
def derived():
    """The raw SymPy expressions and the canonical polynomials that are emitted,
    each as a numeric function of (g, q, q_dot[, q_ddot, r])."""
    sensing = model.body_sensing()
    polys_w, polys_f = emit_ballbot.sensing_polynomials()
    args_w = [model.g, *model.Q, *model.U]
    args_f = args_w + [*model.U_DOT, *model.BODY_POINT]
    lam = lambda args, exprs: sp.lambdify(args, sp.Matrix(exprs), modules="numpy")  # noqa: E731
    return {
        "raw": (lam(args_w, sensing.angular_velocity), lam(args_f, sensing.specific_force)),
        "emitted": (lam(args_w, [p.to_expr() for p in polys_w]), lam(args_f, [p.to_expr() for p in polys_f])),
    }


def rel(a, b):
    return np.max(np.abs(np.asarray(a, dtype=float).ravel() - b)) / np.max(np.abs(b))


def test_reference_rates_are_the_derivatives_of_the_rotation():
    """The test's own R is Newton-Euler's, its R_dot the complex step of R,
    and R^T R_dot is skew."""
    for q, q_dot, _, _ in random_states(3, 10):
        assert np.max(np.abs(rotation(q[2:]) - ne.rotation(q[2:]))) <= 1e-15
        R_dot = rotation_rate(q[2:], q_dot[2:])
        step = rotation(q[2:] + 1j * H * q_dot[2:]).imag / H
        assert np.max(np.abs(R_dot - step)) <= 1e-14 * np.max(np.abs(step))
        s = rotation(q[2:]).T @ R_dot
        assert np.max(np.abs(s + s.T)) <= 1e-14 * np.max(np.abs(s))


@pytest.mark.parametrize("form", ["raw", "emitted"])
@pytest.mark.parametrize("name", CASES)
def test_body_sensing_matches_independent_kinematics(derived, form, name):
    """omega_B and the specific force at random moving states, q_ddot from
    Newton-Euler, random body points: 1e-9 relative (measured: 3e-16 for
    omega, 2e-15 for the force)."""
    f_w, f_f = derived[form]
    p = CASES[name]
    worst_w = worst_f = 0.0
    for q, q_dot, r, tau3 in random_states(11, 25):
        tau = np.resize(tau3, ne.n_wheels(p))
        q_ddot = ne.forward_dynamics(p, q, q_dot, tau)
        omega_b, by_position, by_formula = reference(p, q, q_dot, q_ddot, r)
        assert rel(by_formula, by_position) <= 1e-12
        worst_w = max(worst_w, rel(f_w(p["g"], *q, *q_dot), omega_b))
        worst_f = max(worst_f, rel(f_f(p["g"], *q, *q_dot, *q_ddot, *r), by_position))
    print(f"{name} {form}: omega {worst_w:.1e}, specific force {worst_f:.1e}")
    assert worst_w <= 1e-9 and worst_f <= 1e-9, (worst_w, worst_f)


@pytest.mark.parametrize("form", ["raw", "emitted"])
def test_reads_gravity_at_rest(derived, form):
    """At rest (zero rates and accelerations) the reading is g R^T e_z at
    every point: (0, 0, g) upright, at any heading."""
    _, f_f = derived[form]
    rng = np.random.default_rng(5)
    for upright in (True, False):
        for _ in range(10):
            q = np.concatenate([rng.uniform(-1, 1, 2), [0, 0] if upright else rng.uniform(-0.6, 0.6, 2),
                                rng.uniform(-np.pi, np.pi, 1)])
            r, g = rng.uniform(-1, 1, 3), rng.uniform(1, 20)
            f = np.asarray(f_f(g, *q, *np.zeros(5), *np.zeros(5), *r), dtype=float).ravel()
            expected = g * rotation(q[2:]).T @ E_Z
            assert np.max(np.abs(f - expected)) <= 1e-14 * g
            if upright:
                assert np.max(np.abs(f - [0, 0, g])) <= 1e-14 * g


def test_specific_force_is_linear_in_the_accelerations():
    f = model.body_sensing().specific_force
    for e in f:
        assert sp.Poly(sp.expand(e), *model.U_DOT).total_degree() == 1
