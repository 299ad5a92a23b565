"""Canonical polynomial form of trigonometric-polynomial expressions.

The raw equations from Kane's method are large (tens of thousands of
operations) because each body's terms are built separately. They are
polynomials in the sines and cosines of the angles, the speeds and the
torques, with coefficients that depend only on the parameters. Reducing
`sin^2 = 1 - cos^2` makes that form unique, so cancellations across bodies
become exact and the expression collapses to a few dozen terms.

A `TrigPoly` maps each state monomial (exponents of the state generators)
to a coefficient that depends on the parameters only; those coefficients
go to the parameter cache, computed once when a model is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class Generators:
    """The variables a model's expressions are polynomial in.

    `angles` enter through sin/cos, `linear` (speeds, torques) directly.
    `param_angles` are parameters that enter through sin/cos (reduced the
    same way, but kept in the coefficients).
    """

    angles: tuple
    linear: tuple
    param_angles: tuple

    def trig_symbols(self, names):
        return tuple(sp.Symbol(f"{kind}_{a}", real=True) for a in names for kind in ("s", "c"))

    @property
    def sc(self):
        """(s_a, c_a) pairs of symbols standing for sin(a), cos(a)."""
        return self.trig_symbols(self.angles)

    @property
    def param_sc(self):
        return self.trig_symbols(self.param_angles)

    @property
    def state_gens(self):
        return self.sc + tuple(self.linear)

    def replacement(self):
        rep = {}
        for a, (s, c) in zip(self.angles + self.param_angles, _pairs(self.sc + self.param_sc)):
            rep[sp.sin(a)] = s
            rep[sp.cos(a)] = c
        return rep


def _pairs(seq):
    return list(zip(seq[0::2], seq[1::2]))


def _reduce_monomial(mon, coef, n_pairs, out):
    """Adds coef * mon to `out` with every s^2 replaced by 1 - c^2."""
    stack = [(list(mon), coef)]
    while stack:
        m, c = stack.pop()
        for k in range(n_pairs):
            if m[2 * k] >= 2:
                m1 = m.copy()
                m1[2 * k] -= 2
                m2 = m1.copy()
                m2[2 * k + 1] += 2
                stack.append((m1, c))
                stack.append((m2, -c))
                break
        else:
            key = tuple(m)
            out[key] = out.get(key, 0) + c


class TrigPoly:
    """An expression as {state monomial: parameter coefficient}."""

    def __init__(self, gens: Generators, terms: dict):
        self.gens = gens
        self.terms = {m: c for m, c in terms.items() if c != 0}

    @classmethod
    def from_expr(cls, gens: Generators, expr) -> TrigPoly:
        expr = sp.expand(sp.sympify(expr).xreplace(gens.replacement()))
        unknown = expr.free_symbols & (set(gens.angles) | set(gens.param_angles))
        if unknown:
            raise ValueError(f"angles outside sin/cos: {sorted(map(str, unknown))}")
        n_pairs = len(gens.angles) + len(gens.param_angles)
        # Angles first so that both state and parameter pairs are reduced.
        order = gens.sc + gens.param_sc + tuple(gens.linear)
        poly = sp.Poly(expr, *order)
        reduced: dict = {}
        for mon, coef in poly.terms():
            _reduce_monomial(mon, coef, n_pairs, reduced)
        n_sc = len(gens.sc)
        n_psc = len(gens.param_sc)
        terms: dict = {}
        for mon, coef in reduced.items():
            state = mon[:n_sc] + mon[n_sc + n_psc:]
            param = sp.Mul(*(g**e for g, e in zip(gens.param_sc, mon[n_sc:n_sc + n_psc])))
            terms[state] = terms.get(state, 0) + coef * param
        terms = {m: sp.factor(sp.expand(c)) for m, c in terms.items()}
        return cls(gens, terms)

    def diff(self, var) -> TrigPoly:
        """Exact derivative with respect to an angle or a linear generator."""
        gens = self.gens
        out: dict = {}

        def add(mon, c):
            out[mon] = out.get(mon, 0) + c

        if var in gens.angles:
            k = gens.angles.index(var)
            i_s, i_c = 2 * k, 2 * k + 1
            for mon, c in self.terms.items():
                if mon[i_s]:  # d s/da = c
                    m = list(mon)
                    m[i_s] -= 1
                    m[i_c] += 1
                    add(tuple(m), c * mon[i_s])
                if mon[i_c]:  # d c/da = -s
                    m = list(mon)
                    m[i_c] -= 1
                    m[i_s] += 1
                    add(tuple(m), -c * mon[i_c])
        else:
            j = len(gens.sc) + gens.linear.index(var)
            for mon, c in self.terms.items():
                if mon[j]:
                    m = list(mon)
                    m[j] -= 1
                    add(tuple(m), c * mon[j])
        # Re-reduce: the derivative can raise s to the power 2.
        n_pairs = len(gens.angles)
        reduced: dict = {}
        for mon, c in out.items():
            _reduce_monomial(mon, c, n_pairs, reduced)
        return TrigPoly(gens, {m: sp.factor(sp.expand(c)) for m, c in reduced.items()})

    def __add__(self, other: TrigPoly) -> TrigPoly:
        out = dict(self.terms)
        for m, c in other.terms.items():
            out[m] = out.get(m, 0) + c
        return TrigPoly(self.gens, {m: sp.factor(sp.expand(c)) for m, c in out.items()})

    def map_coefficients(self, f, gens: Generators | None = None) -> TrigPoly:
        """The same monomials with every coefficient `c` replaced by `f(c)`
        (over `gens`, by default the same generators)."""
        out = {m: sp.factor(sp.expand(f(c))) for m, c in self.terms.items()}
        return TrigPoly(gens or self.gens, out)

    def monomial_expr(self, mon):
        return sp.Mul(*(g**e for g, e in zip(self.gens.state_gens, mon)))

    def to_expr(self):
        """Back to a SymPy expression in sin/cos (for checks)."""
        back = {v: k for k, v in self.gens.replacement().items()}
        return sp.Add(*(c * self.monomial_expr(m) for m, c in self.terms.items())).xreplace(back)
