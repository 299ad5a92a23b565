"""The two-wheeled cart of docs/cart-model.md, by Lagrange's equations.

Generalised coordinates q = (alpha, x, y): the heading and the position of
the axle centre in the world; speeds u = q_dot. The cart is one rigid body
whose centre of mass sits at (c_x, c_y) in the cart frame, so its position
in the world is R = A(q) (c_x, c_y, 1) with A(q) the cart frame's
homogeneous transform. The floor is level: the Lagrangian is the kinetic
energy T = m |R_dot|^2 / 2 + I alpha_dot^2 / 2 (I about the vertical axis
through the centre of mass).

Wheel i pushes the cart with tau_i / r along the cart's x axis at its
contact point; the generalised forces (torques and friction) follow from
the virtual power of those forces, not from a hand-written E(q).

Two contact models share these equations:

- free: the three coordinates are independent, M q_ddot = F.
- no_slip: the wheels do not slide along the axle, A(q) q_dot = 0 with
  A = (0, -sin a, cos a). The constraint is ideal: its force A^T lambda
  (lambda the lateral force at the axle centre, N) enters the unconstrained
  Lagrange equations, M q_ddot = F + A^T lambda, with A q_ddot = beta its
  time derivative. Substituting the constraint into the Lagrangian instead
  would drop the m c_x alpha_dot v coupling (the tests show it).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..canonical import Generators, TrigPoly
from ..params import CART

#: Parameter symbols, in the order of the Rust `CartParams::to_array`:
#: mass (kg), yaw inertia about the centre of mass (kg m^2), centre of mass
#: in the cart frame (m), half track (m), wheel radius (m), viscous wheel
#: friction (N m s/rad, per wheel), viscous yaw friction (N m s/rad).
PARAMS = tuple(sp.symbols(CART.symbols, real=True))
(m, I, c_x, c_y, l, r, b_w, b_a) = PARAMS

#: Generalised coordinates q = (alpha, x, y) and speeds u = q_dot.
Q = sp.symbols("alpha x y", real=True)
U = sp.symbols("alpha_dot x_dot y_dot", real=True)
#: Wheel torques (N m): wheel 1 on the right, wheel 2 on the left.
TAU = sp.symbols("tau_1 tau_2", real=True)

#: Wheel contact points in the cart frame (m): wheel 1 at (0, -l), wheel 2 at (0, +l).
WHEEL_POINTS = ((sp.Integer(0), -l), (sp.Integer(0), l))

#: The variables the equations are polynomial in (alpha through sin/cos).
GENS = Generators(angles=Q[:1], linear=U + TAU, param_angles=())


def transform(q=Q) -> sp.Matrix:
    """A(q): homogeneous coordinates in the cart frame to the world frame."""
    a, x, y = q
    return sp.Matrix([[sp.cos(a), -sp.sin(a), x], [sp.sin(a), sp.cos(a), y], [0, 0, 1]])


def world_point(px, py) -> sp.Matrix:
    """A point fixed in the cart at (px, py), in world coordinates (3 x 1, homogeneous)."""
    return transform() * sp.Matrix([px, py, 1])


def point_velocity(p: sp.Matrix) -> sp.Matrix:
    """d/dt of a world point that depends on q only (homogeneous, last entry 0)."""
    return p.jacobian(Q) * sp.Matrix(U)


def heading() -> sp.Matrix:
    """The cart's x axis in the world (homogeneous direction)."""
    return transform() * sp.Matrix([1, 0, 0])


def lateral() -> sp.Matrix:
    """The cart's y axis (along the axle) in the world (homogeneous direction)."""
    return transform() * sp.Matrix([0, 1, 0])


def time_derivative(expr):
    """d/dt of an expression in (q, u) along q_dot = u, without u_dot terms."""
    expr = sp.Matrix(expr)
    return expr.jacobian(Q) * sp.Matrix(U)


def reduce(expr):
    """The canonical expression (sin^2 = 1 - cos^2, expanded)."""
    return TrigPoly.from_expr(GENS, expr).to_expr()


def constant(expr, what: str):
    """`expr` reduced; raises unless it depends on the parameters only."""
    value = sp.factor(reduce(expr))
    if value.free_symbols & (set(GENS.angles) | set(GENS.linear) | set(Q)):
        raise AssertionError(f"{what} depends on the state: {value}")
    return value


@dataclass
class Equations:
    """Lagrange's equations M q_ddot + C q_dot = E tau + Q_f, and what the core
    emits, as they come out of the derivation (not yet reduced)."""

    mass_matrix: sp.Matrix  # M(q), 3 x 3
    velocity_terms: sp.Matrix  # C(q, q_dot) q_dot
    input_matrix: sp.Matrix  # E(q) = dQ/dtau, 3 x 2
    friction_force: sp.Matrix  # Q_f(q, q_dot), generalised viscous friction
    kinetic_energy: sp.Expr
    wheel_speeds: sp.Matrix  # rolling rates of the wheels (rad/s)
    constraint: sp.Matrix  # A(q), 1 x 3: lateral velocity of the axle centre = A q_dot
    constraint_bias: sp.Expr  # beta(q, q_dot) = -A_dot q_dot, so A q_ddot = beta

    @property
    def forcing(self) -> sp.Matrix:
        """F = E tau - C q_dot + Q_f."""
        return self.input_matrix * sp.Matrix(TAU) - self.velocity_terms + self.friction_force


def derive() -> Equations:
    u = sp.Matrix(U)
    # Centre of mass R = A(q) (c_x, c_y, 1); its third entry is 1, so R_dot's is 0.
    r_dot = point_velocity(world_point(c_x, c_y))
    T = (m * r_dot.dot(r_dot) + I * U[0] ** 2) / 2
    dT_du = sp.Matrix([T]).jacobian(U).T
    M = dT_du.jacobian(U)
    # Lagrange: d/dt dT/du - dT/dq = M u_dot + (d(dT/du)/dq) u - dT/dq.
    velocity_terms = dT_du.jacobian(Q) * u - sp.Matrix([T]).jacobian(Q).T
    e_x = heading()
    rolling = []  # forward speed of each contact point / r = wheel spin rate
    for px, py in WHEEL_POINTS:
        rolling.append(e_x.dot(point_velocity(world_point(px, py))) / r)
    wheel_speeds = sp.Matrix(rolling)
    # Virtual power of the traction forces tau_i / r e_x at the contact points:
    # sum_i tau_i * omega_i, so Q = (d omega / d u)^T tau.
    E = wheel_speeds.jacobian(U).T
    # Viscous friction: -b_w omega_i at each wheel, -b_a alpha_dot about the vertical.
    friction = E * (-b_w * wheel_speeds) + sp.Matrix([-b_a * U[0], 0, 0])
    v_centre = point_velocity(world_point(0, 0))
    A = sp.Matrix([[lateral().dot(v_centre)]]).jacobian(U)
    beta = -(time_derivative(A * u))[0]
    return Equations(
        mass_matrix=M,
        velocity_terms=velocity_terms,
        input_matrix=E,
        friction_force=friction,
        kinetic_energy=T,
        wheel_speeds=wheel_speeds,
        constraint=A,
        constraint_bias=beta,
    )


@dataclass
class Affine:
    """q_ddot = drift(q, q_dot) + input_gain(q) tau: the acceleration half of
    the affine form X_dot = f(X) + g(X) tau, f = (q_dot, drift), g = (0, input_gain)."""

    drift: sp.Matrix  # 3
    input_gain: sp.Matrix  # 3 x 2

    @property
    def accelerations(self) -> sp.Matrix:
        return self.drift + self.input_gain * sp.Matrix(TAU)


def _split(q_ddot: sp.Matrix) -> Affine:
    q_ddot = q_ddot.applyfunc(reduce)
    zero_tau = {t: 0 for t in TAU}
    drift = q_ddot.xreplace(zero_tau).applyfunc(reduce)
    gain = q_ddot.jacobian(TAU).applyfunc(reduce)
    return Affine(drift=drift, input_gain=gain)


def _inverse(M: sp.Matrix, what: str) -> sp.Matrix:
    """M^-1 = adj(M) / det(M), for a matrix whose determinant is a parameter constant."""
    det = constant(M.det(method="berkowitz"), f"det of the {what}")
    return M.adjugate() / det


def free_affine(eq: Equations) -> Affine:
    """The free model: q_ddot = M^-1 F. det M = m^2 I, so M^-1 is a trig
    polynomial and the affine form is exact and explicit."""
    return _split(_inverse(eq.mass_matrix, "mass matrix") * eq.forcing)


def speed_basis() -> sp.Matrix:
    """S(q): the no-slip model's independent speeds (alpha_dot, v), v the
    forward speed of the axle centre, to q_dot = S(q) (alpha_dot, v)."""
    return sp.Matrix([[1, 0], [0, sp.cos(Q[0])], [0, sp.sin(Q[0])]])


def no_slip_affine(eq: Equations) -> Affine:
    """The no-slip model by projection on the constraint's null space (Kane's
    method with the dependent lateral speed eliminated).

    Every q_ddot with A q_ddot = beta is S a + q_p with the particular
    solution q_p = A^T (A A^T)^-1 beta; pre-multiplying M q_ddot = F + A^T lambda
    by S^T (A S = 0) removes the constraint force:
    (S^T M S) a = S^T (F - M q_p). S^T M S is constant for this cart.
    """
    A, M = eq.constraint, eq.mass_matrix
    S = speed_basis()
    null = (A * S).applyfunc(reduce)
    if null != sp.zeros(1, 2):
        raise AssertionError(f"S is not in the constraint's null space: {null}")
    q_p = A.T * eq.constraint_bias / constant((A * A.T)[0], "A A^T")
    reduced_mass = (S.T * M * S).applyfunc(reduce)
    a = _inverse(reduced_mass, "reduced mass matrix") * S.T * (eq.forcing - M * q_p)
    return _split(S * a + q_p)
