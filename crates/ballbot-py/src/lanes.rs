//! [`Lanes`]: several robots' numbers carried through the core's generic
//! code at once.
//!
//! The core is generic over its scalar ([`Real`]). `Lanes` is a scalar
//! made of [`LANES`] `f64`s, and every operation on it is the `f64`
//! operation applied lane by lane: IEEE `+ - * /` and square roots round
//! each lane exactly as a lone `f64` would, and the elementary functions are
//! the `f64` ones called once per lane. A model evaluated in `Lanes`
//! therefore gives each lane the bits of its `f64` evaluation, while the
//! compiler packs the arithmetic into SIMD instructions.

use core::cmp::Ordering;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use ballbot_core::Real;

/// Robots per [`Lanes`] value.
pub const LANES: usize = 4;

/// [`LANES`] `f64`s computed side by side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes(pub [f64; LANES]);

impl Lanes {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(core::array::from_fn(|i| f(self.0[i], other.0[i])))
    }
}

/// An ordering only where every lane agrees (as for parameters, which are
/// the same in every lane); `None` otherwise.
impl PartialOrd for Lanes {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        let first = self.0[0].partial_cmp(&other.0[0]);
        if (1..LANES).all(|i| self.0[i].partial_cmp(&other.0[i]) == first) {
            first
        } else {
            None
        }
    }
}

macro_rules! lanewise {
    ($op:ident, $f:ident, $assign:ident, $assign_f:ident) => {
        impl $op for Lanes {
            type Output = Self;
            #[inline(always)]
            fn $f(self, other: Self) -> Self {
                self.zip(other, $op::$f)
            }
        }

        impl $assign for Lanes {
            #[inline(always)]
            fn $assign_f(&mut self, other: Self) {
                *self = $op::$f(*self, other);
            }
        }
    };
}

lanewise!(Add, add, AddAssign, add_assign);
lanewise!(Sub, sub, SubAssign, sub_assign);
lanewise!(Mul, mul, MulAssign, mul_assign);
lanewise!(Div, div, DivAssign, div_assign);

impl Neg for Lanes {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(Neg::neg)
    }
}

impl Real for Lanes {
    #[inline(always)]
    fn lit(x: f64) -> Self {
        Self([x; LANES])
    }
    /// The first lane.
    fn to_f64(self) -> f64 {
        self.0[0]
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.map(<f64 as Real>::sin)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.map(<f64 as Real>::cos)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let pairs = self.0.map(<f64 as Real>::sin_cos);
        (Self(pairs.map(|p| p.0)), Self(pairs.map(|p| p.1)))
    }
    #[inline(always)]
    fn acos(self) -> Self {
        self.map(<f64 as Real>::acos)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(<f64 as Real>::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(<f64 as Real>::abs)
    }
    #[inline(always)]
    fn powf(self, e: Self) -> Self {
        self.zip(e, <f64 as Real>::powf)
    }
    /// True if every lane is finite.
    #[inline(always)]
    fn is_finite(self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
    fn epsilon() -> Self {
        Self::lit(f64::EPSILON)
    }
    /// The larger of each lane pair, as the f64 `max`.
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, <f64 as Real>::max)
    }
    /// The smaller of each lane pair, as the f64 `min`.
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, <f64 as Real>::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Unary = (fn(Lanes) -> Lanes, fn(f64) -> f64);
    type Binary = (fn(Lanes, Lanes) -> Lanes, fn(f64, f64) -> f64);

    #[test]
    fn every_operation_is_the_f64_one_per_lane() {
        let a = Lanes([0.3, -1.7, 2.5e-300, 1e300]);
        let b = Lanes([7.1, 0.2, -3.0, 1e-5]);
        let unary: [Unary; 6] = [
            (Real::sin, <f64 as Real>::sin),
            (Real::cos, <f64 as Real>::cos),
            (Real::acos, <f64 as Real>::acos),
            (Real::sqrt, <f64 as Real>::sqrt),
            (Real::abs, <f64 as Real>::abs),
            (Neg::neg, Neg::neg),
        ];
        for (lanes, scalar) in unary {
            for (x, y) in [a, b].iter().flat_map(|v| lanes(*v).0.into_iter().zip(v.0.map(scalar))) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
        let binary: [Binary; 5] = [
            (Add::add, Add::add),
            (Sub::sub, Sub::sub),
            (Mul::mul, Mul::mul),
            (Div::div, Div::div),
            (Real::powf, <f64 as Real>::powf),
        ];
        for (lanes, scalar) in binary {
            let got = lanes(a, b);
            for i in 0..LANES {
                assert_eq!(got.0[i].to_bits(), scalar(a.0[i], b.0[i]).to_bits());
            }
        }
        assert_eq!(Lanes::lit(1.0).partial_cmp(&Lanes::lit(2.0)), Some(Ordering::Less));
        assert_eq!(a.partial_cmp(&b), None);
        assert!(!Lanes([1.0, 2.0, f64::NAN, 0.0]).is_finite());
    }

    /// A clamp written against `Real` (as a model would add one) clamps each
    /// lane as the f64 clamp does, lanes on either side of the bounds and
    /// inside them at once.
    #[test]
    fn a_clamp_in_lanes_is_the_f64_clamp_per_lane() {
        fn clamp<R: Real>(x: R, lo: R, hi: R) -> R {
            x.max(lo).min(hi)
        }
        let x = Lanes([-5.0, 0.25, 7.0, -0.0]);
        let (lo, hi) = (Lanes([-1.0, -1.0, -1.0, 0.0]), Lanes([1.0, 2.0, 3.0, 1.0]));
        let got = clamp(x, lo, hi);
        for i in 0..LANES {
            assert_eq!(got.0[i].to_bits(), clamp(x.0[i], lo.0[i], hi.0[i]).to_bits(), "lane {i}");
        }
        assert_eq!(got, Lanes([-1.0, 0.25, 3.0, -0.0]));
        let (a, b) = (Lanes([1.0, -2.0, 3.0, -4.0]), Lanes([-1.0, 2.0, -3.0, 4.0]));
        assert_eq!(a.max(b), Lanes([1.0, 2.0, 3.0, 4.0]));
        assert_eq!(a.min(b), Lanes([-1.0, -2.0, -3.0, -4.0]));
    }

    /// For every wheel count, balanced sets and irregular ones.
    #[test]
    fn the_ballbot_has_a_lanes_form() {
        use crate::wrapped::Model;
        use ballbot_core::models::ballbot::{MAX_WHEELS, MIN_WHEELS};
        use ballbot_core::{with_wheel_count, Ballbot, BallbotParams};
        for wheels in MIN_WHEELS..=MAX_WHEELS {
            for irregular in [0.0, 17.0] {
                let lanes = with_wheel_count!(wheels, W => {
                    let degrees: [f64; W] =
                        core::array::from_fn(|i| 360.0 * i as f64 / W as f64 + irregular * (i % 2) as f64);
                    let model = Ballbot::new(BallbotParams::<f64>::default().with_wheel_azimuths_deg(degrees));
                    model.unwrap().lanes().is_some()
                }, else false);
                assert!(
                    lanes,
                    "{wheels} wheels (+{irregular} deg): batch stepping would go one robot at a time"
                );
            }
        }
    }
}
