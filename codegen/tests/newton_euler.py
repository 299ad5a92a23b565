"""Independent numeric check of the ballbot dynamics: Newton-Euler in maximal
coordinates with ideal (Lagrange-multiplier) constraint forces.

Model, frames, wheel numbering and signs: docs/model.md
("the spec"). Nothing here is shared with the symbolic (Kane) derivation in
ballbot_codegen; the two must agree to rounding error.

Any wheel set: n wheels at the azimuths p["beta"] (rad; the thesis's four,
BETA, when absent). 2 + n rigid bodies, index k: 0 ball, 1 robot body,
2..n+1 wheels 1..n. Their maximal velocities are stacked as
v = [v_0, w_0, v_1, w_1, ...] (6 (2 + n)): CoM velocity (m/s) and angular
velocity (rad/s), all in the world frame W. The 7 + 6 n constraints
J(q) v = 0 leave 5 degrees of freedom, q_dot. Units: SI.

The kinematics, J(q), M(q) and the energies accept complex q / q_dot, so
time derivatives along the motion are taken by complex step,
d/dt f(q, q_dot) = Im f(q + iH q_dot, q_dot + iH q_ddot) / H, exact to
machine precision.
"""

import numpy as np

H = 1e-30  # complex-step size
E_Z = np.array([0.0, 0.0, 1.0])
BETA = np.radians([90.0, 0.0, 270.0, 180.0])  # wheel azimuths in B (spec "Bodies")


def default_params():
    """The spec's 'Default parameters' (SI units, theta_c in rad)."""
    m_w, r_w, l_w = 0.06, 0.035, 0.03
    m_r, r_r, l_r = 10.0, 0.15, 0.5
    gear, i_rot = 2.7, 2.38e-5
    return {
        "r_b": 0.25, "m_b": 1.5, "k_b": 2.0 / 3.0,
        "m_r": m_r, "l": 0.75,
        "I_rx": m_r * (3 * r_r**2 + l_r**2) / 12,
        "I_ry": m_r * (3 * r_r**2 + l_r**2) / 12,
        "I_rz": m_r * r_r**2 / 2,
        "r_w": r_w, "m_w": m_w,
        "J_ws": m_w * r_w**2 / 2 + gear**2 * i_rot,
        "J_wt": m_w * (3 * r_w**2 + l_w**2) / 12,
        "theta_c": np.radians(38.8721), "g": 9.81,
    }


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _skew(r):
    """[r]x, so that _skew(r) @ w = r x w."""
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def rotation(psi):
    """R = Rx(psi_x) Ry(psi_y) Rz(psi_z), B -> W (spec "Frames")."""
    return _rx(psi[0]) @ _ry(psi[1]) @ _rz(psi[2])


def angular_velocity_map(psi):
    """E(psi) with w_r = E(psi) psi_dot (spec "Frames"); columns e_x, Rx e_y, Rx Ry e_z."""
    rx = _rx(psi[0])
    return np.column_stack([[1, 0, 0], rx[:, 1], (rx @ _ry(psi[1]))[:, 2]])


def azimuths(p):
    """The wheel azimuths (rad)."""
    return np.asarray(p.get("beta", BETA), dtype=float)


def n_wheels(p):
    return len(azimuths(p))


def n_maximal(p):
    """Number of maximal velocities: 6 per body."""
    return 6 * (2 + n_wheels(p))


def wheel_geometry(p):
    """Contact normals n_i, axles a_i, drive directions t_i = a_i x n_i in B, rows i = 1..n."""
    th = p["theta_c"]
    beta = azimuths(p)
    e_r = np.column_stack([np.cos(beta), np.sin(beta), np.zeros(len(beta))])
    n = np.sin(th) * e_r + np.cos(th) * E_Z
    a = np.cos(th) * e_r - np.sin(th) * E_Z
    return n, a, np.cross(a, n)


def _speeds(p, q, q_dot):
    """R, ball and body angular velocities (W) and wheel spin rates theta_i_dot (rad/s)."""
    R = rotation(q[2:])
    w_b = np.array([-q_dot[1] / p["r_b"], q_dot[0] / p["r_b"], 0 * q_dot[0]])
    w_r = angular_velocity_map(q[2:]) @ q_dot[2:]
    _, a, _ = wheel_geometry(p)
    theta_dot = p["r_b"] / p["r_w"] * (a @ R.T @ (w_r - w_b))  # spec "Constraints"
    return R, w_b, w_r, theta_dot


def maximal_velocities(p, q, q_dot):
    """The maximal velocities implied by (q, q_dot) through the spec's kinematics."""
    R, w_b, w_r, theta_dot = _speeds(p, q, q_dot)
    n, a, _ = wheel_geometry(p)
    v_c = np.array([q_dot[0], q_dot[1], 0 * q_dot[0]])
    v = [v_c, w_b, v_c + np.cross(w_r, p["l"] * R @ E_Z), w_r]
    for i in range(n_wheels(p)):
        v += [v_c + np.cross(w_r, (p["r_b"] + p["r_w"]) * R @ n[i]), w_r + theta_dot[i] * R @ a[i]]
    return np.concatenate(v)


def constraint_matrix(p, q):
    """J(q), (7 + 6 n) x 6 (2 + n), with J v = 0 for every admissible motion (spec "Constraints")."""
    R = rotation(q[2:])
    n, a, t = wheel_geometry(p)
    r_b, r_w = p["r_b"], p["r_w"]
    rows = []

    def block(terms, n_rows=3):
        """Rows sum_k (A_k v_k + B_k w_k) = 0 from terms [(k, A_k, B_k)], B_k may be None."""
        out = np.zeros((n_rows, n_maximal(p)), dtype=R.dtype)
        for k, lin, ang in terms:
            out[:, 6 * k:6 * k + 3] += lin
            if ang is not None:
                out[:, 6 * k + 3:6 * k + 6] += ang
        rows.append(out)

    eye, zero = np.eye(3), np.zeros((3, 3))
    # Ball: centre height fixed; floor contact point v_b + w_b x (-r_b e_z) has no
    # horizontal velocity; no spin, w_b_z = 0.
    block([(0, eye[2:], None)], 1)
    block([(0, eye[:2], -_skew(-r_b * E_Z)[:2])], 2)
    block([(0, zero[:1], eye[2:])], 1)
    # Body point at C (offset -l R e_z from its CoM) moves with the ball centre.
    block([(1, eye, -_skew(-p["l"] * R @ E_Z)), (0, -eye, None)])
    for i in range(n_wheels(p)):
        k = 2 + i
        c_i = (r_b + r_w) * R @ n[i]
        # Revolute joint, translation: wheel centre = body point at R c_i.
        block([(k, eye, None), (1, -eye, _skew(c_i - p["l"] * R @ E_Z))])
        # Revolute joint, rotation: w_i - w_r has no component along R n_i, R t_i.
        perp = np.stack([R @ n[i], R @ t[i]])
        block([(k, zero[:2], perp), (1, zero[:2], -perp)], 2)
        # Omniwheel: wheel and ball contact points at C + r_b R n_i have equal
        # velocity along the drive direction R t_i (d . (w x r) = w . (r x d)).
        d = R @ t[i]
        r_wheel, r_ball = -r_w * R @ n[i], r_b * R @ n[i]
        block([(k, d[None], np.cross(r_wheel, d)[None]),
               (0, -d[None], -np.cross(r_ball, d)[None])], 1)
    return np.concatenate(rows)


def mass_matrix(p, q):
    """Block-diagonal M: m_k 1 and the world inertia of each body (kg, kg m^2)."""
    R = rotation(q[2:])
    _, a, _ = wheel_geometry(p)
    blocks = [p["m_b"] * np.eye(3), p["k_b"] * p["m_b"] * p["r_b"] ** 2 * np.eye(3),
              p["m_r"] * np.eye(3), R @ np.diag([p["I_rx"], p["I_ry"], p["I_rz"]]) @ R.T]
    for i in range(n_wheels(p)):  # axisymmetric wheel: the spin angle does not enter
        j_i = p["J_wt"] * np.eye(3) + (p["J_ws"] - p["J_wt"]) * np.outer(a[i], a[i])
        blocks += [p["m_w"] * np.eye(3), R @ j_i @ R.T]
    m = np.zeros((n_maximal(p), n_maximal(p)), dtype=R.dtype)
    for b, block in enumerate(blocks):
        m[3 * b:3 * b + 3, 3 * b:3 * b + 3] = block
    return m


def applied_forces(p, q, tau):
    """External forces (N) and torques (N m) on the six bodies: gravity -m g e_z at each
    CoM (the floor reaction is a constraint force); motor i puts +tau_i R a_i on
    wheel i and -tau_i R a_i on the body (spec "Bodies")."""
    axles = rotation(q[2:]) @ wheel_geometry(p)[1].T  # columns R a_i
    f = np.zeros(n_maximal(p))
    for k, m in enumerate([p["m_b"], p["m_r"]] + n_wheels(p) * [p["m_w"]]):
        f[6 * k:6 * k + 3] = -m * p["g"] * E_Z
    f[9:12] = -axles @ tau
    for i in range(n_wheels(p)):
        f[6 * (2 + i) + 3:6 * (2 + i) + 6] = tau[i] * axles[:, i]
    return f


def gyroscopic_terms(p, q, v):
    """Mdot v: w_r x (I_r w_r) for the body; for wheel i, whose world inertia turns with
    the body, ([w_r]x I_i - I_i [w_r]x) w_i. Zero for the isotropic ball (N m)."""
    m = mass_matrix(p, q)
    w_r = v[9:12]
    s = _skew(w_r)
    g = np.zeros(n_maximal(p))
    g[9:12] = np.cross(w_r, m[9:12, 9:12] @ w_r)
    for k in range(2, 2 + n_wheels(p)):
        ang = slice(6 * k + 3, 6 * k + 6)
        g[ang] = (s @ m[ang, ang] - m[ang, ang] @ s) @ v[ang]
    return g


def maximal_accelerations(p, q, q_dot, tau):
    """d/dt of the maximal velocities: M vdot + Mdot v = f + J^T lambda, J vdot = -Jdot v."""
    q, q_dot, tau = (np.asarray(z, dtype=float) for z in (q, q_dot, tau))
    v = maximal_velocities(p, q, q_dot)
    J = constraint_matrix(p, q)
    residual = np.max(np.abs(J @ v))
    assert residual <= 1e-12 * max(1.0, np.max(np.abs(v))), f"J v = {residual:.3e}"
    # Jdot v: derivative of J(q) v along q_dot with v held fixed, by complex step.
    jdot_v = (constraint_matrix(p, q + 1j * H * q_dot) @ v).imag / H
    n_c = J.shape[0]
    kkt = np.block([[mass_matrix(p, q), -J.T], [J, np.zeros((n_c, n_c))]])
    rhs = np.concatenate([applied_forces(p, q, tau) - gyroscopic_terms(p, q, v), -jdot_v])
    return np.linalg.solve(kkt, rhs)[:n_maximal(p)]


def forward_dynamics(p, q, q_dot, tau):
    """q_ddot (5) of the physical ballbot at (q, q_dot) under wheel torques tau (n, N m)."""
    q, q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
    v_dot = maximal_accelerations(p, q, q_dot, tau)
    # Body angular acceleration alpha_r = E psi_ddot + Edot psi_dot.
    psi, psi_dot = q[2:], q_dot[2:]
    edot_psi_dot = (angular_velocity_map(psi + 1j * H * psi_dot) @ psi_dot).imag / H
    psi_ddot = np.linalg.solve(angular_velocity_map(psi), v_dot[9:12] - edot_psi_dot)
    return np.concatenate([v_dot[:2], psi_ddot])


def kinetic_energy(p, q, q_dot):
    """The spec's T (J), written directly from its 'Energy' section."""
    R, w_b, w_r, theta_dot = _speeds(p, q, q_dot)
    n, a, _ = wheel_geometry(p)
    v_c = np.array([q_dot[0], q_dot[1], 0 * q_dot[0]])
    i_r = np.diag([p["I_rx"], p["I_ry"], p["I_rz"]])
    u = v_c + np.cross(w_r, p["l"] * R @ E_Z)
    T = 0.5 * p["m_b"] * v_c @ v_c + 0.5 * p["k_b"] * p["m_b"] * p["r_b"] ** 2 * w_b @ w_b
    T += 0.5 * p["m_r"] * u @ u + 0.5 * w_r @ R @ i_r @ R.T @ w_r
    for i in range(n_wheels(p)):
        u = v_c + np.cross(w_r, (p["r_b"] + p["r_w"]) * R @ n[i])
        w_i = w_r + theta_dot[i] * R @ a[i]
        j_i = p["J_wt"] * (np.eye(3) - np.outer(a[i], a[i])) + p["J_ws"] * np.outer(a[i], a[i])
        T += 0.5 * p["m_w"] * u @ u + 0.5 * w_i @ R @ j_i @ R.T @ w_i
    return T


def potential_energy(p, q):
    """The spec's V (J), up to a constant."""
    R = rotation(q[2:])
    n, _, _ = wheel_geometry(p)
    return p["g"] * (p["m_r"] * p["l"] * (R @ E_Z)[2]
                     + p["m_w"] * (p["r_b"] + p["r_w"]) * np.sum((R @ n.T)[2]))


def energy(p, q, q_dot):
    """T + V (J)."""
    return kinetic_energy(p, q, q_dot) + potential_energy(p, q)


def motor_power(p, q, q_dot, tau):
    """sum_i tau_i theta_i_dot (W): the power the motors put in."""
    return np.asarray(tau) @ _speeds(p, q, q_dot)[3]
