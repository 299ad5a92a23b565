#!/usr/bin/env python3
"""Reference step counts of scipy's RK45 on one period of the Arenstorf orbit.

Writes crates/ballbot-core/tests/fixtures/arenstorf_scipy.json, read by
crates/ballbot-core/tests/integrators.rs to check that the Rust Dopri5 takes a
comparable number of steps. With --check, exits 1 if the checked-in file
differs from a fresh run instead of writing it.

    .venv/bin/python tests/reference/arenstorf_scipy.py [--check]
"""

import sys

import numpy as np
import scipy
from scipy.integrate import solve_ivp

from fixture_io import main

MU = 0.012277471
X0 = [0.994, 0.0, 0.0, -2.00158510637908252240537862224]
PERIOD = 17.0652165601579625588917206249
TOLERANCES = [1e-7, 1e-10]


def arenstorf(_t, x):
    """Restricted three-body problem (Hairer, Norsett & Wanner, eq. II.0.1)."""
    y1, y2, v1, v2 = x
    mu_ = 1.0 - MU
    d1 = ((y1 + MU) ** 2 + y2**2) ** 1.5
    d2 = ((y1 - mu_) ** 2 + y2**2) ** 1.5
    a1 = y1 + 2.0 * v2 - mu_ * (y1 + MU) / d1 - MU * (y1 - mu_) / d2
    a2 = y2 - 2.0 * v1 - mu_ * y2 / d1 - MU * y2 / d2
    return np.array([v1, v2, a1, a2])


def reference():
    cases = []
    for tol in TOLERANCES:
        sol = solve_ivp(arenstorf, (0.0, PERIOD), X0, method="RK45", rtol=tol, atol=tol)
        assert sol.success, sol.message
        cases.append(
            {
                "rtol": tol,
                "atol": tol,
                "nfev": int(sol.nfev),
                "steps": len(sol.t) - 1,
                "x_end": [float(v) for v in sol.y[:, -1]],
            }
        )
    return {
        "problem": "Arenstorf orbit, one period, scipy.integrate.solve_ivp(method='RK45')",
        "mu": MU,
        "x0": X0,
        "period": PERIOD,
        "scipy_version": scipy.__version__,
        "cases": cases,
    }


#: How far a fresh run may be from the checked-in fixture (see fixture_io):
#: scipy's RK45 sums its stages through OpenBLAS, whose kernels round
#: differently by CPU, and one period of the orbit magnifies that rounding
#: to 7.6e-11 of the state between an AVX-512 Xeon and an AVX2 EPYC (the
#: step and evaluation counts stay equal, and must).
RTOL = 1e-8

if __name__ == "__main__":
    sys.exit(main(__doc__, "arenstorf_scipy.json", reference, rtol=RTOL))
