"""The thesis's own ballbot model, derived by the thesis's method.

This is the derivation of section 1 of the 2021 thesis done literally, as
docs/thesis-notes.md defines it ("The thesis's model"): its homogeneous
transforms T0..T6, its seven constraints, Appell's equations
`dU/d(pi_ddot) = Q` with the acceleration energy
`U = sum_i 1/2 tr(T_i'' H_i T_i''^T)`, its H_i and its Q1 and Q2, all as
printed. It is NOT the physical model (models/ballbot.py; the notes list
what is wrong here); it exists to reproduce the thesis's published
equations and to compare them with the physical ones.

Coordinates (12): the ball centre (x, y), the ball angles
(phi_x, phi_y, phi_z), the body angles (psi_x, psi_y, psi_z) and the wheel
angles theta_1..theta_4. Pseudo-velocities
`pi_dot = (x_dot, y_dot, psi_x_dot, psi_y_dot, psi_z_dot)`; the seven
constraints give every coordinate rate as `q_dot = G pi_dot` with a
constant G. The time derivative of anything in (q, pi_dot) is therefore
`d/dt = sum_j q_dot_j d/dq_j + sum_k pi_ddot_k d/d(pi_dot_k)`, applied twice
to each T_i to get T_i''.

Two readings of the printed text (thesis-notes.md):

- the motor tilt alpha is 2.2492 rad (the printed 128.8721 deg, rounded to
  four decimals in radians), the default value of the parameter here;
- Q1's psi_z lever is `(d_torobot + d_engine sin alpha) / r_wheel`, what the
  printed equations use, while the wheel constraints (and so the inertia
  terms) keep the text's `(d_toengine + d_engine sin alpha) / r_wheel`.

The algebra runs in a sparse polynomial ring over the rationals: sines and
cosines are ring generators (`s_a`, `c_a`, differentiated by the chain
rule) and `1/r_ball`, `1/r_wheel` are generators of their own, so T_i,
their derivatives and U are exact polynomials and U is formed and
differentiated literally. The result is reduced to the canonical form of
`canonical.py` (`s^2 -> 1 - c^2`, `r * (1/r) -> 1`), where the ball's and
wheels' angles and the position cancel exactly; the derivation checks that.

The equations are `f = A(q) pi_ddot - b(q, pi_dot, tau) = 0` with
`A = d^2 U / d pi_ddot^2` (symmetric, not positive definite in general: H_2
is indefinite) and `b = Q1 + Q2 - (the velocity terms of dU/d pi_ddot)`.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

import sympy as sp
from sympy import QQ
from sympy.polys.rings import ring

from ..canonical import Generators, TrigPoly
from ..params import THESIS

#: Parameter symbols, in the order of the Rust `ThesisParams::to_array`
#: (the thesis's names, section 1.4; one value for all four wheels).
PARAMS = tuple(sp.symbols(THESIS.symbols, real=True))
(r_ball, d_torobot, d_toengine, alpha, d_engine, r_wheel, m_ball, m_robot, l_robot, r_robot, d_cm,
 m_wheel, l_wheel, gear, I_rot, g) = PARAMS

#: The thesis's parameters (section 1.4) with alpha in radians and g as in
#: its Q2 (thesis-notes.md): the table's defaults.
THESIS_VALUES = THESIS.by_symbol()

#: Pseudo-coordinates pi = (x, y, psi_x, psi_y, psi_z), their rates and accelerations.
PI = sp.symbols("x y psi_x psi_y psi_z", real=True)
PI_DOT = sp.symbols("x_dot y_dot psi_x_dot psi_y_dot psi_z_dot", real=True)
PI_DDOT = sp.symbols("x_ddot y_ddot psi_x_ddot psi_y_ddot psi_z_ddot", real=True)
#: Motor torques m_1..m_4 (the thesis's names; N m).
TAU = sp.symbols("tau_1 tau_2 tau_3 tau_4", real=True)

#: The ball's and the wheels' angles: they cancel from the equations.
PHI = ("phi_x", "phi_y", "phi_z")
THETA = ("theta_1", "theta_2", "theta_3", "theta_4")
#: Every angle of the 12 coordinates, the body's first.
ANGLES = tuple(str(a) for a in PI[2:]) + PHI + THETA

#: The canonical form of the implicit equations (pi_ddot enters linearly).
GENS_IMPLICIT = Generators(angles=PI[2:], linear=PI_DDOT + PI_DOT + TAU, param_angles=(alpha,))

_INVERSES = {"r_ball": "r_ball_inv", "r_wheel": "r_wheel_inv"}
_PARAM_NAMES = [str(p) for p in PARAMS if p != alpha]
_RING_NAMES = (
    _PARAM_NAMES + list(_INVERSES.values()) + ["s_alpha", "c_alpha"]
    + [f"{k}_{a}" for a in ANGLES for k in "sc"]
    + ["x", "y"] + [str(s) for s in PI_DOT + PI_DDOT + TAU]
)
RING, *_GENS = ring(",".join(_RING_NAMES), QQ)
_G = dict(zip(_RING_NAMES, _GENS))
_INDEX = {name: i for i, name in enumerate(_RING_NAMES)}


def ring_symbol(symbol):
    """The ring generator of a SymPy symbol (a parameter, rate, acceleration or torque)."""
    return _G[str(symbol)]


def _sc(angle: str):
    return _G[f"s_{angle}"], _G[f"c_{angle}"]


def _rx(s, c):
    one, zero = RING.one, RING.zero
    return [[one, zero, zero], [zero, c, -s], [zero, s, c]]


def _ry(s, c):
    one, zero = RING.one, RING.zero
    return [[c, zero, s], [zero, one, zero], [-s, zero, c]]


def _rz(s, c):
    one, zero = RING.one, RING.zero
    return [[c, -s, zero], [s, c, zero], [zero, zero, one]]


def _homogeneous(rotation=None, translation=(0, 0, 0)):
    """A 4x4 homogeneous transform (lists of ring elements)."""
    t = [[RING.one if i == j else RING.zero for j in range(4)] for i in range(4)]
    if rotation is not None:
        for i in range(3):
            t[i][:3] = rotation[i]
    for i in range(3):
        t[i][3] = RING(translation[i])
    return t


def _mul(a, b):
    n, m, p = len(a), len(b), len(b[0])
    return [[sum((a[i][k] * b[k][j] for k in range(m)), RING.zero) for j in range(p)] for i in range(n)]


def _chain(*ts):
    out = ts[0]
    for t in ts[1:]:
        out = _mul(out, t)
    return out


def transforms():
    """T1..T6 (section 1.2): world to ball, body and wheels 1..4."""
    t0 = _homogeneous(translation=(_G["x"], _G["y"], _G["r_ball"]))
    rxyz = lambda a, b, c: _homogeneous(_mul(_mul(_rx(*_sc(a)), _ry(*_sc(b))), _rz(*_sc(c))))  # noqa: E731
    t1 = _mul(t0, rxyz(*PHI))
    t2 = _mul(t0, rxyz(*ANGLES[:3]))
    s_a, c_a = _G["s_alpha"], _G["c_alpha"]
    d_te, d_tr = _G["d_toengine"], _G["d_torobot"]
    # T_red (body to the motor's back), the motor tilt, T_edcw (to the wheel centre), R_z(theta).
    mounts = [
        ((0, d_te, d_tr), _rx(-s_a, c_a)),  # wheel 1: R_x(-alpha)
        ((d_te, 0, d_tr), _ry(s_a, c_a)),  # wheel 2: R_y(alpha)
        ((0, -d_te, d_tr), _rx(s_a, c_a)),  # wheel 3: R_x(alpha)
        ((-d_te, 0, d_tr), _ry(-s_a, c_a)),  # wheel 4: R_y(-alpha)
    ]
    wheels = [
        _chain(t2, _homogeneous(translation=offset), _homogeneous(tilt),
               _homogeneous(translation=(0, 0, _G["d_engine"])), _homogeneous(_rz(*_sc(theta))))
        for (offset, tilt), theta in zip(mounts, THETA)
    ]
    return [t1, t2, *wheels]


def inertia_matrices():
    """H1..H6 as printed (section 1.3): axial moments on the diagonal, H2
    with `m_robot d_cm` in its z/mass entries and no `m_robot d_cm^2`."""
    p = _G
    i_ball = QQ(2, 3) * p["m_ball"] * p["r_ball"] ** 2
    i_body_xy = p["m_robot"] * p["r_robot"] ** 2 / 4 + p["m_robot"] * p["l_robot"] ** 2 / 12
    i_body_z = p["m_robot"] * p["r_robot"] ** 2 / 2
    i_wheel_xy = p["m_wheel"] * p["r_wheel"] ** 2 / 4 + p["m_wheel"] * p["l_wheel"] ** 2 / 12
    i_wheel_z = p["m_wheel"] * p["r_wheel"] ** 2 / 2 + p["gear"] ** 2 * p["I_rot"]

    def diag(a, b, c, m):
        h = [[RING.zero] * 4 for _ in range(4)]
        for i, v in enumerate((a, b, c, m)):
            h[i][i] = v
        return h

    h2 = diag(i_body_xy, i_body_xy, i_body_z, p["m_robot"])
    h2[2][3] = h2[3][2] = p["m_robot"] * p["d_cm"]
    hw = diag(i_wheel_xy, i_wheel_xy, i_wheel_z, p["m_wheel"])
    return [diag(i_ball, i_ball, i_ball, p["m_ball"]), h2, hw, hw, hw, hw]


def _levers():
    """theta_i_dot per tilt rate and per heading rate, from the constraints."""
    tilt = (_G["d_engine"] * _G["c_alpha"] + _G["d_torobot"]) * _G["r_wheel_inv"]
    heading = (_G["d_engine"] * _G["s_alpha"] + _G["d_toengine"]) * _G["r_wheel_inv"]
    return tilt, heading


def coordinate_rates():
    """q_dot in pi_dot for every coordinate: the seven constraints (section 1.3)."""
    xd, yd, pxd, pyd, pzd = (_G[str(s)] for s in PI_DOT)
    lt, lh = _levers()
    return {
        "x": xd, "y": yd,
        "phi_x": xd * _G["r_ball_inv"],  # constraint 5
        "phi_y": yd * _G["r_ball_inv"],  # constraint 6
        "phi_z": RING.zero,  # constraint 7: no spin
        "psi_x": pxd, "psi_y": pyd, "psi_z": pzd,
        # constraints 1-4: the omniwheels rolling on the ball
        "theta_1": lt * pyd - lh * pzd,
        "theta_2": lt * pxd - lh * pzd,
        "theta_3": -lt * pyd - lh * pzd,
        "theta_4": -lt * pxd - lh * pzd,
    }


def time_derivative(p, rates):
    """d/dt of a ring element in (q, pi_dot), with q_dot = `rates`."""
    out = RING.zero
    for angle in ANGLES:
        r = rates[angle]
        if r:
            s, c = _sc(angle)
            out += (c * p.diff(s) - s * p.diff(c)) * r
    for coord in ("x", "y"):
        out += p.diff(_G[coord]) * rates[coord]
    for v, a in zip(PI_DOT, PI_DDOT):
        out += p.diff(_G[str(v)]) * _G[str(a)]
    return out


def _trace_form(a, h, b):
    """tr(a h b^T) for 4x4 matrices of ring elements."""
    out = RING.zero
    for k in range(4):
        for j in range(4):
            if h[k][j]:
                out += h[k][j] * sum((a[i][k] * b[i][j] for i in range(4)), RING.zero)
    return out


def generalised_forces():
    """Q1 + Q2 on the pseudo-coordinates, as printed (section 1.3).

    Q1: the motor torques; the psi_x and psi_y levers are the constraints',
    the psi_z lever `(d_torobot + d_engine sin alpha) / r_wheel` the printed
    equations' (thesis-notes.md). Q2: `m_robot g d_torobot (1 - cos psi)`.
    """
    m1, m2, m3, m4 = (_G[str(t)] for t in TAU)
    lt, _ = _levers()
    lz = (_G["d_engine"] * _G["s_alpha"] + _G["d_torobot"]) * _G["r_wheel_inv"]
    k = _G["m_robot"] * _G["g"] * _G["d_torobot"]
    return [
        RING.zero,
        RING.zero,
        lt * (m2 - m4) + k * (1 - _G["c_psi_x"]),
        lt * (m1 - m3) + k * (1 - _G["c_psi_y"]),
        -lz * (m1 + m2 + m3 + m4),
    ]


@dataclass
class Raw:
    """The equations before the canonical reduction, as ring elements: they
    still contain the ball's and wheels' angles and the position."""

    #: f_k = dU/d pi_ddot_k - Q_k.
    implicit: list
    #: 1/2 sum tr(T_i' H_i T_i'^T).
    kinetic_energy: object


@lru_cache(maxsize=1)
def derive_raw() -> Raw:
    """Appell's equations as derived, before the reduction (computed once)."""
    rates = coordinate_rates()
    n = len(PI_DDOT)
    acceleration = RING.zero
    kinetic = RING.zero
    for t, h in zip(transforms(), inertia_matrices()):
        t_dot = [[time_derivative(e, rates) for e in row] for row in t]
        t_ddot = [[time_derivative(e, rates) for e in row] for row in t_dot]
        acceleration += _trace_form(t_ddot, h, t_ddot) / 2
        kinetic += _trace_form(t_dot, h, t_dot) / 2
    forces = generalised_forces()
    implicit = [acceleration.diff(_G[str(PI_DDOT[k])]) - forces[k] for k in range(n)]
    return Raw(implicit, kinetic)


def evaluate(p, values: dict, sin, cos, one=1.0):
    """A ring element at numbers: `values` maps every parameter and
    coordinate name (angles by name) to a number of the type of `one`
    (float or mpmath); `sin` and `cos` are that type's."""
    point = []
    for name in _RING_NAMES:
        if name.endswith("_inv"):
            point.append(one / values[name[:-4]])
        elif name[:2] in ("s_", "c_") and name[2:] in ANGLES + ("alpha",):
            point.append((sin if name[0] == "s" else cos)(values[name[2:]]))
        else:
            point.append(values[name])
    total = 0 * one
    for mon, coef in p.terms():
        term = one * int(coef.numerator) / int(coef.denominator)
        for v, e in zip(point, mon):
            if e:
                term *= v**e
        total += term
    return total


def at_parameters(p, values: dict):
    """`p` with every parameter but alpha set to its exact binary value
    (`values` maps names to floats); `1/r` too."""
    subs = []
    for name in _PARAM_NAMES:
        subs.append((_G[name], QQ(*Fraction(values[name]).as_integer_ratio())))
    for name, inverse in _INVERSES.items():
        subs.append((_G[inverse], QQ(*(1 / Fraction(values[name])).as_integer_ratio())))
    return p.subs(subs)


def _canonical_terms(p) -> dict:
    """{full ring monomial: rational} with `r * (1/r) -> 1` and `s^2 -> 1 - c^2`."""
    pairs = [(_INDEX[p_], _INDEX[i]) for p_, i in _INVERSES.items()]
    trig = [_INDEX["s_alpha"]] + [_INDEX[f"s_{a}"] for a in ANGLES]
    out: dict = {}
    for mon, coef in p.terms():
        m = list(mon)
        for i, j in pairs:
            k = min(m[i], m[j])
            m[i] -= k
            m[j] -= k
        stack = [(m, coef)]
        while stack:
            m, c = stack.pop()
            for s in trig:  # the cosine is the next generator
                if m[s] >= 2:
                    m1 = m.copy()
                    m1[s] -= 2
                    m2 = m1.copy()
                    m2[s + 1] += 2
                    stack.append((m1, c))
                    stack.append((m2, -c))
                    break
            else:
                key = tuple(m)
                out[key] = out.get(key, 0) + c
    return {m: c for m, c in out.items() if c != 0}


def to_trig_poly(p, gens: Generators) -> TrigPoly:
    """The canonical form of a ring element as a TrigPoly over `gens`.

    Raises if anything outside `gens` (the ball's or wheels' angles, the
    position, pi_ddot when `gens` lacks it) is left after the reduction.
    """
    state_names = [str(s) for s in gens.state_gens]
    state_idx = [_INDEX[n] for n in state_names]
    param_idx = {i for i, n in enumerate(_RING_NAMES) if n in _PARAM_NAMES or n in _INVERSES.values()
                 or n in ("s_alpha", "c_alpha")}
    symbol = {n: sp.Symbol(n, real=True) for n in _PARAM_NAMES + ["s_alpha", "c_alpha"]}
    for p_, i in _INVERSES.items():
        symbol[i] = 1 / symbol[p_]
    grouped: dict = {}
    for mon, coef in _canonical_terms(p).items():
        extra = [_RING_NAMES[i] for i, e in enumerate(mon) if e and i not in param_idx and i not in state_idx]
        if extra:
            raise AssertionError(f"{sorted(set(extra))} left in the equations after the reduction")
        state = tuple(mon[i] for i in state_idx)
        param = sp.Mul(*(symbol[_RING_NAMES[i]] ** e for i, e in enumerate(mon) if e and i in param_idx))
        grouped.setdefault(state, []).append(sp.Rational(int(coef.numerator), int(coef.denominator)) * param)
    return TrigPoly(gens, {m: sp.factor(sp.Add(*cs)) for m, cs in grouped.items()})


@dataclass
class Equations:
    """The canonical equations of the thesis model (TrigPolys)."""

    #: f_k = dU/d pi_ddot_k - Q_k over GENS_IMPLICIT: the thesis's implicit equations.
    implicit: list
    #: 1/2 sum tr(T_i' H_i T_i'^T) (J) over GENS_IMPLICIT.
    kinetic_energy: TrigPoly
    #: theta_i_dot from the constraints (rad/s) over GENS_IMPLICIT.
    wheel_speeds: list


def derive() -> Equations:
    raw = derive_raw()
    rates = coordinate_rates()
    return Equations(
        implicit=[to_trig_poly(f, GENS_IMPLICIT) for f in raw.implicit],
        kinetic_energy=to_trig_poly(raw.kinetic_energy, GENS_IMPLICIT),
        wheel_speeds=[to_trig_poly(rates[t], GENS_IMPLICIT) for t in THETA],
    )


def gravity_potential() -> sp.Expr:
    """V with `Q2 = -dV/d pi`: `-m_robot g d_torobot (psi - sin psi)` summed over the tilts.

    Q2 depends on each tilt alone, so it has this potential (not the
    weight's, `m g d cos psi`); it is not a trigonometric polynomial.
    """
    return -m_robot * g * d_torobot * (PI[2] - sp.sin(PI[2]) + PI[3] - sp.sin(PI[3]))
