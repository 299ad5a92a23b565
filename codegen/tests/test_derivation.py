"""Symbolic properties of the derived ballbot equations."""

import pytest
import sympy as sp

from ballbot_codegen import emit_ballbot
from ballbot_codegen.canonical import Generators, TrigPoly
from ballbot_codegen.models import ballbot as model


@pytest.fixture(scope="module")
def eq():
    return model.derive()


GENS = emit_ballbot.GENS


def canonical(expr):
    return TrigPoly.from_expr(GENS, expr).terms


def test_mass_matrix_is_symmetric(eq):
    M = eq.mass_matrix
    for i in range(M.rows):
        for j in range(i + 1, M.rows):
            assert canonical(M[i, j] - M[j, i]) == {}


def test_kinetic_energy_is_half_the_mass_matrix_form(eq):
    u = sp.Matrix(model.U)
    assert canonical(eq.kinetic_energy - (u.T * eq.mass_matrix * u)[0] / 2) == {}


def test_forcing_is_affine_in_the_torques(eq):
    tau = sp.Matrix(model.TAU)
    F0 = eq.forcing.subs({t: 0 for t in model.TAU})
    for i in range(len(model.U)):
        assert canonical(eq.forcing[i] - F0[i] - (eq.input_matrix.row(i) * tau)[0]) == {}


def test_no_position_dependence(eq):
    for e in list(eq.mass_matrix) + list(eq.forcing):
        assert not e.free_symbols & {model.Q[0], model.Q[1]}


def test_canonical_form_reduces_pythagoras():
    a = sp.Symbol("a", real=True)
    g = Generators(angles=(a,), linear=(), param_angles=())
    assert TrigPoly.from_expr(g, sp.sin(a) ** 2 + sp.cos(a) ** 2 - 1).terms == {}


def test_canonical_derivative_matches_sympy():
    a, b, v = sp.symbols("a b v", real=True)
    g = Generators(angles=(a, b), linear=(v,), param_angles=())
    e = sp.sin(a) ** 3 * sp.cos(b) * v**2 + sp.cos(a) * sp.sin(b) ** 2 * v
    for var in (a, b, v):
        d = TrigPoly.from_expr(g, e).diff(var).to_expr()
        assert sp.simplify(d - sp.diff(e, var)) == 0


def test_classic_mistake_differs_from_kane(eq):
    """Lagrange's equations on the constrained T give other equations: the
    derivation must not be equivalent to them (the wheels' and ball's
    momenta terms differ at moving states)."""
    q, u = model.Q, model.U
    params = {model.r_b: 0.25, model.m_b: 1.5, model.k_b: 2 / 3, model.m_r: 10, model.l: 0.75,
              model.I_rx: 0.26, model.I_ry: 0.26, model.I_rz: 0.11, model.r_w: 0.035, model.m_w: 0.06,
              model.J_ws: 2.1e-4, model.J_wt: 2.3e-5, model.theta_c: 0.678, model.g: 9.81}
    # The parameters are constants of every derivative below: put their
    # numbers in first, which keeps the expressions small (the symbolic
    # Lagrange equations took two minutes to differentiate).
    T = eq.kinetic_energy.xreplace(params)
    V = eq.potential_energy.xreplace(params)
    n = len(u)
    qdd = sp.symbols(f"qdd0:{n}", real=True)
    lagrange = []
    for j in range(n):
        dT_du = sp.diff(T, u[j])
        ddt = sum(sp.diff(dT_du, qi) * ui for qi, ui in zip(q, u)) + sum(
            sp.diff(dT_du, ui) * a for ui, a in zip(u, qdd))
        lagrange.append(ddt - sp.diff(T, q[j]) + sp.diff(V, q[j]))
    # Kane: M qdd - F; Lagrange (with the same motor forces): lagrange - B tau.
    kane = eq.mass_matrix * sp.Matrix(qdd) - eq.forcing
    subs = {s: 0.3 * (i + 1) for i, s in enumerate(model.U)}
    subs.update({s: 0.1 * (i + 1) for i, s in enumerate(model.Q)})
    subs.update({s: 0.0 for s in model.TAU + qdd})
    subs.update(params)
    # xreplace with Floats evaluates as it rebuilds (subs took a minute).
    point = {s: sp.Float(v) for s, v in subs.items()}
    kane_at = [float(k.xreplace(point)) for k in kane]
    lagrange_at = [float(g.xreplace(point)) for g in lagrange]
    diff = max(abs(k - g) for k, g in zip(kane_at, lagrange_at))
    scale = max(abs(k) for k in kane_at)
    assert diff > 1e-6 * scale
