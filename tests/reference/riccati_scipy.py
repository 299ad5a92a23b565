#!/usr/bin/env python3
"""Reference Riccati solutions and LQR gains from scipy.linalg.

Writes crates/ballbot-core/tests/fixtures/riccati_scipy.json, read by
crates/ballbot-core/tests/control.rs. The ballbot's linearisation at the
upright is computed here from the SymPy derivation of codegen/ (the raw
Kane equations, differentiated by complex step), independently of the Rust
code. With --check, exits 1 if the checked-in file differs.

    .venv/bin/python tests/reference/riccati_scipy.py [--check]
"""

import sys

import numpy as np
import scipy
import scipy.linalg as sl
import sympy as sp
from scipy.signal import cont2discrete

from ballbot_codegen.fixture import DEFAULT_PARAMS
from ballbot_codegen.models import ballbot as model
from fixture_io import main

#: The thesis's 6 tilt/heading states (psi, psi_dot) of the 10-state model.
TILT_HEADING = [2, 3, 4, 7, 8, 9]


def ballbot_linearisation():
    """(A, B) of the default ballbot at rest, upright."""
    eq = model.derive()
    args = list(model.Q) + list(model.U) + list(model.TAU)
    params = {s: DEFAULT_PARAMS[str(s)] for s in model.PARAMS}
    f_m = sp.lambdify(args, eq.mass_matrix.xreplace(params), modules="numpy")
    f_f = sp.lambdify(args, eq.forcing.xreplace(params), modules="numpy")
    z = np.zeros(14)
    m = np.array(f_m(*z), dtype=float)
    h = 1e-30
    jac = np.zeros((5, 14))
    for j in range(14):
        v = z.astype(complex)
        v[j] += 1j * h
        jac[:, j] = np.array(f_f(*v), dtype=complex).ravel().imag / h
    sol = np.linalg.solve(m, jac)
    a = np.zeros((10, 10))
    a[:5, 5:] = np.eye(5)
    a[5:, :] = sol[:, :10]
    b = np.zeros((10, 4))
    b[5:, :] = sol[:, 10:]
    return a, b


def case(name, a, b, q, r, n=None, dt=0.01):
    ad, bd, *_ = cont2discrete((a, b, np.eye(len(a)), np.zeros_like(b)), dt, method="zoh")
    xc = sl.solve_continuous_are(a, b, q, r, s=n)
    xd = sl.solve_discrete_are(ad, bd, q, r, s=n)
    nt = np.zeros_like(b).T if n is None else n.T
    kc = np.linalg.solve(r, b.T @ xc + nt)
    kd = np.linalg.solve(r + bd.T @ xd @ bd, bd.T @ xd @ ad + nt)
    for acl in (a - b @ kc,):
        assert np.linalg.eigvals(acl).real.max() < 0
    assert np.abs(np.linalg.eigvals(ad - bd @ kd)).max() < 1
    lst = lambda m: np.asarray(m, dtype=float).tolist()  # noqa: E731
    return {
        "name": name, "a": lst(a), "b": lst(b), "q": lst(q), "r": lst(r),
        "n": None if n is None else lst(n), "dt": dt, "ad": lst(ad), "bd": lst(bd),
        "care": {"x": lst(xc), "k": lst(kc)}, "dare": {"x": lst(xd), "k": lst(kd)},
    }


def reference():
    a, b = ballbot_linearisation()
    idx = np.array(TILT_HEADING)
    cases = [
        case("ballbot_full", a, b, np.eye(10), np.eye(4)),
        case("ballbot_tilt_heading", a[np.ix_(idx, idx)], b[idx], np.eye(6), np.eye(4)),
        case("double_integrator", np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
             np.eye(2), np.eye(1), dt=0.1),
        case("unstable_2x2_cross", np.array([[1.0, 2.0], [-0.5, 0.3]]), np.array([[0.5], [1.0]]),
             np.diag([2.0, 1.0]), np.array([[0.7]]), n=np.array([[0.1], [0.2]]), dt=0.05),
    ]
    return {
        "description": "CARE/DARE solutions and LQR gains from scipy.linalg; ZOH pairs from "
                       "scipy.signal.cont2discrete. The ballbot cases use its linearisation at rest "
                       "with the default parameters, from the SymPy derivation.",
        "scipy_version": scipy.__version__,
        "cases": cases,
    }


#: How far a fresh run may be from the checked-in fixture (see fixture_io):
#: scipy's Riccati solvers run on OpenBLAS and LAPACK, whose kernels round
#: differently by CPU: 7.7e-13 of the largest entry between an AVX-512 Xeon
#: and an AVX2 EPYC.
RTOL = 1e-9

if __name__ == "__main__":
    sys.exit(main(__doc__, "riccati_scipy.json", reference, rtol=RTOL))
