"""Checks of the independent Newton-Euler formulation (newton_euler.py) and its
agreement with the symbolic derivation's fixture.

Model: docs/model.md. Fixture: crates/ballbot-core/tests/fixtures/ballbot_dynamics.json
at the repository root, written by the symbolic derivation.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import newton_euler as ne

FIXTURE = Path(__file__).resolve().parents[2] / "crates" / "ballbot-core" / "tests" / "fixtures" / "ballbot_dynamics.json"

# A second, deliberately asymmetric parameter set (solid ball, I_rx != I_ry,
# other contact angle, heavy wheels) so no check leans on the defaults' symmetry.
OTHER = dict(ne.default_params(), k_b=0.4, I_rx=0.31, I_ry=0.22, I_rz=0.09,
             m_w=0.4, J_ws=3e-3, J_wt=1e-3, theta_c=np.radians(45.0), l=0.6)
PARAMS = {"default": ne.default_params(), "other": OTHER}


def random_states(seed, count=20):
    """Moving states (q, q_dot): tilts up to 0.6 rad, speeds up to 2 (m/s, rad/s)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi, 1)])
        yield q, rng.uniform(-2, 2, 5)


def time_derivative(f, q, q_dot, q_ddot):
    """d/dt f(q, q_dot) along the motion, by complex step."""
    return f(q + 1j * ne.H * q_dot, q_dot + 1j * ne.H * q_ddot).imag / ne.H


@pytest.mark.parametrize("name", PARAMS)
def test_constraints_leave_exactly_the_five_spec_speeds(name):
    """J has full rank 31 and its null space is spanned by the spec's kinematics."""
    p = PARAMS[name]
    for q, _ in random_states(0, 5):
        J = ne.constraint_matrix(p, q)
        assert J.shape == (31, 36) and np.linalg.matrix_rank(J) == 31
        G = np.column_stack([ne.maximal_velocities(p, q, e) for e in np.eye(5)])
        assert np.linalg.matrix_rank(G) == 5
        assert np.max(np.abs(J @ G)) <= 1e-12 * np.max(np.abs(G))


@pytest.mark.parametrize("name", PARAMS)
@pytest.mark.parametrize("driven", [False, True])
def test_power_balance(name, driven):
    """d(T + V)/dt = sum_i tau_i theta_i_dot (= 0 unpowered), 1e-9 relative."""
    p = PARAMS[name]
    rng = np.random.default_rng(2)
    for q, q_dot in random_states(1):
        tau = rng.uniform(-0.5, 0.5, 4) if driven else np.zeros(4)
        q_ddot = ne.forward_dynamics(p, q, q_dot, tau)
        d_e = time_derivative(lambda a, b: ne.energy(p, a, b), q, q_dot, q_ddot)
        d_v = time_derivative(lambda a, b: ne.potential_energy(p, a), q, q_dot, q_ddot)
        power = ne.motor_power(p, q, q_dot, tau)
        scale = max(abs(d_e - d_v), abs(d_v), abs(power))  # |dT/dt|, |dV/dt|, |P|
        assert abs(d_e - power) <= 1e-9 * scale, (d_e, power, scale)


@pytest.mark.parametrize("name", PARAMS)
def test_dalembert_principle(name):
    """For every admissible virtual velocity G dq (G = d v / d q_dot), the inertial
    forces d/dt(M v) balance the applied ones: G^T (d/dt(M v) - f) = 0. Here d/dt(M v)
    is taken by complex step along the motion, not from the hand-written gyroscopic
    terms, which do no work and so escape the power balance."""
    p = PARAMS[name]
    rng = np.random.default_rng(6)
    for q, q_dot in random_states(5, 5):
        tau = rng.uniform(-0.5, 0.5, 4)
        q_ddot = ne.forward_dynamics(p, q, q_dot, tau)
        momentum_rate = time_derivative(
            lambda a, b: ne.mass_matrix(p, a) @ ne.maximal_velocities(p, a, b), q, q_dot, q_ddot)
        G = np.column_stack([ne.maximal_velocities(p, q, e) for e in np.eye(5)])
        inertial, applied = G.T @ momentum_rate, G.T @ ne.applied_forces(p, q, tau)
        scale = max(np.max(np.abs(inertial)), np.max(np.abs(applied)))
        assert np.max(np.abs(inertial - applied)) <= 1e-12 * scale, (inertial, applied)


@pytest.mark.parametrize("name", PARAMS)
def test_maximal_accelerations_follow_the_reduced_motion(name):
    """All 36 Newton-Euler accelerations equal d/dt of the spec's kinematics at q_ddot,
    i.e. reading q_ddot off the ball and body alone loses nothing."""
    p = PARAMS[name]
    rng = np.random.default_rng(3)
    for q, q_dot in random_states(4, 5):
        tau = rng.uniform(-0.5, 0.5, 4)
        v_dot = ne.maximal_accelerations(p, q, q_dot, tau)
        q_ddot = ne.forward_dynamics(p, q, q_dot, tau)
        kin = time_derivative(lambda a, b: ne.maximal_velocities(p, a, b), q, q_dot, q_ddot)
        assert np.max(np.abs(v_dot - kin)) <= 1e-12 * np.max(np.abs(v_dot))


def test_default_parameters_match_spec_table():
    p = ne.default_params()
    assert p["I_rx"] == pytest.approx(0.264583, abs=1e-6)
    assert p["I_rz"] == pytest.approx(0.1125, abs=1e-12)
    assert p["J_ws"] == pytest.approx(2.10252e-4, abs=1e-9)
    assert p["J_wt"] == pytest.approx(2.2875e-5, abs=1e-12)


def test_upright_rest_is_an_equilibrium():
    q_ddot = ne.forward_dynamics(ne.default_params(), np.zeros(5), np.zeros(5), np.zeros(4))
    assert np.max(np.abs(q_ddot)) <= 1e-12


def test_linearised_tilt_instability():
    """Spec 'Default parameters': unstable pair +-6.84 rad/s per tilt plane; the
    other six eigenvalues (x, y, psi_z and their rates) are zero."""
    p = ne.default_params()

    def f(state):
        return np.concatenate([state[5:], ne.forward_dynamics(p, state[:5], state[5:], np.zeros(4))])

    h = 1e-6
    A = np.column_stack([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(10)])
    lam = np.linalg.eigvals(A)
    real = np.sort(lam.real[np.abs(lam) > 1.0])
    assert np.allclose(real, [-6.84, -6.84, 6.84, 6.84], atol=5e-3), lam
    assert np.max(np.abs(lam.imag)) <= 1e-5 and np.sum(np.abs(lam) <= 1e-5) == 6


@pytest.mark.parametrize("tau, signs", [
    # spec 'Thesis behaviour': initial response from rest, signs of (x, y, psi_x, psi_y, psi_z)
    ((0.1, 0, -0.1, 0), (-1, 0, 0, 1, 0)),
    ((0.1, 0, 0.1, 0), (0, 0, 0, 0, -1)),
    ((0.1, 0.1, 0, 0), (-1, 1, 1, 1, -1)),
])
def test_thesis_sign_behaviours(tau, signs):
    q_ddot = ne.forward_dynamics(ne.default_params(), np.zeros(5), np.zeros(5), np.array(tau))
    moving = np.abs(q_ddot) > 1e-9 * np.max(np.abs(q_ddot))
    assert np.array_equal(np.sign(q_ddot) * moving, signs), q_ddot


def test_agrees_with_symbolic_fixture():
    """Every fixture case: |a - b|_inf <= 1e-10 max(|b|_inf, 1)."""
    assert FIXTURE.is_file(), f"missing {FIXTURE} (written by the symbolic derivation)"
    data = json.loads(FIXTURE.read_text())
    assert data["cases"], "fixture has no cases"
    for n, case in enumerate(data["cases"]):
        p = data["parameter_sets"][case["set"]]["params"]
        ours = ne.forward_dynamics(p, case["q"], case["q_dot"], case["tau"])
        ref = np.asarray(case["q_ddot"])
        err = np.max(np.abs(ours - ref)) / max(np.max(np.abs(ref)), 1.0)
        assert err <= 1e-10, f"case {n}: relative error {err:.3e}, ours {ours}, fixture {ref}"


# --- Any wheel set (spec "Any wheel set (n >= 3 wheels)") -------------------

WHEELS_FIXTURE = FIXTURE.with_name("ballbot_wheels_dynamics.json")
THREE = np.radians([90.0, 210.0, 330.0])
IRREGULAR_THREE = np.radians([80.0, 200.0, 325.0])
IRREGULAR_FIVE = np.radians([10.0, 75.0, 160.0, 220.0, 290.0])


def with_wheels(p, beta):
    return dict(p, beta=np.asarray(beta, dtype=float))


def tilt_eigenvalues(p, x0=None):
    """Eigenvalues of the linearisation at rest (at `x0`, default upright), zero torque."""
    n = ne.n_wheels(p)
    x0 = np.zeros(10) if x0 is None else x0

    def f(state):
        return np.concatenate([state[5:], ne.forward_dynamics(p, state[:5], state[5:], np.zeros(n))])

    h = 1e-6
    A = np.column_stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(10)])
    return np.linalg.eigvals(A)


def turn_of_equal_spacing(beta):
    """The angle (deg, in [0, 360/n)) by which an equally spaced set is turned
    from a wheel on +x; None if the set is not equally spaced."""
    n = len(beta)
    step = 360.0 / n
    ordered = np.sort(np.mod(np.degrees(beta), 360.0))
    gaps = np.diff(np.append(ordered, ordered[0] + 360.0))
    return float(np.mod(ordered[0], step)) if np.allclose(gaps, step, atol=1e-9) else None


def test_agrees_with_symbolic_wheels_fixture():
    """Three (equal, rotated, irregular), four (rotated) and five (irregular)
    wheels, random moving states: |a - b|_inf <= 1e-10 max(|b|_inf, 1).
    The three- and four-wheel sets include one turned by an arbitrary angle
    (not a multiple of 30 deg, unlike the thesis's and the reference sets)."""
    data = json.loads(WHEELS_FIXTURE.read_text())
    counts = {len(w["azimuths"]) for w in data["wheel_sets"]}
    assert {3, 4, 5} <= counts and data["cases"]
    for n in (3, 4):
        turns = [turn_of_equal_spacing(w["azimuths"]) for w in data["wheel_sets"] if len(w["azimuths"]) == n]
        assert any(t is not None and min(t % 30.0, 30.0 - t % 30.0) > 1.0 for t in turns), (n, turns)
    assert {case["wheels"] for case in data["cases"]} == set(range(len(data["wheel_sets"])))
    for n, case in enumerate(data["cases"]):
        p = with_wheels(data["parameter_sets"][case["set"]]["params"], data["wheel_sets"][case["wheels"]]["azimuths"])
        assert len(case["tau"]) == ne.n_wheels(p)
        ours = ne.forward_dynamics(p, case["q"], case["q_dot"], case["tau"])
        ref = np.asarray(case["q_ddot"])
        err = np.max(np.abs(ours - ref)) / max(np.max(np.abs(ref)), 1.0)
        assert err <= 1e-10, f"case {n}: relative error {err:.3e}, ours {ours}, fixture {ref}"


@pytest.mark.parametrize("beta", [THREE, IRREGULAR_FIVE])
def test_constraints_of_other_wheel_sets_leave_five_speeds(beta):
    p = with_wheels(OTHER, beta)
    n = len(beta)
    for q, _ in random_states(7, 3):
        J = ne.constraint_matrix(p, q)
        assert J.shape == (7 + 6 * n, 6 * (2 + n)) and np.linalg.matrix_rank(J) == 7 + 6 * n
        G = np.column_stack([ne.maximal_velocities(p, q, e) for e in np.eye(5)])
        assert np.max(np.abs(J @ G)) <= 1e-12 * np.max(np.abs(G))


@pytest.mark.parametrize("beta", [THREE, IRREGULAR_THREE, IRREGULAR_FIVE])
def test_power_balance_of_other_wheel_sets(beta):
    p = with_wheels(OTHER, beta)
    rng = np.random.default_rng(8)
    for q, q_dot in random_states(9, 6):
        tau = rng.uniform(-0.5, 0.5, len(beta))
        q_ddot = ne.forward_dynamics(p, q, q_dot, tau)
        d_e = time_derivative(lambda a, b: ne.energy(p, a, b), q, q_dot, q_ddot)
        power = ne.motor_power(p, q, q_dot, tau)
        assert abs(d_e - power) <= 1e-9 * max(abs(d_e), abs(power), 1e-3)


@pytest.mark.parametrize("beta, expected", [(THREE, 6.9368), (ne.BETA, 6.8375)])
def test_spec_reference_tilt_eigenvalues(beta, expected):
    """Spec reference values with the default parameters; a rotated wheel set
    has the same tilt eigenvalues (to the finite differences' 1e-6)."""
    lam = tilt_eigenvalues(with_wheels(ne.default_params(), beta))
    real = np.sort(lam.real[np.abs(lam) > 1.0])
    assert np.allclose(real, [-expected, -expected, expected, expected], atol=5e-4), lam
    turned = tilt_eigenvalues(with_wheels(ne.default_params(), beta + 0.6180339))
    assert np.allclose(np.sort(turned.real[np.abs(turned) > 1.0]), real, atol=1e-6)


@pytest.mark.parametrize("beta", [IRREGULAR_THREE, IRREGULAR_FIVE])
def test_irregular_set_tilts_at_zero_torque_and_holds_at_its_trim(beta):
    """The wheels' centroid off the body axis: the upright accelerates; tilted so
    that the centre of mass of body and wheels is over the ball centre, it rests."""
    p = with_wheels(ne.default_params(), beta)
    n = len(beta)
    q_ddot = ne.forward_dynamics(p, np.zeros(5), np.zeros(5), np.zeros(n))
    assert np.max(np.abs(q_ddot)) > 1e-3
    th, lever = p["theta_c"], p["m_w"] * (p["r_b"] + p["r_w"])
    h = np.array([lever * np.sin(th) * np.sum(np.cos(beta)), lever * np.sin(th) * np.sum(np.sin(beta)),
                  p["m_r"] * p["l"] + n * lever * np.cos(th)])
    psi_y = np.arctan2(-h[0], h[2])
    psi_x = np.arctan2(h[1], np.hypot(h[0], h[2]))
    trim = np.array([0.0, 0.0, psi_x, psi_y, 0.0])
    assert np.allclose(ne.rotation(trim[2:]) @ h / np.linalg.norm(h), ne.E_Z, atol=1e-15)
    q_ddot = ne.forward_dynamics(p, trim, np.zeros(5), np.zeros(n))
    assert np.max(np.abs(q_ddot)) <= 1e-12



