"""Emits SymPy expressions as flat, allocation-free Rust.

The printer is the project's own: SymPy's Rust printer writes integer
literals that do not compile in generic float code (SymPy issue 25173), so
every number here becomes `T::lit(<f64>)` with an exactly rounded value.
Each function is one straight-line block: common subexpressions become
`let` bindings, outputs are array literals, no branches, no allocation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

from .canonical import TrigPoly


def float_literal(value) -> str:
    """A Rust f64 literal that round-trips `value` (a SymPy number)."""
    if isinstance(value, sp.Rational):
        f = float(Fraction(int(value.p), int(value.q)))
    else:
        f = float(value)
    text = repr(f)
    if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
        text += ".0"
    if not (text[0].isdigit() or text[0] == "-"):
        raise ValueError(f"non-finite literal {value}")
    return text


class Printer:
    """Prints expressions over named symbols as Rust generic over `T: Real`."""

    def __init__(self, names: dict):
        self.names = names  # Symbol -> Rust expression text

    def lit(self, value) -> str:
        text = float_literal(value)
        return f"T::lit({text})"

    def __call__(self, e) -> str:
        return self.expr(e)

    def atom(self, e) -> str:
        """Prints `e` so that it binds tighter than `*` and `/`."""
        text = self.expr(e)
        if isinstance(e, (sp.Symbol, sp.Function)) or (e.is_Number and e >= 0):
            return text
        return f"({text})"

    def expr(self, e) -> str:
        if isinstance(e, sp.Symbol):
            return self.names[e]
        if e.is_Number:
            if e < 0:
                return f"-{self.lit(-e)}"
            return self.lit(e)
        if isinstance(e, sp.Add):
            terms = list(e.as_ordered_terms())
            terms.sort(key=lambda t: t.could_extract_minus_sign())
            out = self.expr(terms[0]) if not terms[0].could_extract_minus_sign() else None
            if out is None:
                out = "-" + self.atom(-terms[0])
            for t in terms[1:]:
                if t.could_extract_minus_sign():
                    out += " - " + self.mul_operand(-t)
                else:
                    out += " + " + self.mul_operand(t)
            return out
        if isinstance(e, sp.Mul):
            coeff, factors = e.as_coeff_mul()
            if coeff < 0:
                return "-" + self.atom(sp.Mul(-coeff, *factors))
            num, den = [], []
            if coeff != 1:
                if coeff.q != 1:
                    den.append(self.lit(coeff.q))
                if coeff.p != 1:
                    num.append(self.lit(coeff.p))
            for f in factors:
                if isinstance(f, sp.Pow) and f.exp.is_Integer and f.exp < 0:
                    den.append(self.atom(f.base**-f.exp))
                else:
                    num.append(self.atom(f))
            text = " * ".join(num) if num else "T::one()"
            if den:
                text += " / " + (den[0] if len(den) == 1 else "(" + " * ".join(den) + ")")
            return text
        if isinstance(e, sp.Pow):
            base, exp = e.base, e.exp
            if exp == sp.Rational(1, 2):
                return f"{self.atom(base)}.sqrt()"
            if exp.is_Integer and exp > 0:
                b = self.atom(base)
                return " * ".join([b] * int(exp))
            if exp.is_Integer and exp < 0:
                return f"T::one() / {self.atom(base**-exp)}"
            raise ValueError(f"unsupported power {e}")
        if isinstance(e, sp.sin):
            return f"{self.atom(e.args[0])}.sin()"
        if isinstance(e, sp.cos):
            return f"{self.atom(e.args[0])}.cos()"
        if isinstance(e, sp.Min):
            return ".min(".join(self.atom(a) for a in e.args) + ")" * (len(e.args) - 1)
        raise ValueError(f"cannot print {type(e).__name__}: {e}")

    def mul_operand(self, e) -> str:
        text = self.expr(e)
        return f"({text})" if isinstance(e, sp.Add) else text


def shape_literal(values: list[str], shape: tuple) -> str:
    """Nests a flat, row-major list of element texts as Rust array literals."""
    if not shape:
        return values[0]
    if len(shape) == 1:
        return "[" + ", ".join(values) + "]"
    step = len(values) // int(shape[0])
    inner = [shape_literal(values[i:i + step], shape[1:]) for i in range(0, len(values), step)]
    return "[\n        " + ",\n        ".join(inner) + ",\n    ]"


def rust_type(shape: tuple) -> str:
    t = "T"
    for n in reversed(shape):
        t = f"[{t}; {n}]"
    return t


@dataclass
class Argument:
    """A function argument: a Rust array and the symbols bound to its entries."""

    name: str
    rust_type: str
    #: (symbol, element index, kind): kind "value", "sin" or "cos"; the index
    #: of an entry of a nested array is a tuple.
    bindings: list

    def element(self, index) -> str:
        return self.name + "".join(f"[{i}]" for i in (index if isinstance(index, tuple) else (index,)))


@dataclass
class Output:
    """One returned value: its shape and its flat, row-major expressions."""

    doc: str
    shape: tuple
    exprs: list


@dataclass
class Function:
    """One generated function: doc, arguments and one or more outputs."""

    name: str
    doc: str
    args: list
    outputs: list  # of Output; more than one is returned as a tuple
    extra_names: dict = field(default_factory=dict)
    #: Named values computed from the arguments before the body: (symbol, expression).
    derived: list = field(default_factory=list)
    #: The inlining attribute.
    inline: str = "#[inline]"
    #: Straight-line code after the common subexpressions of `outputs`: a
    #: function of their reduced expressions returning `(steps, results)`,
    #: steps `(symbol, expression)` bound in order and the results returned
    #: as `returns` describes (for example a linear solve with them).
    then: object = None
    returns: list = None

    def render(self) -> str:
        names = dict(self.extra_names)
        flat = [e for o in self.outputs for e in o.exprs]
        replacements, reduced = sp.cse(
            flat, symbols=sp.numbered_symbols("t", real=True), optimizations="basic", order="canonical"
        )
        replacements, reduced = _hoist_power_bases(replacements, reduced)
        outputs, steps = self.outputs, []
        if self.then is not None:
            steps, reduced = self.then(reduced)
            outputs = self.returns
        used = set().union(*(sp.sympify(e).free_symbols for e in flat + [v for _, v in steps]))
        derived = []  # those the outputs need, in dependency order
        for sym, value in reversed(self.derived):
            if sym in used:
                derived.insert(0, (sym, value))
                used |= sp.sympify(value).free_symbols
        unused = [a.name for a in self.args if not any(s in used for s, _, _ in a.bindings)]
        if unused:
            raise ValueError(f"{self.name}: arguments {unused} are not used")
        prelude = []
        for arg in self.args:
            used_bindings = [(sym, index, kind) for sym, index, kind in arg.bindings if sym in used]
            # A sine and cosine of the same entry come from one `sin_cos` call.
            trig = {(index, kind): sym for sym, index, kind in used_bindings if kind != "value"}
            for sym, index, kind in used_bindings:
                names[sym] = str(sym)
                if kind == "value":
                    prelude.append(f"    let {sym} = {arg.element(index)};")
                elif (index, "sin") in trig and (index, "cos") in trig:
                    if kind == "sin":
                        cos = trig[(index, "cos")]
                        prelude.append(f"    let ({sym}, {cos}) = {arg.element(index)}.sin_cos();")
                else:
                    prelude.append(f"    let {sym} = {arg.element(index)}.{kind}();")
        printer = Printer(names)
        for sym, value in derived:
            prelude.append(f"    let {sym} = {printer(value)};")
            names[sym] = str(sym)
        body = []
        replacements = replacements + steps
        for sym, value in replacements:
            names[sym] = str(sym)
            body.append(f"    let {sym} = {printer(value)};")
        ops = sum(sp.count_ops(v) for _, v in derived + replacements) + sum(sp.count_ops(v) for v in reduced)
        results, types, start = [], [], 0
        for o in outputs:
            n = len(o.exprs) if o.exprs else math.prod(o.shape)
            results.append(shape_literal([printer(v) for v in reduced[start:start + n]], o.shape))
            types.append(rust_type(o.shape))
            start += n
        if len(results) == 1:
            ret_type, result = types[0], results[0]
        else:
            ret_type, result = "(" + ", ".join(types) + ")", "(" + ", ".join(results) + ")"
        arg_list = ", ".join(f"{a.name}: &{a.rust_type}" for a in self.args)
        doc_lines = self.doc.strip().splitlines()
        if len(outputs) > 1:
            doc_lines += ["", "Returns:"] + [f"- {o.doc}" for o in outputs]
        doc = "\n".join(f"/// {line}".rstrip() for line in doc_lines)
        return (
            f"{doc}\n///\n/// Operations: {ops} ({len(replacements)} intermediate terms).\n"
            f"{self.inline}\npub fn {self.name}<T: Real>({arg_list}) -> {ret_type} {{\n"
            + "".join(line + "\n" for line in prelude + body)
            + f"    {result}\n}}\n"
        )


def _hoist_power_bases(replacements, reduced):
    """Binds every compound base of an integer power to its own symbol, so
    that `(a + b)^2` is computed as `t * t` with `t = a + b` once."""
    fresh = sp.numbered_symbols("p", real=True)
    bound: dict = {}
    out = []

    def rewrite(e):
        def visit(node):
            if isinstance(node, sp.Pow) and node.exp.is_Integer and not isinstance(node.base, sp.Symbol):
                base = visit(node.base)
                if base not in bound:
                    bound[base] = next(fresh)
                    out.append((bound[base], base))
                return sp.Pow(bound[base], node.exp, evaluate=False)
            if node.args and not node.is_Atom:
                return node.func(*[visit(a) for a in node.args], evaluate=False)
            return node
        return visit(e)

    for sym, value in replacements:
        value = rewrite(value)
        out.append((sym, value))
    return out, [rewrite(e) for e in reduced]


class ParameterCache:
    """Collects parameter-only coefficients into one array computed once."""

    def __init__(self, param_symbols, param_angles, extra=()):
        self.params = tuple(param_symbols)
        self.param_angles = tuple(param_angles)
        self.extra = list(extra)  # further arguments: (name, Rust type, symbols)
        self.entries: list = []
        self.index: dict = {}
        self.symbols: list = []

    def slot(self, coef):
        """A symbol (or number) standing for the parameter expression `coef`."""
        coef = sp.sympify(coef)
        if coef.is_Number:
            return coef
        if coef.could_extract_minus_sign():
            return -self.slot(-coef)
        if coef not in self.index:
            sym = sp.Symbol(f"k_{len(self.entries)}", real=True)
            self.index[coef] = sym
            self.entries.append(coef)
            self.symbols.append(sym)
        return self.index[coef]

    def value(self, expr):
        """`expr` over cache symbols as the parameter expression it stands for."""
        return sp.sympify(expr).subs(dict(zip(self.symbols, self.entries)), simultaneous=True)

    def names(self) -> dict:
        return {s: f"k[{i}]" for i, s in enumerate(self.symbols)}

    def expr(self, poly: TrigPoly):
        """The state expression of `poly` with its coefficients cached."""
        return sp.Add(*(self.slot(c) * poly.monomial_expr(m) for m, c in sorted(poly.terms.items())))

    def function(self, param_array: str, trig_names: dict) -> Function:
        """The `cache` function: every entry from the parameter array."""
        bindings = [(p, i, "value") for i, p in enumerate(self.params)]
        bindings += [(s, self.params.index(a), kind) for (s, kind), a in trig_names.items()]
        args = [Argument("p", "[T; PARAM_LEN]", bindings)]
        args += [Argument(name, ty, [(s, i, "value") for i, s in enumerate(syms)]) for name, ty, syms in self.extra]
        return Function(
            name="cache",
            doc=f"Parameter-only terms, computed once per parameter set (`{param_array}` order).",
            args=args,
            outputs=[Output("cache", ("CACHE_LEN",), list(self.entries))],
        )
