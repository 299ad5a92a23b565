"""The physical omniwheel ballbot (docs/model.md), any wheel set.

Kane's method with the independent speeds u = q_dot. Every body's velocity
and angular velocity is written in (q, u) with the rolling constraints
already resolved, so the wheels' and the ball's rotations enter through
their true accelerations: this is what the nonholonomic constraints need
(a Lagrangian with the constraints substituted in would drop those terms).

Angular velocities of the robot body and the wheels are written in body (B)
components, where their inertia tensors are constant; the ball's in world
(W) components (its inertia is isotropic).

Two derivations share the kinematics:

- `derive(azimuths)`: the raw equations of one wheel set, with every wheel
  a body of its own and the torques `tau_i` (the fixtures' reference).
- `derive_generic()`: the ball, the body and ONE wheel at a symbolic
  azimuth `beta`. Kane's equations add up over bodies, and a wheel's terms
  are trigonometric polynomials of `beta` of degree at most 2 (checked), so
  the sum over any wheel set only needs the wheel-set moments `MOMENTS`
  (n, sum cos, sum sin, sum cos^2, sum sin cos). The torques enter only
  through `w = sum_i tau_i a_i` (`W_TORQUE`, B components), because the
  wheel speeds are linear in the axles: `Q_j = sum_i tau_i d(theta_i_dot)/du_j
  = (r_b / r_w) (d s / d u_j) . w` with `theta_i_dot = (r_b / r_w) a_i . s`.

`body_sensing()` gives, from the same kinematics, what a gyro and an
accelerometer fixed on the body read (body axes): the body's angular
velocity and the specific force at a body point.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..params import BALLBOT

#: Parameter symbols, in the order of the parameter table (the Rust
#: `BallbotParams::to_array`).
PARAMS = tuple(sp.symbols(BALLBOT.symbols, real=True))
(r_b, m_b, k_b, m_r, l, I_rx, I_ry, I_rz, r_w, m_w, J_ws, J_wt, theta_c, g) = PARAMS

#: Generalised coordinates q = (x, y, psi_x, psi_y, psi_z) and speeds u = q_dot.
Q = sp.symbols("x y psi_x psi_y psi_z", real=True)
U = sp.symbols("x_dot y_dot psi_x_dot psi_y_dot psi_z_dot", real=True)

#: The thesis's wheel azimuths in B (rad): wheel 1 on +y, 2 on +x, 3 on -y, 4 on -x.
THESIS_AZIMUTHS = (sp.pi / 2, sp.Integer(0), 3 * sp.pi / 2, sp.pi)

#: Azimuth of the generic wheel of `derive_generic` (rad).
beta = sp.Symbol("beta", real=True)
#: Wheel-set moments: n, sum cos b_i, sum sin b_i, sum cos^2 b_i, sum sin b_i cos b_i.
MOMENTS = sp.symbols("n_w m_c m_s m_cc m_sc", real=True)
(n_w, m_c, m_s, m_cc, m_sc) = MOMENTS
#: The motors' summed torque axis `w = sum_i tau_i a_i` (N m, B components):
#: the body feels `-w`.
W_TORQUE = sp.symbols("w_x w_y w_z", real=True)


def torques(n: int):
    """Motor torques tau_1..tau_n at the wheels (N m)."""
    return sp.symbols(" ".join(f"tau_{i}" for i in range(1, n + 1)), real=True, seq=True)


#: The thesis robot's four torques.
TAU = torques(4)


def rot_x(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def time_derivative(expr, q=Q, u=U, u_dot=None):
    """d/dt of an expression in (q, u), with q_dot = u (and u_dot symbols)."""
    d = sum((sp.diff(expr, qi) * ui for qi, ui in zip(q, u)), sp.zeros(*expr.shape))
    if u_dot is not None:
        d += sum((sp.diff(expr, ui) * udi for ui, udi in zip(u, u_dot)), sp.zeros(*expr.shape))
    return d


@dataclass
class Body:
    """A rigid body for Kane's equations.

    `v` is the velocity of its mass centre (W components), `w` its angular
    velocity in the components of the frame where `inertia` is constant, and
    `w_frame` that frame's own angular velocity in the same components
    (zero for W).
    """

    name: str
    mass: sp.Expr
    v: sp.Matrix
    w: sp.Matrix
    inertia: sp.Matrix
    w_frame: sp.Matrix


@dataclass
class Kinematics:
    """Orientation, angular velocities and contact geometry of the model."""

    R: sp.Matrix
    w_body: sp.Matrix  # robot body angular velocity, B components
    w_ball: sp.Matrix  # ball angular velocity, W components
    drive_rate: sp.Matrix  # s = (r_b / r_w) (w_body - R^T w_ball), B: theta_i_dot = a_i . s
    axles: list  # a_i in B
    centres: list  # c_i in B
    wheel_speeds: list  # theta_i_dot


def wheel_geometry(azimuth):
    """Axle a and wheel centre c (B components) of a wheel at `azimuth`."""
    st, ct = sp.sin(theta_c), sp.cos(theta_c)
    e_r = sp.Matrix([sp.cos(azimuth), sp.sin(azimuth), 0])
    e_z = sp.Matrix([0, 0, 1])
    return ct * e_r - st * e_z, (r_b + r_w) * (st * e_r + ct * e_z)


def kinematics(azimuths) -> Kinematics:
    x, y, px, py, pz = Q
    xd, yd, pxd, pyd, pzd = U
    R = rot_x(px) * rot_y(py) * rot_z(pz)
    e_x, e_y, e_z = sp.eye(3).col(0), sp.eye(3).col(1), sp.eye(3).col(2)
    w_r_world = pxd * e_x + pyd * rot_x(px) * e_y + pzd * rot_x(px) * rot_y(py) * e_z
    w_body = sp.simplify(R.T * w_r_world)
    w_ball = sp.Matrix([-yd / r_b, xd / r_b, 0])
    drive_rate = (r_b / r_w) * (w_body - R.T * w_ball)
    axles, centres, speeds = [], [], []
    for b in azimuths:
        a, c = wheel_geometry(b)
        axles.append(a)
        centres.append(c)
        speeds.append((a.T * drive_rate)[0])
    return Kinematics(R, w_body, w_ball, drive_rate, axles, centres, speeds)


def body_point_velocity(k: Kinematics, r_body: sp.Matrix) -> sp.Matrix:
    """World velocity (W components) of the point fixed in B at `r_body`
    (B components) from the ball centre C: `v_C + (R w_body) x (R r_body)`."""
    v_c = sp.Matrix([U[0], U[1], 0])
    return v_c + (k.R * k.w_body).cross(k.R * r_body)


def bodies(k: Kinematics) -> list[Body]:
    v_c = sp.Matrix([U[0], U[1], 0])

    def point_velocity(r_body):
        return body_point_velocity(k, r_body)

    zero3 = sp.zeros(3, 1)
    out = [
        Body("ball", m_b, v_c, k.w_ball, k_b * m_b * r_b**2 * sp.eye(3), zero3),
        Body("body", m_r, point_velocity(sp.Matrix([0, 0, l])), k.w_body,
             sp.diag(I_rx, I_ry, I_rz), k.w_body),
    ]
    for i, (a, c, th) in enumerate(zip(k.axles, k.centres, k.wheel_speeds), start=1):
        inertia = J_wt * (sp.eye(3) - a * a.T) + J_ws * a * a.T
        out.append(Body(f"wheel_{i}", m_w, point_velocity(c), k.w_body + th * a, inertia, k.w_body))
    return out


#: Generalised accelerations q_ddot (the time derivatives of `U`).
U_DOT = sp.symbols("x_ddot y_ddot psi_x_ddot psi_y_ddot psi_z_ddot", real=True)
#: A point fixed in the body: its position from the ball centre C (m, B components).
BODY_POINT = sp.symbols("r_x r_y r_z", real=True)


@dataclass
class BodySensing:
    """What inertial sensors fixed on the body read, from the model's kinematics."""

    #: The body's angular velocity in B components (rad/s): a gyro's reading.
    angular_velocity: sp.Matrix
    #: The specific force at `BODY_POINT` in B components (m/s^2), linear in
    #: `U_DOT`: an accelerometer's reading, `R^T (a_P + g e_z)`.
    specific_force: sp.Matrix


def body_sensing() -> BodySensing:
    """Gyro and accelerometer readings of the body from the kinematics the
    Kane derivation uses: `w_body` as it is, and the world acceleration of
    the body point, `a_P = d/dt v_P` with `v_P` the velocity the bodies'
    mass centres are written with (`body_point_velocity`), taken along the
    motion (`q_dot = U`, `u_dot = U_DOT`). Gravity is `-g e_z`, so the
    reading is `R^T (a_P - (-g e_z))`: `(0, 0, g)` at rest upright. No wheel
    enters."""
    k = kinematics([])
    r = sp.Matrix(BODY_POINT)
    a_p = time_derivative(body_point_velocity(k, r), u_dot=U_DOT)
    return BodySensing(k.w_body, k.R.T * (a_p + g * sp.Matrix([0, 0, 1])))


def potential_energy(k: Kinematics) -> sp.Expr:
    """V = g (m_r l (R e_z).e_z + m_w sum (R c_i).e_z), ball at constant height."""
    e_z = sp.Matrix([0, 0, 1])
    height = lambda r: (k.R * r).dot(e_z)  # noqa: E731
    return g * (m_r * height(l * e_z) + m_w * sum(height(c) for c in k.centres))


def kinetic_energy(bs: list[Body]) -> sp.Expr:
    return sum(
        (b.mass * b.v.dot(b.v) + (b.w.T * b.inertia * b.w)[0]) / 2 for b in bs
    )


@dataclass
class Equations:
    """M(q) q_ddot = F(q, q_dot, tau) of one wheel set, from every body's raw terms."""

    mass_matrix: sp.Matrix
    forcing: sp.Matrix
    input_matrix: sp.Matrix  # dF/dtau = B(q), 5 x n
    torques: tuple  # tau_1..tau_n
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    wheel_speeds: sp.Matrix


def kane(bs: list[Body], generalised_active: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    """Kane's equations sum_k (F_k + F*_k) = 0 split as M u_dot = F."""
    n = len(U)
    M = sp.zeros(n, n)
    F = sp.Matrix(generalised_active)
    for b in bs:
        V = b.v.jacobian(U)  # partial velocities
        W = b.w.jacobian(U)  # partial angular velocities
        a_rest = time_derivative(b.v)  # acceleration without the u_dot part
        dw_rest = time_derivative(b.w)
        h = b.inertia * b.w
        torque_rest = b.inertia * dw_rest + b.w_frame.cross(h)
        M += b.mass * V.T * V + W.T * b.inertia * W
        F -= b.mass * V.T * a_rest + W.T * torque_rest
    return M, F


def gravity(V: sp.Expr) -> sp.Matrix:
    """Generalised gravity forces -dV/dq."""
    return -sp.Matrix([V]).jacobian(Q).T


def derive(azimuths=THESIS_AZIMUTHS) -> Equations:
    """The raw equations of the wheel set at `azimuths` (rad, SymPy values or symbols)."""
    k = kinematics(azimuths)
    bs = bodies(k)
    V = potential_energy(k)
    speeds = sp.Matrix(k.wheel_speeds)
    B = speeds.jacobian(U).T  # motor power sum tau_i theta_i_dot
    tau = torques(len(azimuths))
    M, F = kane(bs, gravity(V) + B * sp.Matrix(tau))
    return Equations(M, F, B, tau, kinetic_energy(bs), V, speeds)


@dataclass
class Part:
    """Kane terms of a group of bodies: `M`, torque-free `F`, `T` and `V`."""

    mass_matrix: sp.Matrix
    forcing: sp.Matrix
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr


@dataclass
class GenericEquations:
    """The ball and body (`base`), one wheel at azimuth `beta` (`wheel`), and
    what the torques and the wheel speeds need. The model of a wheel set is
    `base + sum_i wheel(beta_i) + torque_map w`."""

    base: Part
    wheel: Part
    torque_map: sp.Matrix  # dF/dw, 5 x 3
    drive_rate: sp.Matrix  # s (rad/s, B): theta_i_dot = a_i . s
    ball_angular_velocity: sp.Matrix
    body_com_jacobian: sp.Matrix  # d v_com / d q_dot, 3 x 5 (W components)


def derive_generic() -> GenericEquations:
    k = kinematics([beta])
    ball, body, wheel = bodies(k)
    e_z = sp.Matrix([0, 0, 1])
    v_base = g * m_r * (k.R * l * e_z).dot(e_z)
    v_wheel = g * m_w * (k.R * k.centres[0]).dot(e_z)
    parts = []
    for bs, V in (([ball, body], v_base), ([wheel], v_wheel)):
        M, F = kane(bs, gravity(V))
        parts.append(Part(M, F, kinetic_energy(bs), V))
    return GenericEquations(
        base=parts[0],
        wheel=parts[1],
        torque_map=k.drive_rate.jacobian(U).T,
        drive_rate=k.drive_rate,
        ball_angular_velocity=k.w_ball,
        body_com_jacobian=body.v.jacobian(U),
    )
