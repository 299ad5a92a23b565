"""Builds `crates/ballbot-core/src/generated/thesis.rs` from the thesis model."""

from __future__ import annotations

import sympy as sp

from .canonical import Generators, TrigPoly
from .models import thesis as model
from .rust import Argument, Function, Output, ParameterCache

#: What the emitted functions are polynomial in: the body angles through
#: sin/cos, the pseudo-velocities and torques directly.
GENS = Generators(angles=model.PI[2:], linear=model.PI_DOT + model.TAU, param_angles=(model.alpha,))

_N_SC = len(model.GENS_IMPLICIT.sc)
_N_DDOT = len(model.PI_DDOT)


def split_implicit(f: TrigPoly) -> tuple[list[TrigPoly], TrigPoly]:
    """`f = A pi_ddot - b`: the row of A and b, over GENS."""
    rows: list[dict] = [{} for _ in range(_N_DDOT)]
    rest: dict = {}
    for mon, c in f.terms.items():
        ddot = mon[_N_SC:_N_SC + _N_DDOT]
        state = mon[:_N_SC] + mon[_N_SC + _N_DDOT:]
        if sum(ddot) == 0:
            rest[state] = -c
        elif sum(ddot) == 1:
            rows[ddot.index(1)][state] = c
        else:
            raise AssertionError("the implicit equations are not linear in pi_ddot")
    return [TrigPoly(GENS, r) for r in rows], TrigPoly(GENS, rest)


def without_ddot(p: TrigPoly) -> TrigPoly:
    """A polynomial free of pi_ddot, over GENS."""
    out = {}
    for mon, c in p.terms.items():
        if any(mon[_N_SC:_N_SC + _N_DDOT]):
            raise AssertionError("pi_ddot where none belongs")
        out[mon[:_N_SC] + mon[_N_SC + _N_DDOT:]] = c
    return TrigPoly(GENS, out)


def _arguments():
    (s_x, c_x, s_y, c_y, s_z, c_z) = GENS.sc
    q = Argument("q", "[T; 5]", [
        (model.PI[2], 2, "value"), (model.PI[3], 3, "value"),
        (s_x, 2, "sin"), (c_x, 2, "cos"), (s_y, 3, "sin"), (c_y, 3, "cos"), (s_z, 4, "sin"), (c_z, 4, "cos"),
    ])
    pi_dot = Argument("pi_dot", "[T; 5]", [(u, i, "value") for i, u in enumerate(model.PI_DOT)])
    tau = Argument("tau", "[T; 4]", [(t, i, "value") for i, t in enumerate(model.TAU)])
    return q, pi_dot, tau


def functions(eq: model.Equations):
    """The generated functions, in file order; the cache comes first."""
    rows = [split_implicit(f) for f in eq.implicit]
    A = [p for r, _ in rows for p in r]
    b = [rest for _, rest in rows]
    angles = model.PI[2:]
    dA = [p.diff(a) for a in angles for p in A]
    db_dq = [b[i].diff(a) for i in range(5) for a in angles]
    db_dv = [b[i].diff(v) for i in range(5) for v in model.PI_DOT]
    B = [b[i].diff(t) for i in range(5) for t in model.TAU]
    kinetic = without_ddot(eq.kinetic_energy)
    speeds = [without_ddot(p) for p in eq.wheel_speeds]

    cache = ParameterCache(model.PARAMS, GENS.param_angles)
    ex = lambda ps: [cache.expr(p) for p in ps]  # noqa: E731
    zero = sp.Integer(0)
    # Nothing depends on the position x, y: zero rows/columns for them.
    dA_full = [zero] * 50 + ex(dA)
    db_dq_full = []
    for i in range(5):
        db_dq_full += [zero, zero] + ex(db_dq[3 * i:3 * i + 3])
    # V is not a trig polynomial (it has psi itself): its parameter factor goes to the cache.
    coef, shape = sp.factor(model.gravity_potential()).as_independent(*model.PI)
    potential = cache.slot(coef) * shape.xreplace(GENS.replacement())
    q, pi_dot, tau = _arguments()
    fs = [
        Function(
            "implicit_equations",
            "The thesis's implicit equations `A(q) pi_ddot = b(q, pi_dot, tau)`: `A` the\n"
            "Hessian of its acceleration energy by `pi_ddot` (symmetric, not\n"
            "necessarily positive definite), `b` its Q1 + Q2 minus the velocity terms.",
            [q, pi_dot, tau],
            [Output("`A`, entry `[i][j]` = `d f_i / d pi_ddot_j`", (5, 5), ex(A)),
             Output("`b`", (5,), ex(b))],
        ),
        Function(
            "inertia_jacobian",
            "`dA/dq`: entry `[k][i][j]` is `d A[i][j] / d q[k]`.",
            [q], [Output("dA/dq", (5, 5, 5), dA_full)],
        ),
        Function(
            "forcing_jacobian",
            "Jacobians of `b(q, pi_dot, tau)` by `q` and by `pi_dot` (the torques\n"
            "enter `b` with constant coefficients).",
            [q, pi_dot],
            [Output("`db/dq`, entry `[i][j]` = `d b[i] / d q[j]`", (5, 5), db_dq_full),
             Output("`db/dpi_dot`, entry `[i][j]` = `d b[i] / d pi_dot[j]`", (5, 5), ex(db_dv))],
        ),
        Function(
            "input_matrix",
            "`db/dtau` (5 x 4): the thesis's Q1 per unit motor torque (constant).",
            [], [Output("B", (5, 4), ex(B))],
        ),
        Function(
            "energy",
            "Kinetic energy `1/2 sum tr(T_i' H_i T_i'^T)` of the thesis's H_i (J) and the\n"
            "potential of its Q2, `-m_robot g d_torobot (psi - sin psi)` over both\n"
            "tilts (J): `Q2 = -dV/dq`.",
            [q, pi_dot],
            [Output("`T` (J)", (), ex([kinetic])), Output("`V` (J)", (), [potential])],
        ),
        Function(
            "wheel_speeds",
            "Wheel rates `theta_i_dot` from the thesis's rolling constraints (rad/s).",
            [pi_dot], [Output("theta_dot", (4,), ex(speeds))],
        ),
    ]
    (s_a, c_a) = GENS.param_sc
    cache_fn = cache.function("ThesisParams::to_array", {(s_a, "sin"): model.alpha, (c_a, "cos"): model.alpha})
    names = cache.names()
    for f in fs:
        f.args = [Argument("k", "[T; CACHE_LEN]", [(s, i, "value") for i, s in enumerate(cache.symbols)])] + f.args
        f.extra_names = names
    return cache_fn, len(cache.symbols), fs


HEADER = """\
//! Equations of motion of the thesis's own ballbot model (the 2021 thesis's
//! derivation done literally, `docs/thesis-notes.md`): NOT the
//! physical model.
//!
//! GENERATED by `codegen/` (Appell's equations, `ballbot_codegen/models/thesis.py`);
//! do not edit. Regenerate with `scripts/codegen`, check with
//! `scripts/codegen --check`.
//!
//! Pseudo-coordinates `q = (x, y, psi_x, psi_y, psi_z)` (m, m, rad, rad, rad),
//! pseudo-velocities `pi_dot`, motor torques `tau` = the thesis's `m_1..m_4`
//! (N m). Every function takes the parameter cache `k` from [`cache`].
"""


def render() -> str:
    cache_fn, n_cache, fs = functions(model.derive())
    parts = [
        HEADER,
        "use crate::real::Real;\n",
        f"/// Number of parameters, in the order of `ThesisParams::to_array`.\npub const PARAM_LEN: usize = {len(model.PARAMS)};\n",
        f"/// Length of the parameter cache.\npub const CACHE_LEN: usize = {n_cache};\n",
        cache_fn.render(),
    ]
    parts += [f.render() for f in fs]
    return "\n".join(parts)
