//! The thesis's own ballbot model: the 2021 thesis's derivation done
//! literally (`shared/spec/thesis-notes.md`, "the thesis model variant").
//!
//! Use it to reproduce the thesis's published equations and experiments and
//! to see what its errors change, not to design a controller for a robot:
//! its gravity term `m_robot g d_torobot (1 - cos psi)` has no slope at the
//! upright (the linearised model has no inverted-pendulum term, all
//! open-loop eigenvalues are zero), its inertia matrices carry the axial
//! moments where second moments belong, its rotor inertia is 17 kg m^2 per
//! wheel, and its ball-position equations contain neither torques nor
//! gravity. [`crate::Ballbot`] is the physical model.
//!
//! The state layout and the inputs are the physical model's
//! ([`BallbotState`]): `(x, y, psi_x, psi_y, psi_z)` (m, m, rad, rad, rad),
//! their rates (the thesis's pseudo-velocities `pi_dot`), and the four motor
//! torques `m_1..m_4` (N m). The equations are implicit,
//! `A(q) pi_ddot = b(q, pi_dot, tau)`, solved here by LU with partial
//! pivoting, because the thesis's `A` is not positive definite in general.

use crate::generated::thesis as gen;
use crate::linalg::{lu_solve, Mat};
use crate::models::ballbot::{split_state, BallbotState, ParamError, INPUTS, STATES};
use crate::real::Real;
use crate::system::{BodyTilt, Dynamics, Linearize};

/// Parameters of the thesis model (section 1.4), SI units, one value for
/// all four wheels, with the thesis's symbols.
///
/// `Default` gives the thesis's values, with the motor tilt read as
/// 2.2492 rad and `I_rot = 2.38` kg m^2 as printed (the readings of
/// `thesis-notes.md` that reproduce every printed coefficient).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisParams<T> {
    /// Ball radius `r_ball` (m). Its only role in the thesis's equations,
    /// `I_ball / r_ball^2` with `I_ball = 2/3 m_ball r_ball^2`, cancels it.
    pub ball_radius: T,
    /// Distance from the ball centre to the motor mounts along the body axis `d_torobot` (m).
    pub body_offset: T,
    /// Distance from the body axis to the back of each motor `d_toengine` (m).
    pub motor_offset: T,
    /// Motor tilt against the body's base plane `alpha` (rad), in (0, pi).
    pub motor_tilt: T,
    /// Distance from the back of a motor to its wheel centre `d_engine` (m).
    pub motor_length: T,
    /// Omniwheel radius `r_wheel` (m).
    pub wheel_radius: T,
    /// Ball mass `m_ball` (kg).
    pub ball_mass: T,
    /// Body mass `m_robot` (kg).
    pub body_mass: T,
    /// Body (solid cylinder) length `l_robot` (m).
    pub body_length: T,
    /// Body (solid cylinder) radius `r_robot` (m).
    pub body_radius: T,
    /// Distance from the ball centre to the body's centre of mass `d_cm` (m).
    pub body_com_height: T,
    /// Mass of one omniwheel `m_wheel` (kg).
    pub wheel_mass: T,
    /// Omniwheel width `l_wheel` (m).
    pub wheel_width: T,
    /// Gear ratio of each motor `i`.
    pub gear_ratio: T,
    /// Rotor inertia of each motor `I_rot` (kg m^2; the thesis's 2.38).
    pub rotor_inertia: T,
    /// Gravitational acceleration `g` (m/s^2).
    pub gravity: T,
}

impl<T: Real> Default for ThesisParams<T> {
    fn default() -> Self {
        Self {
            ball_radius: T::lit(0.25),
            body_offset: T::lit(0.35),
            motor_offset: T::lit(0.15),
            motor_tilt: T::lit(2.2492),
            motor_length: T::lit(0.08),
            wheel_radius: T::lit(0.035),
            ball_mass: T::lit(1.5),
            body_mass: T::lit(10.0),
            body_length: T::lit(0.5),
            body_radius: T::lit(0.15),
            body_com_height: T::lit(0.75),
            wheel_mass: T::lit(0.06),
            wheel_width: T::lit(0.03),
            gear_ratio: T::lit(2.7),
            rotor_inertia: T::lit(2.38),
            gravity: T::lit(9.806),
        }
    }
}

impl<T: Real> ThesisParams<T> {
    /// Field names, in [`Self::to_array`] order.
    pub const NAMES: [&'static str; gen::PARAM_LEN] = [
        "ball_radius",
        "body_offset",
        "motor_offset",
        "motor_tilt",
        "motor_length",
        "wheel_radius",
        "ball_mass",
        "body_mass",
        "body_length",
        "body_radius",
        "body_com_height",
        "wheel_mass",
        "wheel_width",
        "gear_ratio",
        "rotor_inertia",
        "gravity",
    ];

    /// The parameters in the order the generated code reads them.
    pub fn to_array(&self) -> [T; gen::PARAM_LEN] {
        [
            self.ball_radius,
            self.body_offset,
            self.motor_offset,
            self.motor_tilt,
            self.motor_length,
            self.wheel_radius,
            self.ball_mass,
            self.body_mass,
            self.body_length,
            self.body_radius,
            self.body_com_height,
            self.wheel_mass,
            self.wheel_width,
            self.gear_ratio,
            self.rotor_inertia,
            self.gravity,
        ]
    }

    /// Parameters from an array in [`Self::to_array`] order.
    pub fn from_array(p: &[T; gen::PARAM_LEN]) -> Self {
        Self {
            ball_radius: p[0],
            body_offset: p[1],
            motor_offset: p[2],
            motor_tilt: p[3],
            motor_length: p[4],
            wheel_radius: p[5],
            ball_mass: p[6],
            body_mass: p[7],
            body_length: p[8],
            body_radius: p[9],
            body_com_height: p[10],
            wheel_mass: p[11],
            wheel_width: p[12],
            gear_ratio: p[13],
            rotor_inertia: p[14],
            gravity: p[15],
        }
    }

    /// Checks that the parameters describe the thesis's robot geometry.
    ///
    /// Every value must be finite; lengths, masses and the gear ratio
    /// positive; the rotor inertia and `g` not negative; the motor tilt in
    /// (0, pi) rad. Unlike [`crate::BallbotParams::validate`] this cannot
    /// promise a regular model: the thesis's `A(q)` is indefinite in general
    /// and may be singular at some states, where the derivative is NaN.
    pub fn validate(&self) -> Result<(), ParamError> {
        let err = |field, v: T, reason| ParamError { field, wheel: None, value: v.to_f64(), reason };
        for (name, v) in Self::NAMES.iter().zip(self.to_array()) {
            if !v.is_finite() {
                return Err(err(name, v, "must be finite"));
            }
        }
        let zero = T::zero();
        for (name, v) in Self::NAMES.iter().zip(self.to_array()) {
            let rule = match *name {
                "motor_tilt" => None,
                "rotor_inertia" | "gravity" => Some((v < zero, "must not be negative")),
                _ => Some((v <= zero, "must be positive")),
            };
            if let Some((true, reason)) = rule {
                return Err(err(name, v, reason));
            }
        }
        if self.motor_tilt <= zero || self.motor_tilt >= T::lit(core::f64::consts::PI) {
            return Err(err("motor_tilt", self.motor_tilt, "must lie in (0, pi) rad"));
        }
        Ok(())
    }
}

/// The thesis model: validated parameters and their cached terms.
#[derive(Clone, Debug)]
pub struct ThesisBallbot<T> {
    params: ThesisParams<T>,
    cache: [T; gen::CACHE_LEN],
}

impl<T: Real> ThesisBallbot<T> {
    /// Validates `params` and precomputes every parameter-only term;
    /// rejects a set whose model is not finite at rest (terms that overflow
    /// or underflow).
    pub fn new(params: ThesisParams<T>) -> Result<Self, ParamError> {
        params.validate()?;
        let model = Self { params, cache: gen::cache(&params.to_array()) };
        super::finite_at_rest(model, &ThesisParams::<T>::NAMES, &params.to_array())
    }

    /// The parameters the model was built with.
    pub fn params(&self) -> &ThesisParams<T> {
        &self.params
    }

    /// The thesis's implicit equations `A(q) pi_ddot = b(q, pi_dot, tau)`:
    /// `(A, b)`, each row in the units of its equation.
    #[inline]
    pub fn implicit_equations(
        &self,
        q: &[T; 5],
        pi_dot: &[T; 5],
        tau: &[T; INPUTS],
    ) -> (Mat<T, 5, 5>, [T; 5]) {
        gen::implicit_equations(&self.cache, q, pi_dot, tau)
    }

    /// `pi_ddot = A^-1 b`; NaN where `A` is singular.
    #[inline]
    pub fn accelerations(&self, q: &[T; 5], pi_dot: &[T; 5], tau: &[T; INPUTS]) -> [T; 5] {
        let (a, b) = self.implicit_equations(q, pi_dot, tau);
        match lu_solve(&a, &b.map(|v| [v])) {
            Some(x) => x.map(|row| row[0]),
            None => [T::lit(f64::NAN); 5],
        }
    }

    /// The thesis's Q1 per unit motor torque (5 x 4, constant): psi_x from
    /// wheels 2 and 4, psi_y from wheels 1 and 3 (lever
    /// `(d_torobot + d_engine cos alpha) / r_wheel`), psi_z from all four
    /// (lever `(d_torobot + d_engine sin alpha) / r_wheel`); none on x, y.
    pub fn input_matrix(&self) -> Mat<T, 5, INPUTS> {
        gen::input_matrix(&self.cache)
    }

    /// Kinetic energy of the thesis's `H_i`, `1/2 sum tr(T_i' H_i T_i'^T)`,
    /// and the potential of its gravity term Q2,
    /// `-m_robot g d_torobot (psi - sin psi)` over both tilts: `(T, V)` (J).
    /// With no torque `T + V` is conserved.
    pub fn energy(&self, x: &[T; STATES]) -> (T, T) {
        let (q, pi_dot) = split_state(x);
        gen::energy(&self.cache, &q, &pi_dot)
    }

    /// Wheel rates `theta_i_dot` from the thesis's rolling constraints (rad/s).
    pub fn wheel_speeds(&self, x: &[T; STATES]) -> [T; INPUTS] {
        let (_, pi_dot) = split_state(x);
        gen::wheel_speeds(&self.cache, &pi_dot)
    }
}

impl<T: Real> Dynamics<T, STATES, INPUTS> for ThesisBallbot<T> {
    /// `(pi_dot, pi_ddot)`; non-finite where `A(q)` is singular or the state
    /// is not finite.
    #[inline]
    fn derivative(&self, _t: T, x: &[T; STATES], tau: &[T; INPUTS]) -> [T; STATES] {
        let (q, pi_dot) = split_state(x);
        let pi_ddot = self.accelerations(&q, &pi_dot, tau);
        BallbotState { q: pi_dot, q_dot: pi_ddot }.to_array()
    }
}

impl<T: Real> Linearize<T, STATES, INPUTS> for ThesisBallbot<T> {
    /// Exact Jacobians from the generated `dA/dq`, `db/dq`, `db/dpi_dot` and
    /// `db/dtau`: `d pi_ddot / d q_j = A^-1 (db/dq_j - dA/dq_j pi_ddot)`, all
    /// columns from one LU factorisation. NaN where `A` is singular.
    fn jacobians(
        &self,
        x: &[T; STATES],
        tau: &[T; INPUTS],
    ) -> (Mat<T, STATES, STATES>, Mat<T, STATES, INPUTS>) {
        let (q, pi_dot) = split_state(x);
        let (a, b) = self.implicit_equations(&q, &pi_dot, tau);
        let da = gen::inertia_jacobian(&self.cache, &q);
        let (db_dq, db_dv) = gen::forcing_jacobian(&self.cache, &q, &pi_dot);
        let db_du = self.input_matrix();
        let nan = T::lit(f64::NAN);
        let pi_ddot = lu_solve(&a, &b.map(|v| [v])).map_or([nan; 5], |x| x.map(|row| row[0]));
        // Right-hand sides: 5 columns for q, 5 for pi_dot, 4 for tau.
        let mut rhs = [[T::zero(); STATES + INPUTS]; 5];
        for (i, row) in rhs.iter_mut().enumerate() {
            for j in 0..5 {
                let da_ddot = (0..5).fold(T::zero(), |s, k| s + da[j][i][k] * pi_ddot[k]);
                row[j] = db_dq[i][j] - da_ddot;
                row[5 + j] = db_dv[i][j];
            }
            row[STATES..].copy_from_slice(&db_du[i]);
        }
        let cols = lu_solve(&a, &rhs).unwrap_or([[nan; STATES + INPUTS]; 5]);
        let mut jac_x = [[T::zero(); STATES]; STATES];
        let mut jac_u = [[T::zero(); INPUTS]; STATES];
        for i in 0..5 {
            jac_x[i][5 + i] = T::one();
            jac_x[5 + i].copy_from_slice(&cols[i][..STATES]);
            jac_u[5 + i].copy_from_slice(&cols[i][STATES..]);
        }
        (jac_x, jac_u)
    }
}

impl<T: Real> BodyTilt<T, STATES> for ThesisBallbot<T> {
    /// `acos(cos psi_x cos psi_y)`: the angle between the body's z axis and
    /// the vertical (rad), as for the physical model (the same `T2'`).
    #[inline]
    fn tilt(&self, x: &[T; STATES]) -> T {
        (x[2].cos() * x[3].cos()).acos()
    }
}
