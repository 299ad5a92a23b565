"""The physical four-omniwheel ballbot (shared/spec/ballbot-model.md).

Kane's method with the independent speeds u = q_dot. Every body's velocity
and angular velocity is written in (q, u) with the rolling constraints
already resolved, so the wheels' and the ball's rotations enter through
their true accelerations: this is what the nonholonomic constraints need
(a Lagrangian with the constraints substituted in would drop those terms).

Angular velocities of the robot body and the wheels are written in body (B)
components, where their inertia tensors are constant; the ball's in world
(W) components (its inertia is isotropic).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

#: Parameter symbols, in the order of the Rust `BallbotParams` fields.
PARAMS = sp.symbols("r_b m_b k_b m_r l I_rx I_ry I_rz r_w m_w J_ws J_wt theta_c g", real=True)
(r_b, m_b, k_b, m_r, l, I_rx, I_ry, I_rz, r_w, m_w, J_ws, J_wt, theta_c, g) = PARAMS

#: Generalised coordinates q = (x, y, psi_x, psi_y, psi_z) and speeds u = q_dot.
Q = sp.symbols("x y psi_x psi_y psi_z", real=True)
U = sp.symbols("x_dot y_dot psi_x_dot psi_y_dot psi_z_dot", real=True)
#: Motor torques at the wheels (N m).
TAU = sp.symbols("tau_1 tau_2 tau_3 tau_4", real=True)

#: Wheel azimuths in B (rad): wheel 1 on +y, 2 on +x, 3 on -y, 4 on -x.
WHEEL_AZIMUTHS = (sp.pi / 2, sp.Integer(0), 3 * sp.pi / 2, sp.pi)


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
    axles: list  # a_i in B
    centres: list  # c_i in B
    wheel_speeds: list  # theta_i_dot


def kinematics() -> Kinematics:
    x, y, px, py, pz = Q
    xd, yd, pxd, pyd, pzd = U
    R = rot_x(px) * rot_y(py) * rot_z(pz)
    e_x, e_y, e_z = sp.eye(3).col(0), sp.eye(3).col(1), sp.eye(3).col(2)
    w_r_world = pxd * e_x + pyd * rot_x(px) * e_y + pzd * rot_x(px) * rot_y(py) * e_z
    w_body = sp.simplify(R.T * w_r_world)
    w_ball = sp.Matrix([-yd / r_b, xd / r_b, 0])
    w_ball_b = R.T * w_ball
    st, ct = sp.sin(theta_c), sp.cos(theta_c)
    axles, centres, speeds = [], [], []
    for beta in WHEEL_AZIMUTHS:
        e_r = sp.Matrix([sp.cos(beta), sp.sin(beta), 0])
        n = st * e_r + ct * e_z
        a = ct * e_r - st * e_z
        axles.append(a)
        centres.append((r_b + r_w) * n)
        speeds.append((r_b / r_w) * (a.T * (w_body - w_ball_b))[0])
    return Kinematics(R, w_body, w_ball, axles, centres, speeds)


def bodies(k: Kinematics) -> list[Body]:
    xd, yd = U[0], U[1]
    v_c = sp.Matrix([xd, yd, 0])
    w_body_world = k.R * k.w_body

    def point_velocity(r_body):
        # velocity of a point fixed in B at r_body (B components) from C
        return v_c + w_body_world.cross(k.R * r_body)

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
    """M(q) q_ddot = F(q, q_dot, tau) and the quantities the core emits."""

    mass_matrix: sp.Matrix
    forcing: sp.Matrix
    input_matrix: sp.Matrix  # dF/dtau = B(q), 5 x 4
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    wheel_speeds: sp.Matrix
    ball_angular_velocity: sp.Matrix
    body_com_jacobian: sp.Matrix  # d v_com / d q_dot, 3 x 5 (W components)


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


def derive() -> Equations:
    k = kinematics()
    bs = bodies(k)
    V = potential_energy(k)
    speeds = sp.Matrix(k.wheel_speeds)
    B = speeds.jacobian(U).T  # motor power sum tau_i theta_i_dot
    gravity = -sp.Matrix([V]).jacobian(Q).T
    M, F = kane(bs, gravity + B * sp.Matrix(TAU))
    return Equations(
        mass_matrix=M,
        forcing=F,
        input_matrix=B,
        kinetic_energy=kinetic_energy(bs),
        potential_energy=V,
        wheel_speeds=speeds,
        ball_angular_velocity=k.w_ball,
        body_com_jacobian=bs[1].v.jacobian(U),
    )
