//! The physical omniwheel ballbot (`docs/model.md`), for
//! any wheel set.
//!
//! A body balancing on a ball that rolls on the floor without slip or spin,
//! driven by `W >= 3` omniwheels pressed on the ball at the contact zenith
//! angle `theta_c`, wheel `i` at azimuth `beta_i` in the body's x-y plane
//! (from +x toward +y). Generalised coordinates `q = (x, y, psi_x, psi_y,
//! psi_z)` (indices in [`q`]): the ball centre on the floor (m) and the body
//! orientation `R = Rx(psi_x) Ry(psi_y) Rz(psi_z)` (rad: two tilts and the
//! heading). The state is `(q, q_dot)`, [`STATES`] numbers (`q_dot[i]` at
//! [`rate`]`(i)`); the input is the `W` wheel torques (N m).
//!
//! # The wheel set
//!
//! The wheel count is the const parameter `W` of [`BallbotParams`] and
//! [`Ballbot`], defaulting to the thesis's four wheels at (90, 0, 270, 180)
//! deg ([`THESIS_AZIMUTHS_DEG`]), so `Ballbot<f64>` is the thesis robot and
//! its state and input sizes are [`STATES`] and [`INPUTS`]. Another set:
//!
//! ```
//! use ballbot_core::models::ballbot::{Ballbot, BallbotParams};
//! let params = BallbotParams::<f64>::default().with_wheel_azimuths_deg([90.0, 210.0, 330.0]);
//! let robot: Ballbot<f64, 3> = Ballbot::new(params)?;
//! let x_dot = ballbot_core::Dynamics::derivative(&robot, 0.0, &[0.0; 10], &[0.1, 0.0, -0.1]);
//! # assert!(x_dot.iter().all(|v| v.is_finite()));
//! # Ok::<(), ballbot_core::ParamError>(())
//! ```
//!
//! One generated file serves every wheel set: the set enters the equations
//! through its moments (`n`, `sum cos beta_i`, `sum sin beta_i`,
//! `sum cos^2 beta_i`, `sum sin beta_i cos beta_i`, in the parameter cache)
//! and the torques through the summed torque axis `w = sum_i tau_i a_i`
//! ([`Ballbot::torque_axis`]), so the per-wheel work is `3 W` multiplies.
//! A *balanced* set (`sum e_r = 0`, `sum e_r e_r^T = (n/2) I`: every equally
//! spaced set of three or more) takes a shorter generated path than an
//! irregular one ([`Ballbot::is_balanced`]). The general path comes with the
//! default `irregular-wheels` feature; a build without it (the firmware
//! example, for flash) admits balanced sets only.
//!
//! An irregular set whose wheels' centroid is off the body axis has no
//! upright equilibrium at zero torque: the wheels' weight tilts the body.
//! [`Ballbot::trim`] gives the rest state that holds (the body tilted so
//! that the centre of mass of body and wheels is over the ball centre, at
//! zero torque); linearise there (or use
//! [`crate::control::linearize_at_equilibrium`], which refuses a point that
//! is no equilibrium).

use crate::array::from_fn;
use crate::generated::ballbot as gen;
use crate::linalg::max_abs;
use crate::real::Real;
use crate::system::{BodyTilt, Dynamics, Linearize, WheelSpeeds};

/// Calls the balanced version of a generated function for a balanced wheel
/// set, else the general one (which exists with the `irregular-wheels`
/// feature; without it [`Ballbot::new`] admits balanced sets only).
///
/// The general call stays out of line, so that the balanced path, the common
/// one, is inlined into its caller as if it were the only one.
macro_rules! by_layout {
    ($model:expr, $balanced:path, $general:path, ($($arg:expr),*)) => {{
        #[cfg(feature = "irregular-wheels")]
        let value = if $model.balanced { $balanced($($arg),*) } else { out_of_line(|| $general($($arg),*)) };
        #[cfg(not(feature = "irregular-wheels"))]
        let value = $balanced($($arg),*);
        value
    }};
}

/// Calls `f` in a function of its own (see `by_layout`).
#[cfg(feature = "irregular-wheels")]
#[inline(never)]
fn out_of_line<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Degrees of freedom: `q = (x, y, psi_x, psi_y, psi_z)`.
pub const DOF: usize = 5;
/// Number of states: `(q, q_dot)`.
pub const STATES: usize = 2 * DOF;
/// Wheels of the default (thesis) robot.
pub const DEFAULT_WHEELS: usize = 4;
/// Number of inputs of the default robot: one torque per wheel.
pub const INPUTS: usize = DEFAULT_WHEELS;
/// The fewest wheels that can drive both tilts and the heading.
pub const MIN_WHEELS: usize = 3;
/// The most wheels [`with_wheel_count!`](crate::with_wheel_count) turns
/// into a type: the wheel counts a robot chosen at run time may have.
pub const MAX_WHEELS: usize = 6;
/// The thesis's wheel azimuths (deg): wheel 1 on +y, 2 on +x, 3 on -y, 4 on -x.
pub const THESIS_AZIMUTHS_DEG: [f64; DEFAULT_WHEELS] = [90.0, 0.0, 270.0, 180.0];

/// Runs `$body` with `$W` a `const usize` equal to the wheel count `$n`
/// known only at run time, for every count from [`MIN_WHEELS`] to
/// [`MAX_WHEELS`]; any other count runs `$other`.
///
/// ```
/// use ballbot_core::{with_wheel_count, Ballbot, BallbotParams};
/// let azimuths = [90.0, 210.0, 330.0];
/// let rank = with_wheel_count!(azimuths.len(), W => {
///     let degrees: [f64; W] = core::array::from_fn(|i| azimuths[i]);
///     let robot: Ballbot<f64, W> =
///         Ballbot::new(BallbotParams::default().with_wheel_azimuths_deg(degrees)).unwrap();
///     robot.params().wheel_azimuths.len()
/// }, else 0);
/// assert_eq!(rank, 3);
/// ```
#[macro_export]
macro_rules! with_wheel_count {
    ($n:expr, $W:ident => $body:expr, else $other:expr) => {
        match $n {
            3 => {
                const $W: usize = 3;
                $body
            }
            4 => {
                const $W: usize = 4;
                $body
            }
            5 => {
                const $W: usize = 5;
                $body
            }
            6 => {
                const $W: usize = 6;
                $body
            }
            _ => $other,
        }
    };
}

// The macro's arms are the counts from MIN_WHEELS to MAX_WHEELS.
const _: () = assert!(MIN_WHEELS == 3 && MAX_WHEELS == 6);

/// Indices of the generalised coordinates in `q` (and in the state `x`).
pub mod q {
    /// Ball centre x on the floor (m).
    pub const X: usize = 0;
    /// Ball centre y on the floor (m).
    pub const Y: usize = 1;
    /// Tilt about the world x axis (rad).
    pub const PSI_X: usize = 2;
    /// Tilt about the once-turned y axis (rad).
    pub const PSI_Y: usize = 3;
    /// Heading about the body's z axis (rad).
    pub const PSI_Z: usize = 4;
    /// The three body angles `(psi_x, psi_y, psi_z)`, in order.
    pub const ANGLES: [usize; 3] = [PSI_X, PSI_Y, PSI_Z];
}

/// The states' names, in the order of the state `x`: the coordinates of
/// [`q`], then their rates.
pub const STATE_NAMES: [&str; STATES] =
    ["x", "y", "psi_x", "psi_y", "psi_z", "x_dot", "y_dot", "psi_x_dot", "psi_y_dot", "psi_z_dot"];

/// Index in the state `x` of the rate of coordinate `i` (a [`q`] index).
#[inline(always)]
pub const fn rate(i: usize) -> usize {
    DOF + i
}

/// Smallest spread of the wheels' directions accepted by
/// [`BallbotParams::validate`]: the smaller eigenvalue of the covariance of
/// the points `e_r(beta_i)` on the unit circle (1/2 for an equally spaced
/// set, 0 when they lie on one line, i.e. fewer than three distinct
/// azimuths, and the input matrix loses rank). At `1e-4` the wheels' thinnest
/// spread is 1% of the ball radius: the torques for a unit axis command stay
/// below about 100 times the command, and inverting `A A^T` (condition
/// about `1 / spread`) keeps four digits in f32.
pub const MIN_WHEEL_SPREAD: f64 = 1e-4;

pub use crate::generated::ballbot_params::BallbotParams;
/// The models' parameter error, also here where it was first defined.
pub use crate::models::ParamError;

impl<T: Real> BallbotParams<T> {
    /// Parameters of the thesis's four-wheel robot from its primitive description: a solid cylinder
    /// body of `(radius, length)` (m), solid-disc wheels of
    /// `(radius (m), mass (kg), width (m))` with `reflected_rotor` inertia
    /// `gear^2 I_rot` added to their spin (kg m^2), and the contact zenith in
    /// degrees.
    #[allow(clippy::too_many_arguments)]
    pub fn with_cylinder_body(
        ball_radius: f64,
        ball_mass: f64,
        ball_inertia_factor: f64,
        body_mass: f64,
        body_com_height: f64,
        (body_radius, body_length): (f64, f64),
        (wheel_radius, wheel_mass, wheel_width): (f64, f64, f64),
        reflected_rotor: f64,
        contact_zenith_deg: f64,
        gravity: f64,
    ) -> Self {
        let tilt_inertia = body_mass * (3.0 * body_radius * body_radius + body_length * body_length) / 12.0;
        let r2 = wheel_radius * wheel_radius;
        Self {
            ball_radius: T::lit(ball_radius),
            ball_mass: T::lit(ball_mass),
            ball_inertia_factor: T::lit(ball_inertia_factor),
            body_mass: T::lit(body_mass),
            body_com_height: T::lit(body_com_height),
            body_inertia_x: T::lit(tilt_inertia),
            body_inertia_y: T::lit(tilt_inertia),
            body_inertia_z: T::lit(body_mass * body_radius * body_radius / 2.0),
            wheel_radius: T::lit(wheel_radius),
            wheel_mass: T::lit(wheel_mass),
            wheel_spin_inertia: T::lit(wheel_mass * r2 / 2.0 + reflected_rotor),
            wheel_transverse_inertia: T::lit(wheel_mass * (3.0 * r2 + wheel_width * wheel_width) / 12.0),
            contact_zenith: T::lit(contact_zenith_deg.to_radians()),
            gravity: T::lit(gravity),
            wheel_azimuths: THESIS_AZIMUTHS_DEG.map(|d| T::lit(d.to_radians())),
        }
    }

    /// The scalar parameters from an array in [`Self::to_array`] order,
    /// with the thesis's wheel set.
    pub fn from_array(p: &[T; gen::PARAM_LEN]) -> Self {
        Self::from_parts(p, THESIS_AZIMUTHS_DEG.map(|d| T::lit(d.to_radians())))
    }
}

impl<T: Real, const W: usize> BallbotParams<T, W> {
    /// The same robot with another wheel set: azimuths in rad.
    pub fn with_wheel_azimuths<const V: usize>(&self, wheel_azimuths: [T; V]) -> BallbotParams<T, V> {
        BallbotParams::from_parts(&self.to_array(), wheel_azimuths)
    }

    /// The same robot with another wheel set: azimuths in degrees.
    pub fn with_wheel_azimuths_deg<const V: usize>(&self, degrees: [f64; V]) -> BallbotParams<T, V> {
        self.with_wheel_azimuths(degrees.map(|d| T::lit(d.to_radians())))
    }

    /// The parameters with every value converted by `f` (to another scalar
    /// type, for example SIMD lanes).
    pub fn map<U: Real>(&self, mut f: impl FnMut(T) -> U) -> BallbotParams<U, W> {
        let p = self.to_array().map(&mut f);
        BallbotParams::from_parts(&p, self.wheel_azimuths.map(f))
    }

    /// Checks that the parameters describe a physical robot.
    ///
    /// Each value must be finite and meet the rule in its field's doc
    /// (masses, radii, inertias and `k_b` positive; `k_b` at most 2/3, a thin
    /// shell, the largest a ball of radius `r_b` can have; `theta_c` in
    /// (0, pi/2) rad; `g` not negative); the body's inertias must satisfy
    /// the triangle inequality of a real rigid body. The wheel set: at least [`MIN_WHEELS`] wheels, each
    /// azimuth finite, no two wheels at one azimuth, and azimuths that span
    /// the plane (spread at least [`MIN_WHEEL_SPREAD`]), so that the input
    /// matrix restricted to `(psi_x, psi_y, psi_z)` at the upright has rank
    /// 3. An error on a wheel names it ([`ParamError::wheel`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_scalars()?;
        // A 1e-9 relative margin lets exact limits (a flat body) through
        // after rounding.
        let slack = T::one() + T::lit(1e-9);
        let (ix, iy, iz) = (self.body_inertia_x, self.body_inertia_y, self.body_inertia_z);
        for (name, v, a, b) in
            [("body_inertia_x", ix, iy, iz), ("body_inertia_y", iy, iz, ix), ("body_inertia_z", iz, ix, iy)]
        {
            if v > (a + b) * slack {
                return Err(ParamError::new(
                    name,
                    v,
                    "exceeds the sum of the other two body inertias (no rigid body has that)",
                ));
            }
        }
        self.validate_wheels()
    }

    fn validate_wheels(&self) -> Result<(), ParamError> {
        const FIELD: &str = "wheel_azimuths";
        if W < MIN_WHEELS {
            return Err(ParamError {
                field: FIELD,
                wheel: None,
                value: W as f64,
                reason: "needs at least 3 wheels: fewer cannot drive both tilts and the heading",
            });
        }
        let directions = self.wheel_azimuths.map(|b| (b.cos(), b.sin()));
        // Two contact directions closer than 1e-6 rad are one contact point.
        let close = T::lit(1e-6);
        for (i, &b) in self.wheel_azimuths.iter().enumerate() {
            let wheel = Some(i + 1);
            if !b.is_finite() {
                return Err(ParamError { field: FIELD, wheel, value: b.to_f64(), reason: "must be finite" });
            }
            let (c, s) = directions[i];
            if directions[..i]
                .iter()
                .any(|&(c0, s0)| (c0 * s - s0 * c).abs() < close && c0 * c + s0 * s > T::zero())
            {
                return Err(ParamError {
                    field: FIELD,
                    wheel,
                    value: b.to_f64(),
                    reason: "is the azimuth of an earlier wheel: two wheels cannot share a contact point",
                });
            }
        }
        let spread = wheel_spread(&directions);
        if spread < T::lit(MIN_WHEEL_SPREAD) {
            return Err(ParamError {
                field: FIELD,
                wheel: None,
                value: spread.to_f64(),
                reason: "must span the plane (value: the spread of the wheels' directions, at least 1e-4): \
                         with fewer than three distinct directions the torques cannot drive both tilts \
                         and the heading",
            });
        }
        Ok(())
    }

    /// The wheel-set moments `(n, sum cos b, sum sin b, sum cos^2 b, sum sin b cos b)`.
    fn moments(&self) -> [T; gen::MOMENT_LEN] {
        let mut m = [T::zero(); gen::MOMENT_LEN];
        m[0] = T::lit(W as f64);
        for b in self.wheel_azimuths {
            let (c, s) = (b.cos(), b.sin());
            m[1] += c;
            m[2] += s;
            m[3] += c * c;
            m[4] += s * c;
        }
        m
    }
}

/// The smaller eigenvalue of the covariance of the points `(cos b, sin b)`.
fn wheel_spread<T: Real>(directions: &[(T, T)]) -> T {
    let n = T::lit(directions.len() as f64);
    let (mut mc, mut ms) = (T::zero(), T::zero());
    for &(c, s) in directions {
        mc += c / n;
        ms += s / n;
    }
    let (mut xx, mut xy, mut yy) = (T::zero(), T::zero(), T::zero());
    for &(c, s) in directions {
        let (dx, dy) = (c - mc, s - ms);
        xx += dx * dx / n;
        xy += dx * dy / n;
        yy += dy * dy / n;
    }
    let half = T::lit(0.5);
    let half_gap = ((xx - yy) * (xx - yy) * half * half + xy * xy).sqrt();
    (xx + yy) * half - half_gap
}

/// The ballbot model with `W` wheels: validated parameters and their
/// cached terms.
#[derive(Clone, Debug)]
pub struct Ballbot<T, const W: usize = DEFAULT_WHEELS> {
    params: BallbotParams<T, W>,
    cache: [T; gen::CACHE_LEN],
    /// Wheel axles `a_i` (B components).
    axles: [[T; 3]; W],
    /// Whether the set is balanced, so the shorter generated path applies.
    balanced: bool,
}

/// A ballbot state in named halves; [`Dynamics`] works on its flat form
/// `[x, y, psi_x, psi_y, psi_z, x_dot, y_dot, psi_x_dot, psi_y_dot, psi_z_dot]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallbotState<T> {
    /// `q = (x, y, psi_x, psi_y, psi_z)` (m, m, rad, rad, rad), indices in [`q`].
    pub q: [T; DOF],
    /// `q_dot` (m/s, m/s, rad/s, rad/s, rad/s).
    pub q_dot: [T; DOF],
}

impl<T: Real> BallbotState<T> {
    /// At rest, upright, at the origin, heading 0.
    pub fn upright() -> Self {
        Self { q: [T::zero(); DOF], q_dot: [T::zero(); DOF] }
    }

    /// At rest with the body tilted by `psi_x` and `psi_y` (rad).
    pub fn tilted(psi_x: T, psi_y: T) -> Self {
        let mut s = Self::upright();
        s.q[q::PSI_X] = psi_x;
        s.q[q::PSI_Y] = psi_y;
        s
    }

    /// From the flat state vector.
    #[inline(always)]
    pub fn from_array(x: &[T; STATES]) -> Self {
        Self { q: from_fn(|i| x[i]), q_dot: from_fn(|i| x[rate(i)]) }
    }

    /// The flat state vector.
    #[inline(always)]
    pub fn to_array(&self) -> [T; STATES] {
        // An array expression is built where the result goes; an array
        // filled in a loop is built aside and copied there (a 640-byte
        // `memcpy` after every derivative of 8 lanes).
        let ([x, y, psi_x, psi_y, psi_z], [x_dot, y_dot, psi_x_dot, psi_y_dot, psi_z_dot]) =
            (self.q, self.q_dot);
        [x, y, psi_x, psi_y, psi_z, x_dot, y_dot, psi_x_dot, psi_y_dot, psi_z_dot]
    }
}

/// Splits a flat state into `(q, q_dot)`, in place: copies of the halves
/// were kept on the stack at the start of every derivative of 8 lanes (40
/// vector moves), as the general wheel set's out-of-line dynamics take them
/// by reference.
#[inline(always)]
pub fn split_state<T: Real>(x: &[T; STATES]) -> (&[T; DOF], &[T; DOF]) {
    const { assert!(STATES == 2 * DOF) };
    match (x.first_chunk::<DOF>(), x.last_chunk::<DOF>()) {
        (Some(q), Some(q_dot)) => (q, q_dot),
        _ => unreachable!("a state is DOF coordinates and DOF speeds"),
    }
}

impl<T: Real, const W: usize> Ballbot<T, W> {
    /// Validates `params` and precomputes every parameter-only term;
    /// rejects a set whose model is not finite at rest (terms that overflow
    /// or underflow) or whose mass matrix at rest is singular to working
    /// precision.
    pub fn new(params: BallbotParams<T, W>) -> Result<Self, ParamError> {
        params.validate()?;
        let moments = params.moments();
        // Balanced when the moments are within rounding of (n, 0, 0, n/2, 0):
        // the terms the balanced path leaves out are then below the
        // arithmetic's own rounding.
        let n = T::lit(W as f64);
        let deviation = [moments[1], moments[2], moments[3] - n * T::lit(0.5), moments[4]]
            .iter()
            .fold(T::zero(), |m, v| m.max(v.abs()));
        let balanced = deviation <= T::lit(64.0) * T::epsilon() * n;
        if !balanced && cfg!(not(feature = "irregular-wheels")) {
            return Err(ParamError {
                field: "wheel_azimuths",
                wheel: None,
                value: deviation.to_f64(),
                reason: "are not equally spaced (value: their moments' largest deviation), and this build \
                         has the dynamics of balanced wheel sets only: enable ballbot-core's \
                         `irregular-wheels` feature",
            });
        }
        let model = Self::unchecked(params, balanced);
        let model = super::finite_at_rest(model, &BallbotParams::<T, W>::NAMES, &params.to_array())?;
        // The derivative at rest is zero whatever M is; M itself must be
        // positive definite to working precision: every pivot above the
        // threshold of `lu_solve` (`DOF eps max|M|`), as rounding decides
        // the sign of a smaller one.
        let zero = [T::zero(); DOF];
        let (m, _) = model.mass_matrix_and_forcing(&zero, &zero, &[T::zero(); W]);
        let factor = model.factor(&m);
        let tiny = T::lit(DOF as f64) * T::epsilon() * max_abs(&m);
        let mut pivots = (0..DOF).map(|j| T::one() / factor[j][j]);
        if pivots.any(|d| !d.is_finite() || d <= tiny) {
            return Err(super::extreme_parameter(
                &BallbotParams::<T, W>::NAMES,
                &params.to_array(),
                "must not be so large or so small that the mass matrix at rest is singular to \
                 working precision",
            ));
        }
        Ok(model)
    }

    /// The model of `params` with every parameter-only term precomputed
    /// and none of [`Self::new`]'s checks; `balanced` chooses the path of a
    /// balanced wheel set. For a scalar that carries several robots side by
    /// side (a batch's lanes), whose numbers [`Self::new`] each accepted
    /// alone with the same [`Self::is_balanced`]: each lane then computes
    /// as its robot's own model does.
    pub fn unchecked(params: BallbotParams<T, W>, balanced: bool) -> Self {
        let moments = params.moments();
        let (st, ct) = (params.contact_zenith.sin(), params.contact_zenith.cos());
        let axles = params.wheel_azimuths.map(|b| [ct * b.cos(), ct * b.sin(), -st]);
        Self { params, cache: gen::cache(&params.to_array(), &moments), axles, balanced }
    }

    /// The parameters the model was built with.
    pub fn params(&self) -> &BallbotParams<T, W> {
        &self.params
    }

    /// The wheel axles `a_i = cos(theta_c) e_r(beta_i) - sin(theta_c) e_z`
    /// (unit vectors, B components).
    pub fn axles(&self) -> &[[T; 3]; W] {
        &self.axles
    }

    /// Whether the wheel set is balanced (`sum e_r = 0`, `sum e_r e_r^T =
    /// (n/2) I` to rounding), which the dynamics exploit.
    pub fn is_balanced(&self) -> bool {
        self.balanced
    }

    /// The summed torque axis `w = sum_i tau_i a_i` (N m, B components): the
    /// motors' net torque on the body is `-w`.
    #[cfg_attr(feature = "always-inline", inline(always))]
    #[cfg_attr(not(feature = "always-inline"), inline)]
    pub fn torque_axis(&self, tau: &[T; W]) -> [T; 3] {
        // The three components written out: as a loop over them inside the
        // loop over the wheels, `opt-level = "s"` keeps both loops and `w`
        // in memory, 130 instructions a call in the Cortex-M4F firmware. A
        // plain loop, not an iterator's `fold`, which stayed an out-of-line
        // call, in the baseline instruction set, from the Python package's
        // AVX kernels.
        let (mut x, mut y, mut z) = (T::zero(), T::zero(), T::zero());
        for (t, a) in tau.iter().zip(&self.axles) {
            x += *t * a[0];
            y += *t * a[1];
            z += *t * a[2];
        }
        [x, y, z]
    }

    /// Mass matrix `M(q)` and forcing `F(q, q_dot, tau)` of `M q_ddot = F`.
    #[inline]
    pub fn mass_matrix_and_forcing(
        &self,
        q: &[T; DOF],
        q_dot: &[T; DOF],
        tau: &[T; W],
    ) -> ([[T; DOF]; DOF], [T; DOF]) {
        let w = self.torque_axis(tau);
        by_layout!(
            self,
            gen::mass_matrix_and_forcing_balanced,
            gen::mass_matrix_and_forcing,
            (&self.cache, q, q_dot, &w)
        )
    }

    /// Generalised accelerations `q_ddot = M^-1 F`: `M`, `F` and a flat
    /// `L D L^T` solve generated as one body (`docs/ballbot-wheels.md`, "The
    /// mass-matrix solve"); non-finite if `M` is not positive definite.
    // Always inlined with the feature `always-inline`, as is `derivative`: a
    // caller compiled for a wider instruction set (the Python batch's AVX
    // kernels) runs the model in that set only if the model is inlined into
    // it. Without it (the firmware) the four RK4 stages share one copy.
    #[cfg_attr(feature = "always-inline", inline(always))]
    #[cfg_attr(not(feature = "always-inline"), inline)]
    pub fn accelerations(&self, q: &[T; DOF], q_dot: &[T; DOF], tau: &[T; W]) -> [T; DOF] {
        let w = self.torque_axis(tau);
        by_layout!(self, gen::accelerations_balanced, gen::accelerations, (&self.cache, q, q_dot, &w))
    }

    /// `q_ddot` with an extra generalised force `q_ext` (for example
    /// [`Self::generalised_force_at_com`] of a push).
    #[inline]
    pub fn accelerations_with_force(
        &self,
        q: &[T; DOF],
        q_dot: &[T; DOF],
        tau: &[T; W],
        q_ext: &[T; DOF],
    ) -> [T; DOF] {
        let (m, mut f) = self.mass_matrix_and_forcing(q, q_dot, tau);
        for (fi, ei) in f.iter_mut().zip(q_ext) {
            *fi += *ei;
        }
        self.solve(&self.factor(&m), &f)
    }

    /// The generated `L D L^T` factor of the mass matrix `m` (see
    /// [`gen::ldl_balanced`]): non-finite if `m` is not positive definite.
    #[inline]
    fn factor(&self, m: &[[T; DOF]; DOF]) -> [[T; DOF]; DOF] {
        by_layout!(self, gen::ldl_balanced, gen::ldl, (m))
    }

    /// `M^-1 b` from the factor of `M`.
    #[inline]
    fn solve(&self, factor: &[[T; DOF]; DOF], b: &[T; DOF]) -> [T; DOF] {
        by_layout!(self, gen::ldl_solve_balanced, gen::ldl_solve, (factor, b))
    }

    /// The generalised force of a world-frame force `force` (N) applied at
    /// the body's centre of mass: `J(q)^T f` (also turns an impulse in N s
    /// into a generalised impulse).
    pub fn generalised_force_at_com(&self, q: &[T; DOF], force: &[T; 3]) -> [T; DOF] {
        let j = gen::body_com_jacobian(&self.cache, q);
        core::array::from_fn(|k| (0..3).fold(T::zero(), |s, i| s + j[i][k] * force[i]))
    }

    /// The jump in `q_dot` caused by an impulse `impulse` (N s, world frame)
    /// at the body's centre of mass: `M^-1 J^T p`.
    pub fn velocity_jump_at_com(&self, x: &[T; STATES], impulse: &[T; 3]) -> [T; DOF] {
        let (q, q_dot) = split_state(x);
        let (m, _) = self.mass_matrix_and_forcing(q, q_dot, &[T::zero(); W]);
        self.solve(&self.factor(&m), &self.generalised_force_at_com(q, impulse))
    }

    /// Kinetic and potential energy `(T, V)` (J) of a state.
    pub fn energy(&self, x: &[T; STATES]) -> (T, T) {
        let (q, q_dot) = split_state(x);
        by_layout!(self, gen::energy_balanced, gen::energy, (&self.cache, &q, &q_dot))
    }

    /// Spin rates of the wheels relative to the body (rad/s), in wheel order.
    pub fn wheel_speeds(&self, x: &[T; STATES]) -> [T; W] {
        let (q, q_dot) = split_state(x);
        let s = gen::drive_rate(&self.cache, q, q_dot);
        self.axles.map(|a| a[0] * s[0] + a[1] * s[1] + a[2] * s[2])
    }

    /// Angular velocity of the ball in the world frame (rad/s).
    pub fn ball_angular_velocity(&self, x: &[T; STATES]) -> [T; 3] {
        let (_, q_dot) = split_state(x);
        gen::ball_angular_velocity(&self.cache, q_dot)
    }

    /// Angular velocity of the body in body axes (rad/s): what a gyro fixed
    /// on the body reads.
    pub fn body_angular_velocity(&self, x: &[T; STATES]) -> [T; 3] {
        let (q, q_dot) = split_state(x);
        gen::body_angular_velocity(q, q_dot)
    }

    /// Specific force in body axes (m/s^2) at `position` (m, body axes, from
    /// the ball centre) on the body, with the accelerations `q_ddot` (as
    /// [`Self::accelerations`] returns them): `R^T (a - g_vec)`, `a` the
    /// point's world acceleration and `g_vec = (0, 0, -g)`, what an ideal
    /// accelerometer there reads; `(0, 0, g)` at rest upright.
    pub fn specific_force(&self, x: &[T; STATES], q_ddot: &[T; DOF], position: &[T; 3]) -> [T; 3] {
        let (q, q_dot) = split_state(x);
        gen::specific_force(&self.cache, q, q_dot, q_ddot, position)
    }

    /// The input matrix `B(q) = dF/dtau` (5 x W): the generalised force of
    /// unit wheel torques.
    pub fn input_matrix(&self, q: &[T; DOF]) -> [[T; W]; DOF] {
        let g = gen::torque_map(&self.cache, q);
        g.map(|row| self.axles.map(|a| row[0] * a[0] + row[1] * a[1] + row[2] * a[2]))
    }

    /// The rest state at `heading` (rad) that zero torques hold: upright for
    /// a balanced wheel set ([`Self::is_balanced`]); otherwise tilted so
    /// that the centre of mass of body and wheels is straight above the
    /// ball centre (computed exactly, in f64). Linearise an irregular robot
    /// here, not at the upright, which is then no equilibrium.
    pub fn trim(&self, heading: T) -> BallbotState<T> {
        let mut state = BallbotState::upright();
        state.q[q::PSI_Z] = heading;
        if self.balanced {
            // The model leaves out the off-axis terms: upright exactly.
            return state;
        }
        let p = &self.params;
        let f = |v: T| v.to_f64();
        let m = self.params.moments().map(f);
        let (st, ct) = (libm::sin(f(p.contact_zenith)), libm::cos(f(p.contact_zenith)));
        let wheel_lever = f(p.wheel_mass) * (f(p.ball_radius) + f(p.wheel_radius));
        // First mass moment of body and wheels about the ball centre (B).
        let h = [
            wheel_lever * st * m[1],
            wheel_lever * st * m[2],
            f(p.body_mass) * f(p.body_com_height) + wheel_lever * ct * m[0],
        ];
        let up = if h[2] < 0.0 { -1.0 } else { 1.0 };
        let (sz, cz) = (libm::sin(f(heading)), libm::cos(f(heading)));
        // h turned by the heading, then the tilts that bring it to the vertical.
        let (hx, hy, hz) = (up * (cz * h[0] - sz * h[1]), up * (sz * h[0] + cz * h[1]), up * h[2]);
        state.q[q::PSI_X] = T::lit(libm::atan2(hy, libm::sqrt(hx * hx + hz * hz)));
        state.q[q::PSI_Y] = T::lit(libm::atan2(-hx, hz));
        state
    }
}

impl<T: Real, const W: usize> BodyTilt<T, STATES> for Ballbot<T, W> {
    /// `acos(cos psi_x cos psi_y)`: the angle between the body's z axis and
    /// the vertical (rad).
    #[inline]
    fn tilt(&self, x: &[T; STATES]) -> T {
        (x[q::PSI_X].cos() * x[q::PSI_Y].cos()).acos()
    }

    /// Without the tilt while `|psi_x| + |psi_y|` is below `max` by more
    /// than [`TILT_SLACK`]: the exact tilt is at most that sum (the
    /// spherical triangle inequality, while the sum is at most pi; beyond,
    /// `max` exceeds pi and every tilt), and the computed one exceeds the
    /// exact one by less than the slack.
    #[inline]
    fn tilt_beyond(&self, x: &[T; STATES], max: T) -> Option<T> {
        if x[q::PSI_X].abs() + x[q::PSI_Y].abs() + T::lit(TILT_SLACK) < max {
            return None;
        }
        let tilt = self.tilt(x);
        (tilt > max).then_some(tilt)
    }
}

/// More than the computed tilt can exceed the exact one (rad): 6e-3, above
/// `16 sqrt(epsilon)` of `f32` (5.5e-3), the coarsest [`Real`]. The cosines
/// and their product are within 4 epsilon of `c = cos psi_x cos psi_y`,
/// which moves `acos c` by at most `sqrt(8 epsilon)` (at `c = 1`, where
/// `acos` is steepest), and `acos` rounds by an ulp of at most pi. Below
/// `max - TILT_SLACK` the fall check needs no tilt.
pub const TILT_SLACK: f64 = 6e-3;

impl<T: Real, const W: usize> Linearize<T, STATES, W> for Ballbot<T, W> {
    /// Exact Jacobians from the generated `dM/dq`, `dF/dq`, `dF/dq_dot` and `B(q)`.
    fn jacobians(&self, x: &[T; STATES], tau: &[T; W]) -> ([[T; STATES]; STATES], [[T; W]; STATES]) {
        let (q, q_dot) = split_state(x);
        let (m, f) = self.mass_matrix_and_forcing(q, q_dot, tau);
        let factor = self.factor(&m);
        let q_ddot = self.solve(&factor, &f);
        let dm = by_layout!(
            self,
            gen::mass_matrix_jacobian_balanced,
            gen::mass_matrix_jacobian,
            (&self.cache, &q)
        );
        let w = self.torque_axis(tau);
        let (df_dq, df_dqd) = by_layout!(
            self,
            gen::forcing_jacobian_balanced,
            gen::forcing_jacobian,
            (&self.cache, &q, &q_dot, &w)
        );
        let b_in = self.input_matrix(q);
        let mut a = [[T::zero(); STATES]; STATES];
        let mut b = [[T::zero(); W]; STATES];
        for i in 0..DOF {
            a[i][rate(i)] = T::one();
        }
        // d q_ddot / d q_j = M^-1 (dF/dq_j - dM/dq_j q_ddot), likewise for q_dot.
        for j in 0..DOF {
            let mut rhs_q = [T::zero(); DOF];
            let mut rhs_qd = [T::zero(); DOF];
            for i in 0..DOF {
                let mut dmq = T::zero();
                for (dm_ik, qdd_k) in dm[j][i].iter().zip(&q_ddot) {
                    dmq += *dm_ik * *qdd_k;
                }
                rhs_q[i] = df_dq[i][j] - dmq;
                rhs_qd[i] = df_dqd[i][j];
            }
            let col_q = self.solve(&factor, &rhs_q);
            let col_qd = self.solve(&factor, &rhs_qd);
            for i in 0..DOF {
                a[rate(i)][j] = col_q[i];
                a[rate(i)][rate(j)] = col_qd[i];
            }
        }
        for j in 0..W {
            let col = self.solve(&factor, &core::array::from_fn(|i| b_in[i][j]));
            for i in 0..DOF {
                b[rate(i)][j] = col[i];
            }
        }
        (a, b)
    }
}

/// The ballbot with a constant world-frame force (N) on the body's centre
/// of mass: a push.
#[derive(Clone, Copy, Debug)]
pub struct Pushed<'a, T, const W: usize = DEFAULT_WHEELS> {
    /// The robot.
    pub model: &'a Ballbot<T, W>,
    /// The force (N, world frame).
    pub force: [T; 3],
}

impl<T: Real, const W: usize> Dynamics<T, STATES, W> for Pushed<'_, T, W> {
    #[inline]
    fn derivative(&self, _t: T, x: &[T; STATES], tau: &[T; W]) -> [T; STATES] {
        let (q, q_dot) = split_state(x);
        let q_ext = self.model.generalised_force_at_com(q, &self.force);
        let q_ddot = self.model.accelerations_with_force(q, q_dot, tau, &q_ext);
        BallbotState { q: *q_dot, q_dot: q_ddot }.to_array()
    }
}

impl<T: Real, const W: usize> BodyTilt<T, STATES> for Pushed<'_, T, W> {
    #[inline]
    fn tilt(&self, x: &[T; STATES]) -> T {
        self.model.tilt(x)
    }

    #[inline]
    fn tilt_beyond(&self, x: &[T; STATES], max: T) -> Option<T> {
        self.model.tilt_beyond(x, max)
    }
}

impl<T: Real, const W: usize> WheelSpeeds<T, STATES, W> for Ballbot<T, W> {
    #[inline]
    fn wheel_speeds(&self, x: &[T; STATES]) -> [T; W] {
        Ballbot::wheel_speeds(self, x)
    }
}

impl<T: Real, const W: usize> WheelSpeeds<T, STATES, W> for Pushed<'_, T, W> {
    #[inline]
    fn wheel_speeds(&self, x: &[T; STATES]) -> [T; W] {
        self.model.wheel_speeds(x)
    }
}

impl<T: Real, const W: usize> Dynamics<T, STATES, W> for Ballbot<T, W> {
    /// `(q_dot, q_ddot)`; non-finite if the mass matrix stops being positive
    /// definite (it cannot for valid parameters) or the state is not finite.
    #[cfg_attr(feature = "always-inline", inline(always))]
    #[cfg_attr(not(feature = "always-inline"), inline)]
    fn derivative(&self, _t: T, x: &[T; STATES], tau: &[T; W]) -> [T; STATES] {
        let (q, q_dot) = split_state(x);
        let q_ddot = self.accelerations(q, q_dot, tau);
        BallbotState { q: *q_dot, q_dot: q_ddot }.to_array()
    }
}
