"""The thesis model: its printed coefficients, and the identities Appell's
method guarantees whatever the (wrong) inertia matrices are.

The table `thesis_coefficients.csv` transcribes the 52 coefficients printed
in section 1.4 of the thesis (each equation is
`sum(coefficient * monomial) = 0`), with the value its reading reproduces
(docs/thesis-notes.md).
"""

import csv
import math
from decimal import ROUND_HALF_EVEN, Decimal
from pathlib import Path

import pytest
import sympy as sp

from ballbot_codegen import emit_thesis
from ballbot_codegen.canonical import TrigPoly
from ballbot_codegen.models import thesis as model

TABLE = Path(__file__).with_name("thesis_coefficients.csv")
EQUATIONS = ("x", "y", "psi_x", "psi_y", "psi_z")
GENS = model.GENS_IMPLICIT

#: Terms of the expansion above 1e-4 that the printed table lacks, and why.
#: Both sit where the OCR text of section 1.4 is garbled; each has a mirror
#: image that is printed (the psi_x and psi_y equations, and the psi_x_dot and
#: psi_y_dot terms of the psi_z equation, are symmetric in the model).
NOT_PRINTED = {
    ("psi_x", "c_psi_y*psi_xd*psi_zd*s_psi_z"):
        "the OCR of the psi_x equation keeps only '-(d psi_y)(d psi_z) sin(psi_z) cos(psi_y)' here, "
        "without a coefficient; its mirror term -0.0012 psi_yd psi_zd s_psi_z is printed in the psi_y equation",
    ("psi_z", "c_psi_y*psi_xd**2*s_psi_z"):
        "the OCR of the psi_z equation merges it with 0.0006 psi_yd**2 s_psi_z into one line "
        "'0.0006 (d psi_y)^2 cos(psi_y) sin(psi_z)'; the table lists only the psi_yd**2 term",
}
#: The thesis kept terms above 1e-6 and printed four decimals; this is the
#: threshold of the issue for unexplained missing terms.
MISSING_THRESHOLD = 1e-4

#: The table's monomial names -> the model's symbols.
NAMES = {}
for _i, _n in enumerate(("x", "y", "psi_x", "psi_y", "psi_z")):
    NAMES[f"{_n}dd"] = model.PI_DDOT[_i]
    NAMES[f"{_n}d"] = model.PI_DOT[_i]
for _i in range(4):
    NAMES[f"m{_i + 1}"] = model.TAU[_i]
for _s in GENS.sc:
    NAMES[str(_s)] = _s


def read_table():
    with TABLE.open() as f:
        return list(csv.DictReader(f))


def monomial(text: str) -> tuple:
    """Exponents over GENS.state_gens of a table monomial such as `c_psi_y*psi_xd**2`."""
    expr = sp.sympify(text, locals=NAMES)
    if expr == 1:
        return (0,) * len(GENS.state_gens)
    (mon,) = sp.Poly(expr, *GENS.state_gens).monoms()
    return mon


def monomial_text(mon: tuple) -> str:
    inverse = {v: k for k, v in NAMES.items()}
    parts = []
    for g, e in zip(GENS.state_gens, mon):
        if e:
            parts.append(inverse[g] + (f"**{e}" if e > 1 else ""))
    return "*".join(sorted(parts)) or "1"


def thesis_numbers() -> dict:
    values = {sp.Symbol(k, real=True): v for k, v in model.THESIS_VALUES.items()}
    s_a, c_a = GENS.param_sc
    values[s_a] = math.sin(model.THESIS_VALUES["alpha"])
    values[c_a] = math.cos(model.THESIS_VALUES["alpha"])
    return values


@pytest.fixture(scope="module")
def eq():
    return model.derive()


@pytest.fixture(scope="module")
def expansion(eq):
    """{equation: {monomial: value}} at the thesis's parameters."""
    values = thesis_numbers()
    return {name: {m: float(c.subs(values)) for m, c in f.terms.items()} for name, f in zip(EQUATIONS, eq.implicit)}


def agrees_to_printed_digits(value: float, printed: str) -> bool:
    """`value` rounded to the decimals of `printed` is `printed`."""
    p = Decimal(printed)
    return Decimal(repr(value)).quantize(p, rounding=ROUND_HALF_EVEN) == p


def test_table_has_the_52_printed_coefficients():
    rows = read_table()
    assert len(rows) == 52
    assert {r["equation"] for r in rows} == set(EQUATIONS)


def test_every_printed_coefficient_is_reproduced_to_its_digits(expansion):
    wrong = []
    for row in read_table():
        got = expansion[row["equation"]].get(monomial(row["monomial"]), 0.0)
        for column in ("printed", "value_reproduced"):
            if not agrees_to_printed_digits(got, row[column]):
                wrong.append(f"{row['equation']}: {row['monomial']} = {got!r}, {column} {row[column]}")
    assert not wrong, "\n".join(wrong)


def test_no_unexplained_term_is_missing_from_the_table(expansion):
    printed = {(r["equation"], monomial(r["monomial"])) for r in read_table()}
    missing, explained = [], set()
    for name, terms in expansion.items():
        for mon, value in terms.items():
            if abs(value) <= MISSING_THRESHOLD or (name, mon) in printed:
                continue
            key = (name, monomial_text(mon))
            if key in NOT_PRINTED:
                explained.add(key)
            else:
                missing.append(f"{name}: {key[1]} = {value:.6g}")
    assert not missing, "terms above 1e-4 that the table lacks:\n" + "\n".join(missing)
    # Every documented exception is still one (no stale excuses).
    assert explained == set(NOT_PRINTED)


def test_below_the_threshold_the_expansion_has_nothing(expansion):
    """The thesis dropped terms below 1e-6; the exact expansion has none
    between 0 and the printed ones (so nothing was lost to the threshold)."""
    smallest = min(abs(v) for terms in expansion.values() for v in terms.values())
    assert smallest > 5e-4


def test_the_two_readings_of_the_printed_text(eq):
    """Q1's psi_z lever is the printed equations' (d_torobot + d_engine sin alpha)/r_wheel
    = 11.7796; the constraints (wheel speeds, inertia) keep the text's d_toengine: 6.0653."""
    values = thesis_numbers()
    _, b = emit_thesis.split_implicit(eq.implicit[4])
    lever = -float(b.diff(model.TAU[0]).to_expr().subs(values))
    assert agrees_to_printed_digits(lever, "11.7796")
    heading = -float(emit_thesis.without_ddot(eq.wheel_speeds[0]).diff(model.PI_DOT[4]).to_expr().subs(values))
    assert agrees_to_printed_digits(heading, "6.0653")
    # alpha read in degrees (128.8721 deg = 2.24926... rad) misses a printed coefficient.
    off = dict(values)
    s_a, c_a = GENS.param_sc
    off[s_a], off[c_a] = math.sin(math.radians(128.8721)), math.cos(math.radians(128.8721))
    tilt = float(eq.implicit[2].terms[monomial("psi_xdd")].subs(off))
    assert not agrees_to_printed_digits(tilt, "42.6163")


def canonical(expr):
    return TrigPoly.from_expr(GENS, expr).terms


def test_inertia_matrix_is_symmetric(eq):
    rows = [emit_thesis.split_implicit(f)[0] for f in eq.implicit]
    for i in range(5):
        for j in range(i + 1, 5):
            assert rows[i][j].terms == rows[j][i].terms, (i, j)


def test_kinetic_energy_is_half_the_inertia_form(eq):
    """U and T come from the same transforms and H_i: A is T's Hessian."""
    rows = [emit_thesis.split_implicit(f)[0] for f in eq.implicit]
    v = model.PI_DOT
    form = sum(rows[i][j].to_expr() * v[i] * v[j] for i in range(5) for j in range(5)) / 2
    assert canonical(eq.kinetic_energy.to_expr() - form) == {}


def test_appell_energy_theorem(eq):
    """dT/dt = pi_dot . dU/d pi_ddot for constraints linear in pi_dot: checks
    the acceleration energy (second derivatives of T_i) against the kinetic
    energy (first derivatives only)."""
    t = eq.kinetic_energy
    dt_dt = sum(t.diff(a).to_expr() * r for a, r in zip(model.PI[2:], model.PI_DOT[2:]))
    dt_dt += sum(t.diff(v).to_expr() * a for v, a in zip(model.PI_DOT, model.PI_DDOT))
    forces = [model.to_trig_poly(q, GENS).to_expr() for q in model.generalised_forces()]
    power = sum(v * (f.to_expr() + q) for v, f, q in zip(model.PI_DOT, eq.implicit, forces))
    assert canonical(dt_dt - power) == {}


def test_gravity_has_no_slope_at_the_upright(eq):
    """Q2 = m g d (1 - cos psi): the linearised thesis model has no
    inverted-pendulum term."""
    upright = {a: 0 for a in model.PI[2:]}
    for f in eq.implicit:
        _, b = emit_thesis.split_implicit(f)
        for angle in model.PI[2:]:
            slope = b.diff(angle).to_expr().subs(upright).subs({v: 0 for v in model.PI_DOT + model.TAU})
            assert sp.simplify(slope) == 0


def test_ball_and_wheel_angles_cancel_and_leftovers_are_caught():
    """derive() succeeded, so they cancelled; the check itself does fire."""
    theta = model.ring_symbol("s_theta_1")
    with pytest.raises(AssertionError, match="theta_1"):
        model.to_trig_poly(theta * model.ring_symbol(model.PI_DOT[0]), GENS)


def test_ball_and_wheel_angles_do_not_change_the_raw_equations():
    """The raw (unreduced) equations at two different sets of ball and wheel angles."""
    raw = model.derive_raw()
    values = dict(model.THESIS_VALUES)
    state = [0.3, -0.2, 0.21, -0.13, 0.7, 0.4, -0.9, 1.3, -0.6, 0.8, 0.2, 0.1, -0.3, 0.5, 0.33, -0.7, 0.9, 0.05,
             -0.2, 0.6]
    names = [str(s) for s in model.PI + model.PI_DOT + model.PI_DDOT + model.TAU]
    values.update(dict(zip(names, state)))
    results = []
    for shift in (0.0, 1.234):
        values.update({a: 0.4 * i + shift for i, a in enumerate(model.PHI + model.THETA)})
        results.append([model.evaluate(f, values, math.sin, math.cos) for f in raw.implicit])
    for a, b in zip(*results):
        assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-9), (a, b)
