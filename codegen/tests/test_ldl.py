"""The flat L D L^T solve: elimination order, zero work skipped, results
and breakdown, by evaluating the generated steps numerically."""

import itertools

import numpy as np
import pytest
import sympy as sp

from ballbot_codegen.ldl import Ldl, _eliminate, factor_output, fused_solve, nonzero_pattern
from ballbot_codegen.rust import Argument, Function, Output, Printer

N = 5
DENSE = set(itertools.product(range(N), repeat=2))
#: The balanced ballbot's pattern: M[3][4] = M[4][3] = 0.
BALANCED = DENSE - {(3, 4), (4, 3)}
#: An arrowhead with its hub at row 0: eliminating the hub first fills
#: everything, last fills nothing.
ARROW = {(i, i) for i in range(N)} | {(0, i) for i in range(N)} | {(i, 0) for i in range(N)}


def evaluate(steps, results, values):
    """The steps in numpy float64 arithmetic (NaN, not an error, on sqrt(-1))."""
    env = {str(k): np.float64(v) for k, v in values.items()}
    with np.errstate(all="ignore"):
        for sym, expr in steps:
            f = sp.lambdify(sorted(expr.free_symbols, key=str), expr, modules=[{"Min": np.minimum}, "numpy"])
            env[str(sym)] = np.float64(f(*(env[str(s)] for s in sorted(expr.free_symbols, key=str))))
    return [env[str(r)] for r in results]


def spd(pattern, seed):
    rng = np.random.default_rng(seed)
    a = np.zeros((N, N))
    for i, j in pattern:
        if i < j:
            a[i, j] = a[j, i] = rng.uniform(-1, 1)
    return a + np.diag(rng.uniform(N, 2 * N, N))  # diagonally dominant


def solve_numerically(pattern, a, b):
    ldl = Ldl(N, pattern)
    m = [sp.Symbol(f"a_{i}_{j}") for i in range(N) for j in range(N)]
    exprs, then = fused_solve(ldl, [m[N * i + j] if (i, j) in pattern else 0 for i in range(N) for j in range(N)],
                              [sp.Symbol(f"b_{i}") for i in range(N)])
    steps, x = then(exprs)
    values = {f"a_{i}_{j}": a[i, j] for i in range(N) for j in range(N)} | {f"b_{i}": b[i] for i in range(N)}
    return evaluate(steps, x, values)


def test_order_keeps_zeros_and_minimises_operations():
    dense, balanced, arrow = Ldl(N, DENSE), Ldl(N, BALANCED), Ldl(N, ARROW)
    assert len(dense.lower) == 10 and dense.order == tuple(range(N))
    assert (3, 4) not in balanced.lower and (4, 3) not in balanced.lower
    assert balanced.ops < dense.ops
    # The hub eliminated first fills every entry; the order chosen, none.
    assert len(_eliminate(tuple(range(N)), ARROW)[0]) == 10
    assert len(arrow.lower) == N - 1 and arrow.roots == [arrow.order[-1]]


@pytest.mark.parametrize("pattern", [DENSE, BALANCED, ARROW], ids=["dense", "balanced", "arrow"])
def test_solution_matches_numpy(pattern):
    for seed in range(5):
        a = spd(pattern, seed)
        b = np.random.default_rng(100 + seed).uniform(-1, 1, N)
        x = solve_numerically(pattern, a, b)
        assert np.allclose(x, np.linalg.solve(a, b), rtol=1e-13, atol=0)


@pytest.mark.parametrize("pattern", [DENSE, BALANCED, ARROW], ids=["dense", "balanced", "arrow"])
def test_not_positive_definite_gives_no_finite_entry(pattern):
    b = np.ones(N)
    for j in range(N):
        for diag in (-1.0, 0.0):
            a = spd(pattern, j)
            a[j, j] = diag
            x = solve_numerically(pattern, a, b)
            assert not any(np.isfinite(x)), (j, diag, x)


def test_factor_reads_each_entry_once_and_stores_the_pattern():
    ldl = Ldl(N, BALANCED)
    seen = []
    ldl.factor(lambda i, j: seen.append((i, j)) or sp.Symbol(f"m_{i}_{j}"))
    assert len(seen) == len(set(seen)) == (len(BALANCED) + N) // 2
    out = factor_output(ldl)
    assert out[N * 3 + 4] == 0 and out[N * 4 + 3] == 0


def test_pattern_rejects_an_asymmetric_matrix():
    x = sp.Symbol("x")
    m = [1, x, 0, 1]
    with pytest.raises(AssertionError, match="not symmetric"):
        nonzero_pattern(m, 2)
    assert nonzero_pattern([1, 0, 0, x], 2) == {(0, 0), (1, 1)}


def test_rendered_solve_prints_the_breakdown_check_and_operations():
    ldl = Ldl(2, {(0, 0), (0, 1), (1, 0), (1, 1)})
    m = [sp.Symbol(f"m{i}") for i in range(4)]
    arg = Argument("m", "[T; 4]", [(s, i, "value") for i, s in enumerate(m)])
    b = sp.symbols("b0 b1")
    barg = Argument("b", "[T; 2]", [(s, i, "value") for i, s in enumerate(b)])
    exprs, then = fused_solve(ldl, [m[0], m[1], m[1], m[3]], list(b))
    f = Function("solve2", "Doc.", [arg, barg], [Output("in", (len(exprs),), exprs)],
                 then=then, returns=[Output("x", (2,), [])])
    text = f.render()
    assert "let nan_unless_pd = s_min - s_min;" in text, text
    assert "let d_min = d_0.min(d_1);" in text, text
    assert text.count("T::one() /") == 2, text  # one division per pivot
    assert "/// Operations: " in text and "[x_0, x_1]" in text
    assert Printer({})(sp.Integer(0)) == "T::lit(0.0)"


def test_a_known_reciprocal_saves_the_division_of_its_pivot():
    plain, known = Ldl(N, BALANCED), Ldl(N, BALANCED, known=[4])
    assert known.ops == plain.ops and known.known == {4}
    assert not any(i == 4 for i, _ in known.lower)  # no earlier row updates row 4
    cached = sp.Symbol("k_inv")
    steps = known.factor(lambda i, j: sp.Symbol(f"m_{i}_{j}"), lambda j: cached)
    divisions = [str(s) for s, v in steps if any(p.exp == -1 for p in v.atoms(sp.Pow))]
    assert (known.r(4), cached) in steps and "r_4" not in divisions
    assert len(divisions) == N - 1
