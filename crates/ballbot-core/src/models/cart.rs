//! The two-wheeled cart (`docs/cart-model.md`), free or without slip.
//!
//! A rigid cart on a level floor, driven by two wheels on a common axle.
//! Generalised coordinates `q = (alpha, x, y)`: the heading (rad) and the
//! axle centre in the world (m). The cart frame has its origin at the axle
//! centre, x forward, y along the axle to the left; wheel 1 is on the right
//! at `(0, -l)`, wheel 2 on the left at `(0, +l)`, and each wheel torque
//! `tau_i` (N m) pushes the cart forward with `tau_i / r` at its wheel. The
//! centre of mass sits at `(c_x, c_y)` in the cart frame. The state is
//! `(q, q_dot)`, 6 numbers, in both contact models; the input is the two
//! wheel torques.
//!
//! * [`ContactModel::Free`]: nothing resists sideways motion (the seed
//!   document's model: a cart on omniwheels or casters).
//! * [`ContactModel::NoSlip`]: the wheels do not slide along the axle: the
//!   lateral speed of the axle centre `-x_dot sin(alpha) + y_dot cos(alpha)`
//!   is held by an ideal constraint force along the axle. The constraint acts
//!   on the accelerations, so it keeps the lateral speed a state starts with:
//!   start from a consistent state, [`CartState::rolling`] or
//!   [`CartState::at_rest`].
//!
//! The equations are derived in `codegen/` (see `docs/cart-model.md`).

use crate::array::from_fn;
use crate::generated::cart as gen;
use crate::models::ParamError;
use crate::real::Real;
use crate::system::{BodyTilt, Dynamics, Linearize, WheelSpeeds};

/// Number of states: `(q, q_dot)`.
pub const STATES: usize = 6;
/// Number of inputs: wheel torques.
pub const INPUTS: usize = 2;

/// Number of coordinates `q`.
pub const DOF: usize = STATES / 2;

/// The states' names, in the order of the state `x`: the coordinates of
/// [`q`], then their rates.
pub const STATE_NAMES: [&str; STATES] = ["alpha", "x", "y", "alpha_dot", "x_dot", "y_dot"];

/// Indices of the coordinates in `q` (and in the state `x`).
pub mod q {
    /// Heading (rad).
    pub const ALPHA: usize = 0;
    /// Axle centre x on the floor (m).
    pub const X: usize = 1;
    /// Axle centre y on the floor (m).
    pub const Y: usize = 2;
}

pub use crate::generated::cart_params::CartParams;

impl<T: Real> CartParams<T> {
    /// Checks that the parameters describe a physical cart.
    ///
    /// Each value must be finite and meet the rule in its field's doc (mass,
    /// inertia, half track and wheel radius positive; the frictions not
    /// negative); and the centre of mass must lie between the wheels,
    /// `|c_y| < l`: a cart on two wheels (and casters between them) whose
    /// centre of mass lies outside the wheel track tips over a wheel, which
    /// this planar model cannot represent.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_scalars()?;
        if self.com_y.abs() >= self.half_track {
            return Err(ParamError::new(
                "com_y",
                self.com_y,
                "must lie between the wheels, |com_y| < half_track (else the cart tips over a wheel)",
            ));
        }
        Ok(())
    }
}

/// How the wheels meet the floor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactModel {
    /// Heading and position are independent: the cart may slide sideways freely.
    Free,
    /// The wheels do not slide along the axle (a differential-drive cart):
    /// an ideal lateral constraint force at the axle centre.
    NoSlip,
}

/// A cart state in named halves; [`Dynamics`] works on its flat form
/// `[alpha, x, y, alpha_dot, x_dot, y_dot]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartState<T> {
    /// `q = (alpha, x, y)` (rad, m, m).
    pub q: [T; 3],
    /// `q_dot` (rad/s, m/s, m/s).
    pub q_dot: [T; 3],
}

impl<T: Real> CartState<T> {
    /// At rest at `(x, y)` (m) with heading `alpha` (rad).
    pub fn at_rest(alpha: T, x: T, y: T) -> Self {
        Self { q: [alpha, x, y], q_dot: [T::zero(); 3] }
    }

    /// Moving without slip: the axle centre at `forward_speed` (m/s) along
    /// the heading, turning at `turn_rate` (rad/s). The state that
    /// [`ContactModel::NoSlip`] needs to start from (its lateral speed is 0);
    /// valid for the free model too.
    pub fn rolling(alpha: T, x: T, y: T, forward_speed: T, turn_rate: T) -> Self {
        Self {
            q: [alpha, x, y],
            q_dot: [turn_rate, forward_speed * alpha.cos(), forward_speed * alpha.sin()],
        }
    }

    /// Speed of the axle centre along the heading (m/s).
    pub fn forward_speed(&self) -> T {
        let a = self.q[0];
        self.q_dot[1] * a.cos() + self.q_dot[2] * a.sin()
    }

    /// Speed of the axle centre along the axle, to the left (m/s); zero
    /// without slip.
    pub fn lateral_speed(&self) -> T {
        let a = self.q[0];
        self.q_dot[2] * a.cos() - self.q_dot[1] * a.sin()
    }

    /// From the flat state vector.
    #[inline(always)]
    pub fn from_array(x: &[T; STATES]) -> Self {
        Self { q: [x[0], x[1], x[2]], q_dot: [x[3], x[4], x[5]] }
    }

    /// The flat state vector.
    #[inline(always)]
    pub fn to_array(&self) -> [T; STATES] {
        [self.q[0], self.q[1], self.q[2], self.q_dot[0], self.q_dot[1], self.q_dot[2]]
    }
}

#[inline(always)]
fn dot3<T: Real>(a: &[T; 3], b: &[T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The cart: validated parameters, the contact model and the cached
/// parameter terms.
#[derive(Clone, Debug)]
pub struct Cart<T> {
    params: CartParams<T>,
    contact: ContactModel,
    cache: [T; gen::CACHE_LEN],
}

impl<T: Real> Cart<T> {
    /// Validates `params` and precomputes every parameter-only term;
    /// rejects a set whose model is not finite at rest (terms that overflow
    /// or underflow).
    pub fn new(params: CartParams<T>, contact: ContactModel) -> Result<Self, ParamError> {
        params.validate()?;
        let model = Self { params, contact, cache: gen::cache(&params.to_array()) };
        super::finite_at_rest(model, &CartParams::<T>::NAMES, &params.to_array())
    }

    /// The parameters the model was built with.
    pub fn params(&self) -> &CartParams<T> {
        &self.params
    }

    /// The contact model.
    pub fn contact(&self) -> ContactModel {
        self.contact
    }

    /// Mass matrix `M(q)` of `M q_ddot + C q_dot = E tau + Q_f`, symmetric
    /// positive definite (`det M = m^2 I`).
    pub fn mass_matrix(&self, q: &[T; 3]) -> [[T; 3]; 3] {
        gen::mass_matrix(&self.cache, q)
    }

    /// Velocity-product terms `C(q, q_dot) q_dot` (N m, N, N).
    pub fn velocity_terms(&self, q: &[T; 3], q_dot: &[T; 3]) -> [T; 3] {
        gen::velocity_terms(&self.cache, q, q_dot)
    }

    /// `E(q)` (3 x 2): the generalised force `E tau` of the wheel torques.
    pub fn input_matrix(&self, q: &[T; 3]) -> [[T; INPUTS]; 3] {
        gen::input_matrix(&self.cache, q)
    }

    /// Generalised viscous friction force `Q_f` of the wheels and the yaw.
    pub fn friction_force(&self, q: &[T; 3], q_dot: &[T; 3]) -> [T; 3] {
        gen::friction_force(&self.cache, q, q_dot)
    }

    /// `F = E tau - C q_dot + Q_f`, the right-hand side of `M q_ddot = F`
    /// before any constraint force.
    pub fn forcing(&self, q: &[T; 3], q_dot: &[T; 3], tau: &[T; INPUTS]) -> [T; 3] {
        let e = self.input_matrix(q);
        let c = self.velocity_terms(q, q_dot);
        let fr = self.friction_force(q, q_dot);
        from_fn(|i| e[i][0] * tau[0] + e[i][1] * tau[1] - c[i] + fr[i])
    }

    /// `q_ddot` and the lateral constraint force `lambda` (N, along the
    /// cart's y axis at the axle centre; 0 for the free model), from
    /// `M q_ddot = F + A^T lambda`, `A q_ddot = beta` (one generated
    /// `L D L^T` factorisation of `M`, non-finite unless `M` is positive
    /// definite).
    fn solve(&self, q: &[T; 3], q_dot: &[T; 3], tau: &[T; INPUTS]) -> ([T; 3], T) {
        let factor = gen::ldl(&self.mass_matrix(q));
        let y_f = gen::ldl_solve(&factor, &self.forcing(q, q_dot, tau));
        match self.contact {
            ContactModel::Free => (y_f, T::zero()),
            ContactModel::NoSlip => {
                let (a, beta) = gen::no_slip_constraint(q, q_dot);
                let y_a = gen::ldl_solve(&factor, &a);
                let lambda = (beta - dot3(&a, &y_f)) / dot3(&a, &y_a);
                (from_fn(|i| y_f[i] + lambda * y_a[i]), lambda)
            }
        }
    }

    /// Generalised accelerations `q_ddot` (rad/s^2, m/s^2, m/s^2).
    #[inline]
    pub fn accelerations(&self, q: &[T; 3], q_dot: &[T; 3], tau: &[T; INPUTS]) -> [T; 3] {
        self.solve(q, q_dot, tau).0
    }

    /// The force the floor applies at the axle centre along the cart's y
    /// axis to stop the sideways slide (N); 0 for the free model.
    pub fn lateral_force(&self, x: &[T; STATES], tau: &[T; INPUTS]) -> T {
        let s = CartState::from_array(x);
        self.solve(&s.q, &s.q_dot, tau).1
    }

    /// Kinetic energy (J); the cart has no potential energy.
    pub fn kinetic_energy(&self, x: &[T; STATES]) -> T {
        let s = CartState::from_array(x);
        gen::kinetic_energy(&self.cache, &s.q, &s.q_dot)
    }

    /// Rolling rates of wheels 1 (right) and 2 (left) (rad/s), positive
    /// driving forward: the forward speed of each contact point over `r`,
    /// `E(q)^T q_dot`. In the no-slip model these are the wheels' spin rates;
    /// the wheel power is `tau . omega` in both models.
    pub fn wheel_speeds(&self, x: &[T; STATES]) -> [T; INPUTS] {
        let s = CartState::from_array(x);
        gen::wheel_speeds(&self.cache, &s.q, &s.q_dot)
    }

    /// `f(X)` of the affine form `X_dot = f(X) + g(X) tau`: `(q_dot, q_ddot
    /// at zero torque)`, from the symbolic inverse of the mass matrix (free)
    /// or the projection that eliminates the constraint force (no-slip).
    pub fn drift(&self, x: &[T; STATES]) -> [T; STATES] {
        let s = CartState::from_array(x);
        let a = match self.contact {
            ContactModel::Free => gen::free_drift(&self.cache, &s.q, &s.q_dot),
            ContactModel::NoSlip => gen::no_slip_drift(&self.cache, &s.q, &s.q_dot),
        };
        CartState { q: s.q_dot, q_dot: a }.to_array()
    }

    /// `g(X)` of the affine form (6 x 2): zero above, `d q_ddot / d tau` below;
    /// it depends on the heading only.
    pub fn input_gain(&self, x: &[T; STATES]) -> [[T; INPUTS]; STATES] {
        let q = [x[0], x[1], x[2]];
        let g = match self.contact {
            ContactModel::Free => gen::free_input_gain(&self.cache, &q),
            ContactModel::NoSlip => gen::no_slip_input_gain(&self.cache, &q),
        };
        let zero = [T::zero(); INPUTS];
        [zero, zero, zero, g[0], g[1], g[2]]
    }
}

impl<T: Real> WheelSpeeds<T, STATES, INPUTS> for Cart<T> {
    #[inline]
    fn wheel_speeds(&self, x: &[T; STATES]) -> [T; INPUTS] {
        Cart::wheel_speeds(self, x)
    }
}

impl<T: Real> Dynamics<T, STATES, INPUTS> for Cart<T> {
    /// `(q_dot, q_ddot)`, with `q_ddot` from the numerical solve of Lagrange's
    /// equations (and of the multiplier for [`ContactModel::NoSlip`]).
    #[inline]
    fn derivative(&self, _t: T, x: &[T; STATES], tau: &[T; INPUTS]) -> [T; STATES] {
        let s = CartState::from_array(x);
        let q_ddot = self.accelerations(&s.q, &s.q_dot, tau);
        CartState { q: s.q_dot, q_dot: q_ddot }.to_array()
    }
}

impl<T: Real> Linearize<T, STATES, INPUTS> for Cart<T> {
    /// Exact Jacobians of the generated `q_ddot(q, q_dot, tau)` and `g(X)`.
    fn jacobians(
        &self,
        x: &[T; STATES],
        tau: &[T; INPUTS],
    ) -> ([[T; STATES]; STATES], [[T; INPUTS]; STATES]) {
        let s = CartState::from_array(x);
        let (by_q, by_qd) = match self.contact {
            ContactModel::Free => gen::free_jacobians(&self.cache, &s.q, &s.q_dot, tau),
            ContactModel::NoSlip => gen::no_slip_jacobians(&self.cache, &s.q, &s.q_dot, tau),
        };
        let mut a = [[T::zero(); STATES]; STATES];
        for i in 0..3 {
            a[i][3 + i] = T::one();
            a[3 + i][..3].copy_from_slice(&by_q[i]);
            a[3 + i][3..].copy_from_slice(&by_qd[i]);
        }
        (a, self.input_gain(x))
    }
}

impl<T: Real> BodyTilt<T, STATES> for Cart<T> {
    /// Always 0: the planar cart stands on its wheels and cannot fall
    /// (validation keeps its centre of mass between them), so a
    /// [`crate::sim::Simulation`] of it never ends with
    /// [`crate::sim::Outcome::Fell`].
    #[inline]
    fn tilt(&self, _x: &[T; STATES]) -> T {
        T::zero()
    }
}
