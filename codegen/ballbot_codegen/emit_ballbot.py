"""Builds `crates/ballbot-core/src/generated/ballbot.rs` from the derivation.

One file serves every wheel set: the generic wheel's terms are summed over
the set through its moments (parameters of the cache), and the torques
enter through `w = sum_i tau_i a_i`. A wheel's terms depend on its azimuth
and the heading only through their sum, so they are summed in the moments
of the set turned by the heading (`ROTATED`), computed in each function:
no heading monomials multiply them. The dynamics, their Jacobians and
the energy have two versions: the general one, and the one of a *balanced*
wheel set (`sum_i e_r = 0`, `sum_i e_r e_r^T = (n/2) I`: every equally
spaced set of three or more), which lacks the terms of the wheels' off-axis
weight and anisotropy.
"""

from __future__ import annotations

import sympy as sp

from .canonical import Generators, TrigPoly
from .ldl import Ldl, factor_functions, fused_solve, nonzero_pattern
from .models import ballbot as model
from .rust import Argument, Function, Output, ParameterCache

DOF = len(model.Q)
ANGLES = model.Q[2:]
GENS = Generators(angles=ANGLES, linear=model.U + model.W_TORQUE, param_angles=(model.theta_c,))
#: The generic wheel's terms, with its azimuth reduced like the zenith.
WHEEL_GENS = Generators(angles=ANGLES, linear=GENS.linear, param_angles=(model.theta_c, model.beta))
_S_BETA, _C_BETA = WHEEL_GENS.param_sc[2:]
#: The wheel set seen at heading psi_z, `phi_i = beta_i + psi_z`: sum cos phi_i,
#: sum sin phi_i, sum cos^2 phi_i - n/2, sum sin phi_i cos phi_i. Computed in
#: each function from the cache's moments and the heading.
ROTATED = sp.symbols("r_c r_s d_cc r_sc", real=True)
(r_c, r_s, d_cc, r_sc) = ROTATED
#: d/dpsi_z of each rotated moment.
ROTATED_RATE = {r_c: -r_s, r_s: r_c, d_cc: -2 * r_sc, r_sc: 2 * d_cc}
#: (sin phi, cos phi) exponents -> the sum of that monomial over the wheel set.
MOMENT_OF = {(0, 0): model.n_w, (0, 1): r_c, (1, 0): r_s, (0, 2): model.n_w / 2 + d_cc, (1, 1): r_sc}
#: A balanced wheel set: the wheels' centroid on the body axis and
#: `sum_i e_r e_r^T = (n/2) I` (every equally spaced set of three or more).
BALANCED = {r_c: 0, r_s: 0, d_cc: 0, r_sc: 0}
_I_SZ, _I_CZ = 4, 5  # exponents of sin psi_z, cos psi_z in a state monomial
#: The body's sensed quantities are also polynomial in the accelerations and
#: the body point (`model.body_sensing`).
SENSING_GENS = Generators(angles=ANGLES, linear=model.U + model.U_DOT + model.BODY_POINT,
                          param_angles=GENS.param_angles)


def heading_free(poly: TrigPoly) -> TrigPoly:
    """A wheel's terms at psi_z = 0: they depend on its azimuth and the heading
    only through `beta + psi_z` (R = Rx Ry Rz(psi_z) puts the wheel at
    `Rx Ry e_r(beta + psi_z)`), so `beta` then stands for `phi = beta + psi_z`."""
    out: dict = {}
    for mon, c in poly.terms.items():
        if mon[_I_SZ]:
            continue
        m = list(mon)
        m[_I_CZ] = 0
        out[tuple(m)] = out.get(tuple(m), 0) + c
    return TrigPoly(poly.gens, out)


def wheel_set_sum(poly: TrigPoly) -> TrigPoly:
    """sum_i poly(beta_i) over a wheel set, in its rotated moments: each monomial
    in (sin phi, cos phi) of the heading-free coefficients becomes its sum."""

    def moments(coef):
        out = 0
        for (i, j), c in sp.Poly(sp.expand(coef), _S_BETA, _C_BETA).terms():
            if (i, j) not in MOMENT_OF:
                raise AssertionError(f"wheel term of degree ({i}, {j}) in (sin, cos) of its azimuth")
            out += c * MOMENT_OF[(i, j)]
        return out

    return heading_free(poly).map_coefficients(moments, GENS)


def diff(poly: TrigPoly, var) -> TrigPoly:
    """d/dvar, with the rotated moments turning with the heading."""
    out = poly.diff(var)
    if var != model.Q[4]:
        return out
    rate = lambda c: sum(sp.diff(c, r) * ROTATED_RATE[r] for r in ROTATED)  # noqa: E731
    return out + poly.map_coefficients(rate)


def specialise(polys, values):
    """The polynomials with some rotated moments fixed (`BALANCED`)."""
    return [p.map_coefficients(lambda c: sp.sympify(c).subs(values)) for p in polys]


def _sensing_arguments():
    """`q_ddot` and the body point `r` of `specific_force`."""
    qdd = Argument("q_ddot", f"[T; {DOF}]", [(a, i, "value") for i, a in enumerate(model.U_DOT)])
    r = Argument("r", "[T; 3]", [(c, i, "value") for i, c in enumerate(model.BODY_POINT)])
    return qdd, r


def _arguments():
    (s_x, c_x, s_y, c_y, s_z, c_z) = GENS.sc
    q = Argument("q", f"[T; {DOF}]", [
        (s_x, 2, "sin"), (c_x, 2, "cos"), (s_y, 3, "sin"), (c_y, 3, "cos"), (s_z, 4, "sin"), (c_z, 4, "cos"),
    ])
    qd = Argument("q_dot", f"[T; {DOF}]", [(u, i, "value") for i, u in enumerate(model.U)])
    w = Argument("w", "[T; 3]", [(t, i, "value") for i, t in enumerate(model.W_TORQUE)])
    return q, qd, w


def _check_no_translation(expr):
    """The dynamics do not depend on where the ball is: x, y never appear."""
    bad = sp.sympify(expr).free_symbols & {model.Q[0], model.Q[1]}
    if bad:
        raise AssertionError(f"position appears in the dynamics: {bad}")


def sensing_polynomials():
    """`(angular_velocity, specific_force)` of `model.body_sensing` as canonical
    polynomials (over `GENS` and `SENSING_GENS`): what is emitted."""
    sensing = model.body_sensing()
    for e in list(sensing.angular_velocity) + list(sensing.specific_force):
        _check_no_translation(e)
    return ([TrigPoly.from_expr(GENS, e) for e in sensing.angular_velocity],
            [TrigPoly.from_expr(SENSING_GENS, e) for e in sensing.specific_force])


class Model:
    """Every quantity of the generic model as canonical polynomials."""

    def __init__(self, eq: model.GenericEquations):
        for part in (eq.base, eq.wheel):
            for e in list(part.mass_matrix) + list(part.forcing) + [part.kinetic_energy, part.potential_energy]:
                _check_no_translation(e)

        def total(base, wheel):
            return TrigPoly.from_expr(GENS, base) + wheel_set_sum(TrigPoly.from_expr(WHEEL_GENS, wheel))

        w = sp.Matrix(model.W_TORQUE)
        torque = eq.torque_map * w
        self.mass = [total(b, w_) for b, w_ in zip(eq.base.mass_matrix, eq.wheel.mass_matrix)]
        self.forcing = [total(b + t, w_) for b, t, w_ in zip(eq.base.forcing, torque, eq.wheel.forcing)]
        self.energy = [total(eq.base.kinetic_energy, eq.wheel.kinetic_energy),
                       total(eq.base.potential_energy, eq.wheel.potential_energy)]
        polys = lambda exprs: [TrigPoly.from_expr(GENS, e) for e in exprs]  # noqa: E731
        self.torque_map = polys(eq.torque_map)
        self.drive_rate = polys(eq.drive_rate)
        self.ball_angular_velocity = polys(eq.ball_angular_velocity)
        self.body_com_jacobian = polys(eq.body_com_jacobian)
        self.body_angular_velocity, self.specific_force = sensing_polynomials()


def _cached(cache: ParameterCache, poly: TrigPoly):
    """`poly` with its coefficients cached: the part free of the rotated
    moments, plus each rotated moment times its own part."""
    parts: dict = {}
    for mon, coef in poly.terms.items():
        for rmon, c in sp.Poly(sp.expand(coef), *ROTATED).terms():
            if sum(rmon) > 1:
                raise AssertionError(f"rotated moments enter non-linearly: {coef}")
            key = ROTATED[rmon.index(1)] if sum(rmon) else None
            parts.setdefault(key, {})[mon] = sp.factor(c)
    out = cache.expr(TrigPoly(GENS, parts.pop(None, {})))
    for r in ROTATED:
        if r in parts:
            out += r * cache.expr(TrigPoly(GENS, parts[r]))
    return out


def _rotated_moments(cache: ParameterCache):
    """The rotated moments from the cached moments and the heading."""
    s_z, c_z = GENS.sc[4:6]
    c_2, s_2 = sp.symbols("c_2psi_z s_2psi_z", real=True)
    k = cache.slot
    aniso_c, aniso_s = k(model.m_cc - model.n_w / 2), k(model.m_sc)
    return [
        (c_2, c_z**2 - s_z**2),
        (s_2, 2 * s_z * c_z),
        (r_c, c_z * k(model.m_c) - s_z * k(model.m_s)),
        (r_s, s_z * k(model.m_c) + c_z * k(model.m_s)),
        (d_cc, c_2 * aniso_c - s_2 * aniso_s),
        (r_sc, s_2 * aniso_c + c_2 * aniso_s),
    ]


#: The two versions of the dynamics: function-name suffix and doc line.
LAYOUTS = [
    ("", None, "Any wheel set."),
    ("_balanced", BALANCED, "A balanced wheel set only (centred, and `sum_i e_r e_r^T = (n/2) I`:\n"
                            "every equally spaced set of three or more wheels)."),
]


def _dynamics(cache, ex, mass, forcing, energy, suffix, layout_doc):
    """`accelerations`, `mass_matrix_and_forcing`, its Jacobians and `energy`
    of one layout, and the `L D L^T` factorisation of its mass matrix."""
    dM = [diff(p, a) for a in ANGLES for p in mass]
    dF_dq = [diff(forcing[i], a) for i in range(DOF) for a in ANGLES]
    dF_du = [diff(forcing[i], u) for i in range(DOF) for u in model.U]
    n_pos = DOF - len(ANGLES)
    zeros = [sp.Integer(0)] * n_pos
    # dF/dq has no x, y columns (translation invariance): insert zeros.
    dF_dq_full = []
    for i in range(DOF):
        dF_dq_full += zeros + ex(dF_dq[len(ANGLES) * i:len(ANGLES) * (i + 1)])
    dM_full = [sp.Integer(0)] * (n_pos * DOF * DOF) + ex(dM)
    mass_c, forcing_c = ex(mass), ex(forcing)
    # A parameter-only pivot eliminated first has its reciprocal in the cache.
    diagonal = [mass_c[(DOF + 1) * j] for j in range(DOF)]
    known = [j for j in range(DOF) if sp.sympify(diagonal[j]).free_symbols <= set(cache.symbols)]
    ldl = Ldl(DOF, nonzero_pattern(mass_c, DOF), known)
    reciprocal = {j: cache.slot(1 / cache.value(diagonal[j])) for j in sorted(ldl.known)}
    fused, solve = fused_solve(ldl, mass_c, forcing_c, reciprocal.get)
    q, qd, w = _arguments()
    layout_doc = "\n\n" + layout_doc
    return ldl, [
        # The integration hot path: `M`, `F` and the solve in one body,
        # inlined into each model's derivative even when several wheel counts
        # share it (LLVM keeps a big function with several callers out of
        # line, at a quarter more time a step).
        Function(
            "accelerations" + suffix,
            "Generalised accelerations `q_ddot = M^-1 F` (SI units) for the summed\n"
            "torque axis `w` (N m, B components): `M` and `F` of\n"
            "[`mass_matrix_and_forcing" + suffix + "`] with one set of common subexpressions,\n"
            "then the flat `L D L^T` solve of [`ldl" + suffix + "`]. Non-finite if `M` is not\n"
            "positive definite." + layout_doc,
            [q, qd, w],
            [Output("`M` and `F`", (len(fused),), fused)],
            inline="#[inline(always)]",
            then=solve,
            returns=[Output("`q_ddot`", (DOF,), [])],
        ),
        # The derivative under a push: inlined like `accelerations`.
        Function(
            "mass_matrix_and_forcing" + suffix,
            "Mass matrix `M(q)` (SI units of each row's equation) and forcing\n"
            "`F(q, q_dot, w)` of `M q_ddot = F`, for the summed torque axis\n"
            "`w = sum_i tau_i a_i` (N m, B components)." + layout_doc,
            [q, qd, w],
            [Output("`M`, symmetric positive definite", (DOF, DOF), mass_c),
             Output("`F`: gravity, motor torques and velocity-product terms", (DOF,), forcing_c)],
            inline="#[inline(always)]",
        ),
        Function(
            "mass_matrix_jacobian" + suffix,
            "`dM/dq`: entry `[k][i][j]` is `d M[i][j] / d q[k]`." + layout_doc,
            [q], [Output("dM/dq", (DOF, DOF, DOF), dM_full)],
        ),
        Function(
            "forcing_jacobian" + suffix,
            "Jacobians of the forcing `F(q, q_dot, w)` by `q` and by `q_dot`." + layout_doc,
            [q, qd, w],
            [Output("`dF/dq`, entry `[i][j]` = `d F[i] / d q[j]`", (DOF, DOF), dF_dq_full),
             Output("`dF/dq_dot`, entry `[i][j]` = `d F[i] / d q_dot[j]`", (DOF, DOF), ex(dF_du))],
        ),
        Function(
            "energy" + suffix,
            "Kinetic energy `T` and potential energy `V` (J), `V = 0` with the\n"
            "body's centre of mass and the wheel centres at the ball centre's height." + layout_doc,
            [q, qd],
            [Output("`T` (J)", (), ex(energy[:1])), Output("`V` (J)", (), ex(energy[1:]))],
        ),
    ]


def functions(m: Model):
    """The generated functions, in file order; the cache comes first."""
    cache = ParameterCache(model.PARAMS, GENS.param_angles,
                           extra=[("m", "[T; MOMENT_LEN]", model.MOMENTS)])
    ex = lambda ps: [_cached(cache, p) for p in ps]  # noqa: E731
    rotated = _rotated_moments(cache)
    fs, factors = [], []
    for suffix, values, doc in LAYOUTS:
        pick = (lambda ps: ps) if values is None else (lambda ps: specialise(ps, values))  # noqa: E731
        ldl, dynamics = _dynamics(cache, ex, pick(m.mass), pick(m.forcing), pick(m.energy), suffix, doc)
        fs += dynamics
        factors += factor_functions(ldl, f"mass_matrix_and_forcing{suffix}", suffix, "\n\n" + doc)
    q, qd, _ = _arguments()
    fs += [
        Function(
            "torque_map",
            "`dF/dw` (5 x 3): the generalised force of a unit summed torque axis\n"
            "`w`; the input matrix is `B = (dF/dw) A` with `A = [a_1 .. a_n]`.",
            [q], [Output("dF/dw", (DOF, 3), ex(m.torque_map))],
        ),
        Function(
            "drive_rate",
            "`s = (r_b / r_w) (w_r - R^T w_b)` (rad/s, B components): wheel `i`\n"
            "spins at `theta_i_dot = a_i . s` relative to the body.",
            [q, qd], [Output("s", (3,), ex(m.drive_rate))],
        ),
        Function(
            "body_com_jacobian",
            "`J(q)` with `v_com = J q_dot`: the world velocity of the body's centre of\n"
            "mass. A force `f` (N) there has the generalised force `J^T f`.",
            [q], [Output("J (3 x 5)", (3, DOF), ex(m.body_com_jacobian))],
        ),
        Function(
            "ball_angular_velocity",
            "Angular velocity of the ball in the world frame (rad/s).",
            [qd], [Output("w_b", (3,), ex(m.ball_angular_velocity))],
        ),
        Function(
            "specific_force",
            "Specific force (m/s^2, B components) at the point `r` (m, B components,\n"
            "from the ball centre) fixed in the body, given the accelerations\n"
            "`q_ddot`: `R^T (a_P - g_vec)` with `a_P` the point's world acceleration\n"
            "and `g_vec = (0, 0, -g)`, what an ideal accelerometer there reads;\n"
            "`(0, 0, g)` at rest upright. Linear in `q_ddot`.",
            [q, qd, *_sensing_arguments()],
            [Output("f", (3,), [cache.expr(p) for p in m.specific_force])],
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
        f.derived = rotated
    # Kinematics with no parameter in it: no cache argument.
    free = [
        Function(
            "body_angular_velocity",
            "Angular velocity of the body in body axes (rad/s, B components): what\n"
            "a gyro fixed on the body reads.",
            [q, qd], [Output("w_r", (3,), [cache.expr(p) for p in m.body_angular_velocity])],
        ),
    ]
    for f in free:
        if any(sp.sympify(e).free_symbols & set(cache.symbols) for o in f.outputs for e in o.exprs):
            raise AssertionError(f"{f.name} needs the parameter cache")
    return cache_fn, len(cache.symbols), fs + free + factors


HEADER = """\
//! Equations of motion of the physical omniwheel ballbot, any wheel set.
//!
//! GENERATED by `codegen/` (Kane's method, `ballbot_codegen/models/ballbot.py`);
//! do not edit. Regenerate with `scripts/codegen`, check with
//! `scripts/codegen --check`.
//!
//! Coordinates `q = (x, y, psi_x, psi_y, psi_z)` (m, m, rad, rad, rad),
//! speeds `q_dot`. The wheel set enters through its moments `m` (in the
//! cache) and the torques through `w = sum_i tau_i a_i` (N m, B components).
//! Every function of the state takes the parameter cache `k` from [`cache`],
//! except [`body_angular_velocity`], which has no parameter in it.
"""


def render() -> str:
    cache_fn, n_cache, fs = functions(Model(model.derive_generic()))
    parts = [
        HEADER,
        "use crate::real::Real;\n",
        f"/// Number of parameters, in the order of `BallbotParams::to_array`.\npub const PARAM_LEN: usize = {len(model.PARAMS)};\n",
        "/// Number of wheel-set moments: `(n, sum cos b_i, sum sin b_i, sum cos^2 b_i,\n"
        f"/// sum sin b_i cos b_i)`.\npub const MOMENT_LEN: usize = {len(model.MOMENTS)};\n",
        f"/// Length of the parameter cache.\npub const CACHE_LEN: usize = {n_cache};\n",
        cache_fn.render(),
    ]
    parts += [f.render() for f in fs]
    return "\n".join(parts)
