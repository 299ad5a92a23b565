//! The thesis's own ballbot model: the 2021 thesis's derivation done
//! literally (`docs/thesis-notes.md`, "The thesis's model").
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
use crate::models::ballbot::{split_state, BallbotState, INPUTS, STATES};
use crate::models::ParamError;
use crate::real::Real;
use crate::system::{BodyTilt, Dynamics, Linearize, WheelSpeeds};

pub use crate::generated::thesis_params::ThesisParams;

impl<T: Real> ThesisParams<T> {
    /// Checks that the parameters describe the thesis's robot geometry.
    ///
    /// Each value must be finite and meet the rule in its field's doc:
    /// lengths, masses and the gear ratio positive; the rotor inertia and
    /// `g` not negative; the motor tilt in (0, pi) rad. Unlike
    /// [`crate::BallbotParams::validate`] this cannot promise a regular
    /// model: the thesis's `A(q)` is indefinite in general and may be
    /// singular at some states, where the derivative is NaN.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_scalars()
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
        gen::energy(&self.cache, q, pi_dot)
    }

    /// Wheel rates `theta_i_dot` from the thesis's rolling constraints (rad/s).
    pub fn wheel_speeds(&self, x: &[T; STATES]) -> [T; INPUTS] {
        let (_, pi_dot) = split_state(x);
        gen::wheel_speeds(&self.cache, pi_dot)
    }
}

impl<T: Real> WheelSpeeds<T, STATES, INPUTS> for ThesisBallbot<T> {
    #[inline]
    fn wheel_speeds(&self, x: &[T; STATES]) -> [T; INPUTS] {
        ThesisBallbot::wheel_speeds(self, x)
    }
}

impl<T: Real> Dynamics<T, STATES, INPUTS> for ThesisBallbot<T> {
    /// `(pi_dot, pi_ddot)`; non-finite where `A(q)` is singular or the state
    /// is not finite.
    #[inline]
    fn derivative(&self, _t: T, x: &[T; STATES], tau: &[T; INPUTS]) -> [T; STATES] {
        let (q, pi_dot) = split_state(x);
        let pi_ddot = self.accelerations(q, pi_dot, tau);
        BallbotState { q: *pi_dot, q_dot: pi_ddot }.to_array()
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
        let (a, b) = self.implicit_equations(q, pi_dot, tau);
        let da = gen::inertia_jacobian(&self.cache, q);
        let (db_dq, db_dv) = gen::forcing_jacobian(&self.cache, q, pi_dot);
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
