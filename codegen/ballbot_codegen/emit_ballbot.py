"""Builds `crates/ballbot-core/src/generated/ballbot.rs` from the derivation."""

from __future__ import annotations

import sympy as sp

from .canonical import Generators, TrigPoly
from .models import ballbot as model
from .rust import Argument, Function, Output, ParameterCache

GENS = Generators(angles=model.Q[2:], linear=model.U + model.TAU, param_angles=(model.theta_c,))


def _arguments():
    (s_x, c_x, s_y, c_y, s_z, c_z) = GENS.sc
    q = Argument("q", "[T; 5]", [
        (s_x, 2, "sin"), (c_x, 2, "cos"), (s_y, 3, "sin"), (c_y, 3, "cos"), (s_z, 4, "sin"), (c_z, 4, "cos"),
    ])
    qd = Argument("q_dot", "[T; 5]", [(u, i, "value") for i, u in enumerate(model.U)])
    tau = Argument("tau", "[T; 4]", [(t, i, "value") for i, t in enumerate(model.TAU)])
    return q, qd, tau


def _check_no_translation(expr):
    """The dynamics do not depend on where the ball is: x, y never appear."""
    bad = sp.sympify(expr).free_symbols & {model.Q[0], model.Q[1]}
    if bad:
        raise AssertionError(f"position appears in the dynamics: {bad}")


def functions(eq: model.Equations):
    """The generated functions, in file order; the cache comes first."""
    for e in list(eq.mass_matrix) + list(eq.forcing) + [eq.kinetic_energy, eq.potential_energy]:
        _check_no_translation(e)
    polys = lambda exprs: [TrigPoly.from_expr(GENS, e) for e in exprs]  # noqa: E731
    M = polys(eq.mass_matrix)
    F = polys(eq.forcing)
    B = polys(eq.input_matrix)
    energy = polys([eq.kinetic_energy, eq.potential_energy])
    speeds = polys(eq.wheel_speeds)
    w_ball = polys(eq.ball_angular_velocity)
    com_jac = polys(eq.body_com_jacobian)
    dM = [p.diff(a) for a in model.Q[2:] for p in M]
    dF_dq = [F[i].diff(a) for i in range(5) for a in model.Q[2:]]
    dF_du = [F[i].diff(u) for i in range(5) for u in model.U]

    cache = ParameterCache(model.PARAMS, GENS.param_angles)
    ex = lambda ps: [cache.expr(p) for p in ps]  # noqa: E731
    zeros2 = [sp.Integer(0), sp.Integer(0)]
    # dF/dq has no x, y columns (translation invariance): insert zeros.
    dF_dq_full = []
    for i in range(5):
        dF_dq_full += zeros2 + ex(dF_dq[3 * i:3 * i + 3])
    dM_full = [sp.Integer(0)] * 50 + ex(dM)
    q, qd, tau = _arguments()
    fs = [
        Function(
            "mass_matrix_and_forcing",
            "Mass matrix `M(q)` (SI units of each row's equation) and forcing\n"
            "`F(q, q_dot, tau)` of `M q_ddot = F`.",
            [q, qd, tau],
            [Output("`M`, symmetric positive definite", (5, 5), ex(M)),
             Output("`F`: gravity, motor torques and velocity-product terms", (5,), ex(F))],
        ),
        Function(
            "mass_matrix_jacobian",
            "`dM/dq`: entry `[k][i][j]` is `d M[i][j] / d q[k]`.",
            [q], [Output("dM/dq", (5, 5, 5), dM_full)],
        ),
        Function(
            "forcing_jacobian",
            "Jacobians of the forcing `F(q, q_dot, tau)` by `q` and by `q_dot`.",
            [q, qd, tau],
            [Output("`dF/dq`, entry `[i][j]` = `d F[i] / d q[j]`", (5, 5), dF_dq_full),
             Output("`dF/dq_dot`, entry `[i][j]` = `d F[i] / d q_dot[j]`", (5, 5), ex(dF_du))],
        ),
        Function(
            "input_matrix",
            "`B(q) = dF/dtau` (5 x 4): the generalised force of unit wheel torques.",
            [q], [Output("B", (5, 4), ex(B))],
        ),
        Function(
            "energy",
            "Kinetic energy `T` and potential energy `V` (J), `V = 0` with the\n"
            "body's centre of mass and the wheel centres at the ball centre's height.",
            [q, qd],
            [Output("`T` (J)", (), ex(energy[:1])), Output("`V` (J)", (), ex(energy[1:]))],
        ),
        Function(
            "wheel_speeds",
            "Wheel spin rates `theta_i_dot` relative to the body (rad/s).",
            [q, qd], [Output("theta_dot", (4,), ex(speeds))],
        ),
        Function(
            "body_com_jacobian",
            "`J(q)` with `v_com = J q_dot`: the world velocity of the body's centre of\n"
            "mass. A force `f` (N) there has the generalised force `J^T f`.",
            [q], [Output("J (3 x 5)", (3, 5), ex(com_jac))],
        ),
        Function(
            "ball_angular_velocity",
            "Angular velocity of the ball in the world frame (rad/s).",
            [qd], [Output("w_b", (3,), ex(w_ball))],
        ),
    ]
    trig = {}
    for s, c in zip(GENS.param_sc[0::2], GENS.param_sc[1::2]):
        i = GENS.param_sc.index(s) // 2
        trig[(s, "sin")] = GENS.param_angles[i]
        trig[(c, "cos")] = GENS.param_angles[i]
    cache_fn = cache.function("BallbotParams::to_array", trig)
    names = cache.names()
    for f in fs:
        f.args = [Argument("k", "[T; CACHE_LEN]", [(s, i, "value") for i, s in enumerate(cache.symbols)])] + f.args
        f.extra_names = names
    return cache_fn, len(cache.symbols), fs


HEADER = """\
//! Equations of motion of the physical four-omniwheel ballbot.
//!
//! GENERATED by `codegen/` (Kane's method, `ballbot_codegen/models/ballbot.py`);
//! do not edit. Regenerate with `scripts/codegen`, check with
//! `scripts/codegen --check`.
//!
//! Coordinates `q = (x, y, psi_x, psi_y, psi_z)` (m, m, rad, rad, rad),
//! speeds `q_dot`, wheel torques `tau` (N m). Every function takes the
//! parameter cache `k` from [`cache`].
"""


def render() -> str:
    cache_fn, n_cache, fs = functions(model.derive())
    parts = [
        HEADER,
        "use crate::real::Real;\n",
        f"/// Number of parameters, in the order of `BallbotParams::to_array`.\npub const PARAM_LEN: usize = {len(model.PARAMS)};\n",
        f"/// Length of the parameter cache.\npub const CACHE_LEN: usize = {n_cache};\n",
        cache_fn.render(),
    ]
    parts += [f.render() for f in fs]
    return "\n".join(parts)
