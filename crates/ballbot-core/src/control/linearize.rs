//! Linearisation about an operating point and its zero-order-hold
//! discretisation.

use crate::linalg::{identity, lin_comb, mat_mul, norm_inf, scale, Mat};
use crate::real::Real;
pub use crate::system::Linearize;

/// `x_dot ~ f0 + A (x - x0) + B (u - u0)` about the operating point `(x0, u0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization<T, const N: usize, const M: usize> {
    /// State of the operating point.
    pub x0: [T; N],
    /// Input of the operating point.
    pub u0: [T; M],
    /// `f(x0, u0)`; zero at an equilibrium.
    pub f0: [T; N],
    /// `df/dx` (1/s).
    pub a: Mat<T, N, N>,
    /// `df/du`.
    pub b: Mat<T, N, M>,
}

/// Linearises `model` at `(x0, u0)` from its exact Jacobians.
pub fn linearize<T, S, const N: usize, const M: usize>(
    model: &S,
    x0: &[T; N],
    u0: &[T; M],
) -> Linearization<T, N, M>
where
    T: Real,
    S: Linearize<T, N, M> + ?Sized,
{
    let (a, b) = model.jacobians(x0, u0);
    Linearization { x0: *x0, u0: *u0, f0: model.derivative(T::zero(), x0, u0), a, b }
}

/// An operating point that is not an equilibrium, refused by
/// [`linearize_at_equilibrium`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotEquilibrium {
    /// The state component whose derivative is largest.
    pub component: usize,
    /// That derivative (state units per second).
    pub rate: f64,
    /// The largest rate accepted there.
    pub tolerance: f64,
}

impl NotEquilibrium {
    /// What moves, with the state that does named `name` (the model's name
    /// for state [`Self::component`]).
    pub fn named<'a>(&'a self, name: &'a str) -> impl core::fmt::Display + 'a {
        Named { error: self, name: Some(name) }
    }
}

/// [`NotEquilibrium`] with its state named, or numbered.
struct Named<'a> {
    error: &'a NotEquilibrium,
    name: Option<&'a str>,
}

impl core::fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("the operating point is not an equilibrium: ")?;
        match self.name {
            Some(name) => f.write_str(name)?,
            None => write!(f, "state component {}", self.error.component)?,
        }
        write!(
            f,
            " changes at {} (at most {} accepted), so a linearisation there describes no motion that stays",
            crate::display::Num(self.error.rate),
            crate::display::Num(self.error.tolerance)
        )
    }
}

impl core::fmt::Display for NotEquilibrium {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{}; for a ballbot whose wheels' centroid is off the body axis the upright at zero torque \
             is no equilibrium (the wheels' weight tilts it): linearise at `Ballbot::trim`",
            Named { error: self, name: None }
        )
    }
}

impl core::error::Error for NotEquilibrium {}

/// [`linearize`] at `(x0, u0)` if it is an equilibrium: every component of
/// `f(x0, u0)` within `sqrt(eps) (1 + |A|_inf |x0|_inf)` of zero (the
/// rounding of an exact equilibrium, far below the rates of a point that
/// is none); otherwise the component that moves.
pub fn linearize_at_equilibrium<T, S, const N: usize, const M: usize>(
    model: &S,
    x0: &[T; N],
    u0: &[T; M],
) -> Result<Linearization<T, N, M>, NotEquilibrium>
where
    T: Real,
    S: Linearize<T, N, M> + ?Sized,
{
    let lin = linearize(model, x0, u0);
    let x_scale = x0.iter().fold(T::zero(), |m, v| m.max(v.abs()));
    let tolerance = T::epsilon().sqrt() * (T::one() + norm_inf(&lin.a) * x_scale.max(T::one()));
    let (component, rate) =
        lin.f0
            .iter()
            .enumerate()
            .fold((0, T::zero()), |(i, m), (j, v)| if v.abs() > m { (j, v.abs()) } else { (i, m) });
    if lin.f0.iter().all(|v| v.is_finite()) && rate <= tolerance {
        Ok(lin)
    } else {
        Err(NotEquilibrium { component, rate: rate.to_f64(), tolerance: tolerance.to_f64() })
    }
}

/// The exact discretisation of `x_dot = A x + B u` for an input held over
/// each sample period `dt` (s): `x[k+1] = Ad x[k] + Bd u[k]` with
/// `Ad = exp(A dt)` and `Bd = int_0^dt exp(A s) ds B`.
///
/// Scaling and squaring on the pair `(exp(X), phi1(X))`, `X = A dt / 2^s`
/// with `|X| <= 1/2`, Taylor series to 16 terms (truncation below 1e-20),
/// then `exp(2X) = exp(X)^2` and `phi1(2X) = (exp(X) + I) phi1(X) / 2`.
pub fn discretize_zoh<T: Real, const N: usize, const M: usize>(
    a: &Mat<T, N, N>,
    b: &Mat<T, N, M>,
    dt: T,
) -> (Mat<T, N, N>, Mat<T, N, M>) {
    let one = T::one();
    let half = T::lit(0.5);
    let mut x = scale(dt, a);
    let mut squarings = 0;
    while norm_inf(&x) > half && squarings < 64 {
        x = scale(half, &x);
        squarings += 1;
    }
    // Horner on exp(X) = sum X^k / k! and phi1(X) = sum X^k / (k + 1)!.
    let eye: Mat<T, N, N> = identity();
    let terms = 16;
    let mut e = eye;
    let mut p = eye;
    for k in (1..=terms).rev() {
        e = lin_comb(one, &eye, one / T::lit(k as f64), &mat_mul(&x, &e));
        p = lin_comb(one, &eye, one / T::lit((k + 1) as f64), &mat_mul(&x, &p));
    }
    for _ in 0..squarings {
        p = scale(half, &mat_mul(&lin_comb(one, &e, one, &eye), &p));
        e = mat_mul(&e, &e);
    }
    (e, mat_mul(&scale(dt, &p), b))
}
