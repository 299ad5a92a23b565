"""The wheel-set summation of the emitter: one generic wheel, summed over any
set through its moments turned by the heading."""

import math
import random

import pytest
import sympy as sp

from ballbot_codegen import emit_ballbot as emit
from ballbot_codegen.canonical import TrigPoly
from ballbot_codegen.models import ballbot as model

PSI_Z = model.Q[4]


def rotated_moments(azimuths, heading):
    """The values of emit.ROTATED for a wheel set at `heading` (rad)."""
    phi = [b + heading for b in azimuths]
    n = len(phi)
    return {
        emit.r_c: sum(map(math.cos, phi)), emit.r_s: sum(map(math.sin, phi)),
        emit.d_cc: sum(math.cos(p) ** 2 for p in phi) - n / 2, emit.r_sc: sum(math.sin(p) * math.cos(p) for p in phi),
        model.n_w: n,
    }


def test_a_heading_free_term_sums_to_its_rotated_moments():
    """sum_i f(beta_i + psi_z) for a term of degree 2, written in beta and psi_z."""
    x_dot, psi_x = model.U[0], model.Q[2]
    term = (sp.cos(model.beta + PSI_Z) ** 2 * x_dot + sp.sin(model.beta + PSI_Z) * sp.cos(psi_x)
            - 3 * sp.cos(model.beta + PSI_Z) * sp.sin(model.beta + PSI_Z))
    summed = emit.wheel_set_sum(TrigPoly.from_expr(emit.WHEEL_GENS, sp.expand(sp.expand_trig(term)))).to_expr()
    rng = random.Random(4)
    for azimuths in ([0.3, 2.0, 4.1], [1.0, 1.5, 2.5, 5.0, 6.0]):
        heading, xd, px = rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(-1, 1)
        direct = sum(float(term.subs({model.beta: b, PSI_Z: heading, x_dot: xd, psi_x: px})) for b in azimuths)
        values = rotated_moments(azimuths, heading)
        values.update({x_dot: xd, psi_x: px})
        assert float(summed.subs(values)) == pytest.approx(direct, rel=1e-12)


def test_terms_of_higher_degree_in_the_azimuth_are_refused():
    cubic = TrigPoly.from_expr(emit.WHEEL_GENS, sp.cos(model.beta) ** 3 * model.U[0])
    with pytest.raises(AssertionError, match="degree"):
        emit.wheel_set_sum(cubic)


@pytest.fixture(scope="module")
def generic():
    return model.derive_generic()


def test_wheel_terms_depend_on_azimuth_and_heading_only_through_their_sum(generic):
    """The premise of the rotated moments, on the derived wheel: its mass
    matrix and forcing at (psi_z, beta) equal those at (psi_z + beta, 0)."""
    args = list(model.PARAMS) + [model.beta] + list(model.Q) + list(model.U)
    f = sp.lambdify(args, list(generic.wheel.mass_matrix) + list(generic.wheel.forcing), modules="math")
    rng = random.Random(5)
    for _ in range(5):
        p = [rng.uniform(0.1, 1.0) for _ in model.PARAMS]
        beta, q, u = rng.uniform(-3, 3), [rng.uniform(-1, 1) for _ in model.Q], [rng.uniform(-2, 2) for _ in model.U]
        turned = q[:4] + [q[4] + beta]
        a, b = f(*p, beta, *q, *u), f(*p, 0.0, *turned, *u)
        scale = max(map(abs, a))
        assert max(abs(x - y) for x, y in zip(a, b)) <= 1e-12 * scale
