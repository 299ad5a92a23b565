"""The Rust printer: literals that compile, exact values, straight-line code."""

import math

import sympy as sp

from ballbot_codegen.rust import Argument, Function, Output, Printer, float_literal


def test_integer_literals_are_floats():
    # SymPy's own Rust printer writes `2` here, which is no float in Rust (SymPy issue 25173).
    assert float_literal(sp.Integer(2)) == "2.0"
    assert float_literal(sp.Integer(-7)) == "-7.0"


def test_rational_literals_are_exactly_rounded():
    text = float_literal(sp.Rational(1, 3))
    assert float(text) == 1 / 3
    assert float(float_literal(sp.Rational(2, 3))) == 2 / 3


def test_non_finite_literals_are_rejected():
    for bad in (sp.oo, sp.nan):
        try:
            float_literal(bad)
        except (ValueError, TypeError):
            continue
        raise AssertionError(f"{bad} was printed")


def test_printer_operators_and_precedence():
    a, b, c = sp.symbols("a b c", real=True)
    p = Printer({a: "a", b: "b", c: "c"})
    assert p(a - b) in ("a - b", "-b + a")
    assert p(a / (b * c)) == "a / (b * c)"
    assert p(2 * a) == "T::lit(2.0) * a"
    assert p(a**3) == "a * a * a"
    assert p(-(a + b) * c) == "c * (-a - b)"  # SymPy distributes the sign
    assert p(sp.sin(a)) == "a.sin()"
    assert p(sp.Rational(1, 2) * a) == "a / T::lit(2.0)"


def test_printed_code_evaluates_like_sympy():
    """Evaluate the printed Rust expression text as Python (same syntax for
    these operators) and compare with SymPy's value."""
    a, b = sp.symbols("a b", real=True)
    e = (a - 3 * b) ** 2 / (1 + a * b) - sp.Rational(5, 7) * sp.cos(b) * a**-1
    text = Printer({a: "a", b: "b"})(e)

    class Lit(float):
        def sin(self):
            return Lit(math.sin(self))

        def cos(self):
            return Lit(math.cos(self))

    class T:
        lit = Lit

        @staticmethod
        def one():
            return Lit(1.0)

    code = text.replace("T::lit", "T.lit").replace("T::one()", "T.one()")
    code = code.replace(".cos()", ".cos()").replace("b.cos()", "Lit(b).cos()")
    value = eval(code, {"T": T, "Lit": Lit, "a": Lit(0.7), "b": Lit(-1.3)})
    assert math.isclose(value, float(e.subs({a: 0.7, b: -1.3})), rel_tol=1e-14)


def test_function_is_straight_line_with_shared_terms():
    x, y = sp.symbols("x y", real=True)
    arg = Argument("v", "[T; 2]", [(x, 0, "value"), (y, 1, "sin")])
    shared = (x + y) ** 2
    f = Function("f", "Doc.", [arg], [Output("out", (2,), [shared * x, shared + 1])])
    text = f.render()
    assert "let y = v[1].sin();" in text
    assert text.count("x + y") == 1, text  # common subexpression bound once
    assert "let p0 = x + y;" in text and "p0 * p0" in text, text  # square of a bound base
    for keyword in (" if ", " for ", " while ", "Vec", "Box"):
        assert keyword not in text
