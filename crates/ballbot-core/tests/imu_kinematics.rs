//! What inertial sensors fixed on the body read: [`Ballbot::body_angular_velocity`]
//! (a gyro) and [`Ballbot::specific_force`] (an accelerometer), against the
//! SymPy fixture, and against the rotation `R = Rx(psi_x) Ry(psi_y)
//! Rz(psi_z)` (docs/model.md) written out here and differentiated exactly
//! along the motion: once with dual numbers for the gyro, twice with
//! second-order jets for the acceleration of a body point, with `q_ddot`
//! from [`Ballbot::accelerations`]. Three, four and five wheels.

mod common;

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use ballbot_core::models::ballbot::{split_state, DOF, STATES};
use ballbot_core::{Ballbot, BallbotParams, BallbotState, Real};
use common::dual::Dual;
use common::robots::{each_robot, equally_spaced_deg, RobotCheck};
use common::{ballbot_params, ballbot_state, config, rel_err, scalar_params, ParamSet};
use proptest::array::uniform3;
use proptest::prelude::*;
use serde::Deserialize;

/// A number moving along one path `t`: its value and its first and second
/// derivatives, exact (`(u v)'' = u'' v + 2 u' v' + u v''`), as nested dual
/// numbers would give them.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct Jet {
    v: f64,
    d: f64,
    dd: f64,
}

impl Jet {
    fn new(v: f64, d: f64, dd: f64) -> Self {
        Self { v, d, dd }
    }

    /// `f(self)` from `f`, `f'` and `f''` at the value.
    fn chain(self, f: f64, f1: f64, f2: f64) -> Self {
        Self::new(f, f1 * self.d, f1 * self.dd + f2 * self.d * self.d)
    }
}

impl Add for Jet {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, self.d + o.d, self.dd + o.dd)
    }
}
impl Sub for Jet {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, self.d - o.d, self.dd - o.dd)
    }
}
impl Mul for Jet {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.v * o.v,
            self.d * o.v + self.v * o.d,
            self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        )
    }
}
impl Div for Jet {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let r = 1.0 / o.v;
        self * o.chain(r, -r * r, 2.0 * r * r * r)
    }
}
impl Neg for Jet {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.v, -self.d, -self.dd)
    }
}
impl AddAssign for Jet {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl SubAssign for Jet {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl MulAssign for Jet {
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}
impl DivAssign for Jet {
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl Real for Jet {
    fn lit(x: f64) -> Self {
        Self::new(x, 0.0, 0.0)
    }
    fn to_f64(self) -> f64 {
        self.v
    }
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }
    fn acos(self) -> Self {
        let w = 1.0 - self.v * self.v;
        self.chain(self.v.acos(), -1.0 / w.sqrt(), -self.v / (w * w.sqrt()))
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * s * s))
    }
    fn abs(self) -> Self {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
    fn powf(self, e: Self) -> Self {
        assert!(e.d == 0.0 && e.dd == 0.0, "Jet::powf: constant exponents only");
        let n = e.v;
        self.chain(self.v.powf(n), n * self.v.powf(n - 1.0), n * (n - 1.0) * self.v.powf(n - 2.0))
    }
    fn is_finite(self) -> bool {
        self.v.is_finite() && self.d.is_finite() && self.dd.is_finite()
    }
    fn epsilon() -> Self {
        Self::lit(f64::EPSILON)
    }
}

type Mat<S> = [[S; 3]; 3];

fn mat_mul<S: Real>(a: &Mat<S>, b: &Mat<S>) -> Mat<S> {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..3).fold(S::zero(), |s, k| s + a[i][k] * b[k][j])))
}

/// `R = Rx(psi_x) Ry(psi_y) Rz(psi_z)`, body to world (docs/model.md,
/// "Frames and coordinates"), written out here.
fn rotation<S: Real>([px, py, pz]: [S; 3]) -> Mat<S> {
    let (o, z) = (S::one(), S::zero());
    let ((sx, cx), (sy, cy), (sz, cz)) = (px.sin_cos(), py.sin_cos(), pz.sin_cos());
    let rx = [[o, z, z], [z, cx, -sx], [z, sx, cx]];
    let ry = [[cy, z, sy], [z, o, z], [-sy, z, cy]];
    let rz = [[cz, -sz, z], [sz, cz, z], [z, z, o]];
    mat_mul(&mat_mul(&rx, &ry), &rz)
}

/// `R^T v`.
fn to_body(r: &Mat<f64>, v: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|j| (0..3).map(|i| r[i][j] * v[i]).sum())
}

/// The body angles of a state.
fn angles<S: Copy>(x: &[S; STATES]) -> [S; 3] {
    [x[2], x[3], x[4]]
}

/// `vee(R^T dR/dt)` (rad/s, B): `R` on dual numbers moving at the state's
/// angle rates.
fn gyro_reference(x: &[f64; STATES]) -> [f64; 3] {
    let (q, q_dot) = split_state(x);
    let psi: [Dual; 3] = core::array::from_fn(|i| Dual::new(q[2 + i], q_dot[2 + i]));
    let r = rotation(psi);
    let r_t: Mat<f64> = core::array::from_fn(|i| core::array::from_fn(|j| r[j][i].v));
    // m = R^T R_dot: skew, since R^T R = 1.
    let m = mat_mul(&r_t, &r.map(|row| row.map(|e| e.d)));
    let size = m.iter().flatten().fold(1e-300_f64, |s, v| s.max(v.abs()));
    for i in 0..3 {
        for j in 0..3 {
            assert!((m[i][j] + m[j][i]).abs() <= 1e-14 * size, "R^T R_dot is not skew: {m:?}");
        }
    }
    [m[2][1], m[0][2], m[1][0]]
}

/// `R^T (p'' - g_vec)` (m/s^2, B) at the body point `r`: `p = (x, y, r_b) +
/// R r` differentiated twice along the motion (the angles as jets of
/// `(psi, psi_dot, psi_ddot)`), `g_vec = (0, 0, -g)`.
fn accelerometer_reference(x: &[f64; STATES], q_ddot: &[f64; DOF], r: &[f64; 3], g: f64) -> [f64; 3] {
    let (q, q_dot) = split_state(x);
    let psi: [Jet; 3] = core::array::from_fn(|i| Jet::new(q[2 + i], q_dot[2 + i], q_ddot[2 + i]));
    let rot = rotation(psi);
    let p_ddot: [f64; 3] = core::array::from_fn(|i| {
        let centre = if i < 2 { q_ddot[i] } else { 0.0 };
        centre + (0..3).map(|k| rot[i][k].dd * r[k]).sum::<f64>()
    });
    to_body(&rot.map(|row| row.map(|e| e.v)), [p_ddot[0], p_ddot[1], p_ddot[2] + g])
}

/// `g R^T e_z` (m/s^2, B): gravity's direction in body axes, times `g`.
fn gravity_reference(x: &[f64; STATES], g: f64) -> [f64; 3] {
    to_body(&rotation(angles(x)), [0.0, 0.0, g])
}

/// Max-norm error of `a` against `b` relative to `|b|`.
fn rel(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    rel_err(a, b, 1e-300)
}

// --- At rest -----------------------------------------------------------------

/// Body points (m, B) of the checks at rest: the ball centre, the body's
/// axis, and off it above and below the ball centre.
const POINTS: [[f64; 3]; 5] =
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.75], [0.31, -0.17, 0.52], [-1.2, 0.4, -0.25], [0.05, 2.0, 1.5]];

/// Headings and tilts (rad) of the checks at rest.
const HEADINGS: [f64; 4] = [0.0, 0.7, -2.4, 3.1];
const TILTS: [(f64, f64); 5] = [(0.3, 0.0), (0.0, -0.45), (0.2, 0.35), (-0.6, 0.5), (1.2, -1.0)];

/// At rest the reading is gravity alone: `(0, 0, g)` upright (at any
/// heading, and with `q_ddot` from the model for a balanced wheel set,
/// which rests there), `g R^T e_z` tilted with zero rates and zero
/// accelerations; at every body point.
struct AtRest;

impl RobotCheck for AtRest {
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let model = Ballbot::new(*p).unwrap();
        let g = p.gravity;
        for heading in HEADINGS {
            let mut upright = BallbotState::upright();
            upright.q[4] = heading;
            upright.q[0] = 0.4 * heading;
            let x = upright.to_array();
            let mut accelerations = vec![[0.0; DOF]];
            if model.is_balanced() {
                let (q, q_dot) = split_state(&x);
                let q_ddot = model.accelerations(q, q_dot, &[0.0; W]);
                assert!(q_ddot.iter().all(|v| v.abs() <= 1e-15), "{name}: upright is no rest: {q_ddot:?}");
                accelerations.push(q_ddot);
            }
            for q_ddot in &accelerations {
                for r in &POINTS {
                    let f = model.specific_force(&x, q_ddot, r);
                    let err = rel(&f, &[0.0, 0.0, g]);
                    assert!(err <= 1e-15, "{name}: upright, heading {heading}, at {r:?}: {f:?} ({err:e})");
                }
            }
        }
        for (px, py) in TILTS {
            for heading in HEADINGS {
                let mut state = BallbotState::tilted(px, py);
                state.q[4] = heading;
                let x = state.to_array();
                let expected = gravity_reference(&x, g);
                for r in &POINTS {
                    let f = model.specific_force(&x, &[0.0; DOF], r);
                    let err = rel(&f, &expected);
                    assert!(
                        err <= 1e-14,
                        "{name}: tilted {:?} at {r:?}: {f:?} vs {expected:?} ({err:e})",
                        state.q
                    );
                }
            }
        }
    }
}

#[test]
fn at_rest_the_specific_force_is_gravity_in_body_axes_at_every_point() {
    each_robot(&AtRest);
}

// --- Moving ------------------------------------------------------------------

/// The gyro's and the accelerometer's (at `r`) errors against the
/// references at state `x` under torques `tau` (the first `W` of them).
fn moving_errors<const W: usize>(
    model: &Ballbot<f64, W>,
    x: &[f64; STATES],
    tau: &[f64; 6],
    r: &[f64; 3],
) -> (f64, f64) {
    let (q, q_dot) = split_state(x);
    let q_ddot = model.accelerations(q, q_dot, &core::array::from_fn(|i| tau[i]));
    let gyro = rel(&model.body_angular_velocity(x), &gyro_reference(x));
    let reference = accelerometer_reference(x, &q_ddot, r, model.params().gravity);
    (gyro, rel(&model.specific_force(x, &q_ddot, r), &reference))
}

/// The errors of [`moving_errors`] for the robot `p` with three and five
/// equally spaced wheels, its own four, and (with the `irregular-wheels`
/// feature) five irregular ones: the worst of each.
fn moving_errors_on_wheel_sets(
    p: &BallbotParams<f64>,
    x: &[f64; STATES],
    tau: &[f64; 6],
    r: &[f64; 3],
) -> (f64, f64) {
    let mut errors = vec![
        moving_errors(
            &Ballbot::new(p.with_wheel_azimuths_deg(equally_spaced_deg::<3>(90.0))).unwrap(),
            x,
            tau,
            r,
        ),
        moving_errors(&Ballbot::new(*p).unwrap(), x, tau, r),
        moving_errors(
            &Ballbot::new(p.with_wheel_azimuths_deg(equally_spaced_deg::<5>(-7.0))).unwrap(),
            x,
            tau,
            r,
        ),
    ];
    if cfg!(feature = "irregular-wheels") {
        let irregular = p.with_wheel_azimuths_deg(common::robots::IRREGULAR_FIVE_DEG);
        errors.push(moving_errors(&Ballbot::new(irregular).unwrap(), x, tau, r));
    }
    errors.iter().fold((0.0, 0.0), |(a, b), &(g, f)| (f64::max(a, g), f64::max(b, f)))
}

proptest! {
    #![proptest_config(config(300))]

    /// The gyro reads `vee(R^T dR/dt)` to 1e-12, and the accelerometer at a
    /// random body point (each coordinate within 1.5 m) reads `R^T (p'' -
    /// g_vec)` to 1e-9 relative, at random robots, states and torques, on
    /// three-, four- and five-wheel sets (measured: 4e-16 and 2e-15).
    #[test]
    fn moving_readings_are_the_derivatives_of_the_body_pose(
        p in ballbot_params(),
        x in ballbot_state(),
        tau in proptest::array::uniform6(-1.0..1.0),
        r in uniform3(-1.5..1.5),
    ) {
        let (gyro, accelerometer) = moving_errors_on_wheel_sets(&p, &x, &tau, &r);
        prop_assert!(gyro <= 1e-12, "gyro {:e} at {:?}", gyro, x);
        prop_assert!(accelerometer <= 1e-9, "accelerometer {:e} at {:?}, r {:?}", accelerometer, x, r);
    }
}

// --- Against SymPy -----------------------------------------------------------

/// One case of `tests/fixtures/ballbot_dynamics.json` with the sensed values.
#[derive(Deserialize)]
struct SensingCase {
    set: usize,
    q: [f64; DOF],
    q_dot: [f64; DOF],
    q_ddot: [f64; DOF],
    body_angular_velocity: [f64; 3],
    /// At each of the fixture's `sensor_points`.
    specific_force: Vec<[f64; 3]>,
}

/// The fixture's fields these tests read (`common::Fixture` reads the rest).
#[derive(Deserialize)]
struct SensingFixture {
    parameter_order: Vec<String>,
    parameter_sets: Vec<ParamSet>,
    sensor_points: Vec<[f64; 3]>,
    cases: Vec<SensingCase>,
}

#[test]
fn readings_match_sympy_fixture() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/ballbot_dynamics.json");
    let fx: SensingFixture = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert!(fx.cases.len() >= 20 && fx.sensor_points.len() >= 3);
    let (mut worst_gyro, mut worst_force): (f64, f64) = (0.0, 0.0);
    for case in &fx.cases {
        let p = BallbotParams::from_array(&scalar_params(&fx.parameter_order, &fx.parameter_sets[case.set]));
        let model = Ballbot::new(p).unwrap();
        let x = BallbotState { q: case.q, q_dot: case.q_dot }.to_array();
        let gyro = rel(&model.body_angular_velocity(&x), &case.body_angular_velocity);
        assert!(gyro <= 1e-14, "gyro at {:?}: {gyro:e}", case.q);
        worst_gyro = worst_gyro.max(gyro);
        assert_eq!(case.specific_force.len(), fx.sensor_points.len());
        for (r, expected) in fx.sensor_points.iter().zip(&case.specific_force) {
            let err = rel(&model.specific_force(&x, &case.q_ddot, r), expected);
            assert!(err <= 1e-13, "specific force at {:?}, r {r:?}: {err:e}", case.q);
            worst_force = worst_force.max(err);
        }
    }
    eprintln!("worst relative error against SymPy: gyro {worst_gyro:e}, specific force {worst_force:e}");
}
