"""Builds `crates/ballbot-core/src/generated/cart.rs` from the cart's derivation."""

from __future__ import annotations

import sympy as sp

from .canonical import TrigPoly
from .ldl import Ldl, factor_functions, nonzero_pattern
from .models import cart as model
from .rust import Argument, Function, Output, ParameterCache

GENS = model.GENS

#: The contact models: prefix of their generated functions, doc label, derivation.
CONTACT_MODELS = (("free", "Free", model.free_affine), ("no_slip", "No-slip", model.no_slip_affine))


def _arguments():
    s_a, c_a = GENS.sc
    q = Argument("q", "[T; 3]", [(s_a, 0, "sin"), (c_a, 0, "cos")])
    qd = Argument("q_dot", "[T; 3]", [(u, i, "value") for i, u in enumerate(model.U)])
    tau = Argument("tau", "[T; 2]", [(t, i, "value") for i, t in enumerate(model.TAU)])
    return q, qd, tau


def _check_no_translation(expr):
    """The dynamics do not depend on where the cart is: x, y never appear."""
    bad = sp.sympify(expr).free_symbols & set(model.Q[1:])
    if bad:
        raise AssertionError(f"position appears in the cart's equations: {bad}")


def _polys(exprs):
    out = []
    for e in exprs:
        _check_no_translation(e)
        out.append(TrigPoly.from_expr(GENS, e))
    return out


def _jacobians(q_ddot):
    """`d q_ddot / d q` (x, y columns zero) and `d q_ddot / d q_dot`, flat row-major."""
    alpha = model.Q[0]
    zero = TrigPoly(GENS, {})
    by_q, by_qd = [], []
    for p in q_ddot:
        by_q += [p.diff(alpha), zero, zero]
        by_qd += [p.diff(u) for u in model.U]
    return by_q, by_qd


def functions(eq: model.Equations):
    """The generated functions, in file order, the cache first; and the cache length."""
    cache = ParameterCache(model.PARAMS, ())
    ex = lambda ps: [cache.expr(p) for p in ps]  # noqa: E731
    q, qd, tau = _arguments()
    mass = ex(_polys(eq.mass_matrix))
    fs = [
        Function(
            "mass_matrix",
            "Mass matrix `M(q)` of Lagrange's equations `M q_ddot + C q_dot = E tau + Q_f`\n"
            "(rows: yaw torque N m, forces N).",
            [q], [Output("M", (3, 3), mass)],
        ),
        Function(
            "velocity_terms",
            "Velocity-product terms `C(q, q_dot) q_dot` (N m, N, N).",
            [q, qd], [Output("C q_dot", (3,), ex(_polys(eq.velocity_terms)))],
        ),
        Function(
            "input_matrix",
            "`E(q)` (3 x 2): the generalised force `E tau` of the wheel torques.",
            [q], [Output("E", (3, 2), ex(_polys(eq.input_matrix)))],
        ),
        Function(
            "friction_force",
            "Generalised viscous friction force `Q_f(q, q_dot)` of the wheels and the yaw.",
            [q, qd], [Output("Q_f", (3,), ex(_polys(eq.friction_force)))],
        ),
        Function(
            "no_slip_constraint",
            "The no-slip constraint: the lateral speed of the axle centre is\n"
            "`A(q) q_dot` (m/s), held at zero by `A q_ddot = beta(q, q_dot)`.",
            [q, qd],
            [Output("`A` (1 x 3, as a row)", (3,), ex(_polys(eq.constraint))),
             Output("`beta` (m/s^2)", (), ex(_polys([eq.constraint_bias])))],
        ),
        Function(
            "kinetic_energy",
            "Kinetic energy `T` (J); the cart has no potential energy.",
            [q, qd], [Output("T", (), ex(_polys([eq.kinetic_energy])))],
        ),
        Function(
            "wheel_speeds",
            "Rolling rates of wheels 1 (right) and 2 (left): forward speed of each\n"
            "contact point over `r` (rad/s), positive driving forward; `E(q)^T q_dot`.",
            [q, qd], [Output("omega", (2,), ex(_polys(eq.wheel_speeds)))],
        ),
    ]
    for name, label, affine in CONTACT_MODELS:
        aff = affine(eq)
        drift = _polys(aff.drift)
        gain = _polys(aff.input_gain)
        by_q, by_qd = _jacobians(_polys(aff.accelerations))
        fs += [
            Function(
                f"{name}_drift",
                f"{label} model: the accelerations at zero torque, `q_ddot` of\n"
                "`f(X) = (q_dot, drift)` (rad/s^2, m/s^2, m/s^2).",
                [q, qd], [Output("drift", (3,), ex(drift))],
            ),
            Function(
                f"{name}_input_gain",
                f"{label} model: `d q_ddot / d tau` (3 x 2), the lower half of `g(X)`.",
                [q], [Output("input gain", (3, 2), ex(gain))],
            ),
            Function(
                f"{name}_jacobians",
                f"{label} model: exact Jacobians of `q_ddot(q, q_dot, tau)`.",
                [q, qd, tau],
                [Output("`d q_ddot / d q`, entry `[i][j]` = `d q_ddot[i] / d q[j]`", (3, 3), ex(by_q)),
                 Output("`d q_ddot / d q_dot`, entry `[i][j]` = `d q_ddot[i] / d q_dot[j]`", (3, 3),
                        ex(by_qd))],
            ),
        ]
    fs += factor_functions(Ldl(len(model.Q), nonzero_pattern(mass, len(model.Q))), "mass_matrix")
    cache_fn = cache.function("CartParams::to_array", {})
    names = cache.names()
    k = Argument("k", "[T; CACHE_LEN]", [(s, i, "value") for i, s in enumerate(cache.symbols)])
    for f in fs:
        used = set().union(*(sp.sympify(e).free_symbols for o in f.outputs for e in o.exprs))
        if used & set(cache.symbols):
            f.args = [k] + f.args
        f.extra_names = names
    return cache_fn, len(cache.symbols), fs


HEADER = """\
//! Equations of motion of the two-wheeled cart, free and no-slip.
//!
//! GENERATED by `codegen/` (Lagrange's equations, `ballbot_codegen/models/cart.py`);
//! do not edit. Regenerate with `scripts/codegen`, check with
//! `scripts/codegen --check`.
//!
//! Coordinates `q = (alpha, x, y)` (rad, m, m): heading and axle centre;
//! speeds `q_dot`; wheel torques `tau` (N m), wheel 1 on the right. The
//! functions that depend on the parameters take the cache `k` from [`cache`].
"""


def render() -> str:
    cache_fn, n_cache, fs = functions(model.derive())
    parts = [
        HEADER,
        "use crate::real::Real;\n",
        f"/// Number of parameters, in the order of `CartParams::to_array`.\npub const PARAM_LEN: usize = {len(model.PARAMS)};\n",
        f"/// Length of the parameter cache.\npub const CACHE_LEN: usize = {n_cache};\n",
        cache_fn.render(),
    ]
    parts += [f.render() for f in fs]
    return "\n".join(parts)
