"""A flat `L D L^T` solve of a symmetric positive definite matrix whose zero
pattern is known when the code is generated.

The elimination runs in the order (a permutation of the rows, all of them
tried: meant for the models' 3 x 3 and 5 x 5 matrices) that needs the
fewest operations, which keeps the zeros that order preserves; a product with
an entry that is zero in that pattern is never formed. Each pivot `d_j` costs
one division, its reciprocal `r_j = 1 / d_j`; everything else multiplies.

Breakdown: for a matrix that is not positive definite some pivot is not
positive. Then `sqrt(min_j d_j)` is NaN (or 0 for a zero pivot, whose
reciprocal is already infinite), and `s - s` folded into the reciprocal of
every root of the elimination forest makes every solution entry non-finite:
each entry depends on the root of its tree in the back substitution.
"""

from __future__ import annotations

import itertools

import sympy as sp

from .rust import Argument, Function, Output


def _eliminate(order, nonzero):
    """The structure of the factor in elimination order `order`.

    `nonzero`: the set of `(i, j)` (either order) of the entries that are not
    zero. Returns the entries of `L` (`(i, j)`, `i` eliminated after `j`) and
    the operation count of factor and solve."""
    pos = {v: p for p, v in enumerate(order)}
    adj = {v: {u for u in order if u != v and ((u, v) in nonzero or (v, u) in nonzero)} for v in order}
    lower = set()
    for v in order:  # symbolic elimination: v's later neighbours form a clique
        later = [u for u in adj[v] if pos[u] > pos[v]]
        lower |= {(u, v) for u in later}
        for a, b in itertools.combinations(later, 2):
            adj[a].add(b)
            adj[b].add(a)
    cols = {v: [u for u in order if (u, v) in lower] for v in order}
    rows = {v: [u for u in order if (v, u) in lower] for v in order}
    # W[i][j] and d_j: one multiply and one subtract per earlier column both
    # rows share; L = W r: one multiply; r: one division; forward and back
    # substitution: two operations per entry of L, and z = y r.
    ops = 0
    for (i, j) in lower:
        ops += 2 * sum(1 for k in rows[j] if (i, k) in lower) + 1
    ops += sum(2 * len(rows[j]) + 1 for j in order)
    ops += 4 * len(lower) + len(order)
    return lower, ops


class Ldl:
    """`A = L D L^T` of an `n x n` matrix with the given nonzero entries."""

    def __init__(self, n: int, nonzero, known=()):
        """`known`: the rows whose diagonal entry has a reciprocal known in
        advance (a parameter-only entry, whose reciprocal is cached). Such a
        pivot that no earlier row updates costs no division, and the order
        chosen makes the most of that among those of fewest operations."""
        self.n = n
        nonzero = set(nonzero)
        best = None
        for order in itertools.permutations(range(n)):
            lower, ops = _eliminate(order, nonzero)
            free = sum(1 for j in known if not any(i == j for i, _ in lower))
            if best is None or (ops - free, -free) < (best[2] - best[3], -best[3]):
                best = (order, lower, ops, free)
        self.order, self.lower, self.ops, _ = best
        self.known = {j for j in known if not any(i == j for i, _ in self.lower)}
        self.nonzero = nonzero
        pos = {v: p for p, v in enumerate(self.order)}
        self.pos = pos
        # Roots of the elimination forest: no later row below them.
        self.roots = [j for j in self.order if not any(jj == j for _, jj in self.lower)]

    def l(self, i, j):
        return sp.Symbol(f"l_{i}_{j}", real=True)

    def r(self, j):
        """`1 / d_j`; at a root of the elimination forest, checked for breakdown."""
        return sp.Symbol(f"r_{j}", real=True)

    def _shared(self, i, j):
        """Earlier columns `k` with both `L[i][k]` and `L[j][k]` present."""
        return [k for k in self.order[:self.pos[j]] if (i, k) in self.lower and (j, k) in self.lower]

    def factor(self, a, reciprocal=None):
        """Steps `(symbol, expression)` computing `L` (`l_i_j`) and the
        reciprocal pivots (`r_j`) from `a(i, j)`, the expression of entry
        `(i, j)` (each read once); `reciprocal(j)`, if given, is the known
        `1 / a(j, j)` of each pivot in `known` that no earlier row updates."""
        steps, w, pivots = [], {}, []

        def update(i, j):
            return sp.Add(*(self.l(i, k) * w[(j, k)] for k in self._shared(i, j)))

        for j in self.order:
            d = sp.Symbol(f"d_{j}", real=True)
            steps.append((d, a(j, j) - update(j, j)))
            pivots.append(d)
            if j not in self.roots:
                known = reciprocal is not None and j in self.known
                steps.append((self.r(j), reciprocal(j) if known else 1 / d))
            for i in self.order[self.pos[j] + 1:]:
                if (i, j) in self.lower:
                    w[(i, j)] = sp.Symbol(f"w_{i}_{j}", real=True)
                    steps.append((w[(i, j)], a(i, j) - update(i, j)))
                    steps.append((self.l(i, j), w[(i, j)] * self.r(j)))
        smallest, root, check = sp.symbols("d_min s_min nan_unless_pd", real=True)
        steps += [(smallest, sp.Min(*pivots)), (root, sp.sqrt(smallest)),
                  (check, sp.Add(root, -root, evaluate=False))]
        for j in self.roots:
            steps.append((self.r(j), check + 1 / sp.Symbol(f"d_{j}", real=True)))
        return steps

    def solve(self, b, l=None, r=None):
        """Steps and the solution of `L D L^T x = b` for the expressions `b`;
        `l(i, j)` and `r(j)` name the factor (the symbols of `factor` unless given)."""
        l = l or self.l
        r = r or self.r
        steps, y, x = [], {}, {}
        for i in self.order:
            y[i] = sp.Symbol(f"y_{i}", real=True)
            steps.append((y[i], b[i] - sp.Add(*(l(i, k) * y[k] for k in self.order if (i, k) in self.lower))))
        for i in reversed(self.order):
            x[i] = sp.Symbol(f"x_{i}", real=True)
            later = [k for k in self.order if (k, i) in self.lower]
            steps.append((x[i], y[i] * r(i) - sp.Add(*(l(k, i) * x[k] for k in later))))
        return steps, [x[i] for i in range(self.n)]


def nonzero_pattern(matrix, n):
    """The nonzero entries `(i, j)` of the flat, row-major `n x n` `matrix`;
    stops unless it is symmetric entry by entry."""
    for i in range(n):
        for j in range(i):
            a, b = sp.sympify(matrix[n * i + j]), sp.sympify(matrix[n * j + i])
            if a != b and sp.expand(a - b) != 0:
                raise AssertionError(f"the matrix is not symmetric at ({i}, {j})")
    return {(i, j) for i in range(n) for j in range(n) if sp.sympify(matrix[n * i + j]) != 0}


def fused_solve(ldl, matrix, rhs, reciprocal=None):
    """For a `Function` solving `matrix x = rhs`: its `outputs` (the entries
    of `matrix` the factor reads, then `rhs`: one set of common
    subexpressions) and its `then` (the factor, with the known reciprocals
    `reciprocal(j)`, and the solve)."""
    n = ldl.n
    # The entry (i, j) with i eliminated after j, of each nonzero pair.
    entries = sorted((i, j) for (i, j) in ldl.nonzero if ldl.pos[i] >= ldl.pos[j])

    def then(reduced):
        value = dict(zip(entries, reduced))
        steps = ldl.factor(lambda i, j: value.get((i, j), sp.Integer(0)), reciprocal)
        solve_steps, x = ldl.solve(reduced[len(entries):])
        return steps + solve_steps, x

    return [matrix[n * i + j] for i, j in entries] + list(rhs), then


def factor_output(ldl):
    """The factor as an `n x n` array: `L[i][j]` where row `i` is eliminated
    after `j`, `1 / d_j` on the diagonal, zero elsewhere (flat, row-major)."""
    n = ldl.n
    return [ldl.r(i) if i == j else ldl.l(i, j) if (i, j) in ldl.lower else sp.Integer(0)
            for i in range(n) for j in range(n)]


def factor_functions(ldl, source, suffix="", doc=""):
    """`ldl{suffix}` (the factor of the mass matrix `M` that the generated
    function `source` returns) and `ldl_solve{suffix}` (a solve with it), for
    right-hand sides that are not known when the code is generated; `doc` is
    appended to each doc comment."""
    n = ldl.n
    lower = sorted(ldl.lower)
    entries = sorted((i, j) for (i, j) in ldl.nonzero if ldl.pos[i] >= ldl.pos[j])
    m_sym = {e: sp.Symbol(f"m_{e[0]}_{e[1]}", real=True) for e in entries}
    b_sym = [sp.Symbol(f"b_{i}", real=True) for i in range(n)]
    mat = f"[[T; {n}]; {n}]"
    order = ", ".join(str(i) for i in ldl.order)

    def factor_steps(reduced):
        value = dict(zip(entries, reduced))
        return ldl.factor(lambda i, j: value.get((i, j), sp.Integer(0))), factor_output(ldl)

    factor = Function(
        "ldl" + suffix,
        f"`M = L D L^T` of the mass matrix `M` of [`{source}`], its rows\n"
        f"eliminated in the order {order}: entry `[i][j]` is `L[i][j]` where row\n"
        "`i` comes after row `j`, the diagonal holds `1 / D`, and the rest is zero.\n"
        "Reads only the entries of `M` that are not zero in its pattern, each once.\n"
        "Non-finite if `M` is not positive definite." + doc,
        [Argument("m", mat, [(m_sym[e], e, "value") for e in entries])],
        [Output("M", (len(entries),), [m_sym[e] for e in entries])],
        then=factor_steps,
        returns=[Output("the factor", (n, n), [])],
    )
    known = [ldl.l(i, j) for i, j in lower] + [ldl.r(j) for j in range(n)]
    solve_steps, x = ldl.solve(b_sym)
    solve = Function(
        "ldl_solve" + suffix,
        f"Solves `M x = b` with the factor `f` of `M` from [`ldl{suffix}`]." + doc,
        [Argument("f", mat, [(ldl.l(i, j), (i, j), "value") for i, j in lower]
                  + [(ldl.r(j), (j, j), "value") for j in range(n)]),
         Argument("b", f"[T; {n}]", [(b, i, "value") for i, b in enumerate(b_sym)])],
        [Output("f and b", (len(known) + n,), known + b_sym)],
        then=lambda _: (solve_steps, x),
        returns=[Output("`x`", (n,), [])],
    )
    return [factor, solve]
