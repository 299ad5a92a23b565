//! [`Lanes`]: several robots' numbers carried through the core's generic
//! code at once.
//!
//! The core is generic over its scalar ([`Real`]). `Lanes<L>` is a scalar
//! made of `L` `f64`s, and every operation on it is the `f64` operation
//! applied lane by lane: IEEE `+ - * /` and square roots round each lane
//! exactly as a lone `f64` would, and the elementary functions are the
//! `f64` ones called once per lane. No operation is fused (no FMA: Rust
//! never lets LLVM contract `a * b + c`), in `Lanes` as in `f64`. A model
//! evaluated in `Lanes` therefore gives each lane the bits of its `f64`
//! evaluation, while the compiler packs the arithmetic into SIMD
//! instructions of the width [`crate::simd`] compiles it for.
//!
//! One exception keeps the hot path free of calls: [`Real::sin_cos`] is the
//! core's vector kernel alone, NaN in a lane beyond the kernel's limit
//! (where `f64` calls `libm`). The batch kernel steps such a lane again
//! alone in `f64` (see [`crate::rows`]), so a batch still gives every robot the bits
//! of stepping it alone.

use core::cmp::Ordering;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use ballbot_core::{trig, Real};

/// `L` `f64`s computed side by side: `L` robots per evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<const L: usize>(pub [f64; L]);

/// `$f` (an `f64` function's path) on every lane of `$v`. A macro, not a
/// method taking the function: a function item passed as a value is called
/// through its out-of-line `Fn::call`, compiled for the baseline instruction
/// set, which a kernel compiled for a wider set would leave on every call.
macro_rules! per_lane {
    ($v:expr, $($f:tt)+) => {
        Lanes(core::array::from_fn(|i| $($f)+($v.0[i])))
    };
}

/// As [`per_lane`], for a function of two results.
macro_rules! per_lane_pair {
    ($v:expr, $($f:tt)+) => {{
        let (mut a, mut b) = ([0.0; L], [0.0; L]);
        for i in 0..L {
            (a[i], b[i]) = $($f)+($v.0[i]);
        }
        (Lanes(a), Lanes(b))
    }};
}

impl<const L: usize> Lanes<L> {
    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(core::array::from_fn(|i| f(self.0[i], other.0[i])))
    }
}

/// An ordering only where every lane agrees (as for parameters, which are
/// the same in every lane); `None` otherwise.
impl<const L: usize> PartialOrd for Lanes<L> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        let first = self.0[0].partial_cmp(&other.0[0]);
        if (1..L).all(|i| self.0[i].partial_cmp(&other.0[i]) == first) {
            first
        } else {
            None
        }
    }
}

macro_rules! lanewise {
    ($op:ident, $f:ident, $assign:ident, $assign_f:ident) => {
        impl<const L: usize> $op for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, other: Self) -> Self {
                self.zip(other, $op::$f)
            }
        }

        impl<const L: usize> $assign for Lanes<L> {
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

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        per_lane!(self, Neg::neg)
    }
}

impl<const L: usize> Real for Lanes<L> {
    #[inline(always)]
    fn lit(x: f64) -> Self {
        Self([x; L])
    }
    /// The first lane.
    fn to_f64(self) -> f64 {
        self.0[0]
    }
    #[inline(always)]
    fn sin(self) -> Self {
        per_lane!(self, <f64 as Real>::sin)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        per_lane!(self, <f64 as Real>::cos)
    }
    /// The core's branch-free kernel on every lane at once (it vectorises),
    /// whose bits are those of `<f64 as Real>::sin_cos` within its limit
    /// (`|x| <= trig::KERNEL_LIMIT`); NaN, both, in a lane beyond it or
    /// not finite. Without its reduction where every lane is within pi/4
    /// (the tilts of a balancing robot), as the `f64` path does for one
    /// angle: the same bits, half the operations. No fallback to `libm`
    /// here: a call anywhere in the derivative, even on a path never taken,
    /// made the compiler keep the model's terms on the stack across it,
    /// half the kernel's instructions. The NaN multiplies the results, off
    /// the kernel's critical path, and leaves `-0.0` as it is.
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let small = self.0.iter().fold(true, |ok, x| ok & (x.abs() <= core::f64::consts::FRAC_PI_4));
        let (s, c) = if small {
            per_lane_pair!(self, trig::sin_cos_small)
        } else {
            per_lane_pair!(self, trig::sin_cos_kernel)
        };
        let within: Self =
            Self(core::array::from_fn(
                |i| {
                    if self.0[i].abs() <= trig::KERNEL_LIMIT {
                        1.0
                    } else {
                        f64::NAN
                    }
                },
            ));
        (s * within, c * within)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        per_lane!(self, <f64 as Real>::acos)
    }
    /// The core's square root per lane: with its feature `std` (on here)
    /// the compiler's, `vsqrtpd` in AVX code, not libm's inline assembly of
    /// the legacy-SSE `sqrtsd`, which stalls inside AVX code on the
    /// transition between the two encodings (the AVX kernels lost more to
    /// it than their width gained).
    #[inline(always)]
    fn sqrt(self) -> Self {
        per_lane!(self, <f64 as Real>::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        per_lane!(self, <f64 as Real>::abs)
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

/// True if every lane of every number in `x` is finite; without a branch
/// per number, so that it vectorises.
#[inline(always)]
pub(crate) fn all_finite<const L: usize, const N: usize>(x: &[Lanes<L>; N]) -> bool {
    x.iter().flat_map(|v| v.0).fold(true, |finite, v| finite & v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    type Unary<const L: usize> = (fn(Lanes<L>) -> Lanes<L>, fn(f64) -> f64);
    type Binary<const L: usize> = (fn(Lanes<L>, Lanes<L>) -> Lanes<L>, fn(f64, f64) -> f64);

    /// Each operation on `Lanes<L>` is the f64 one per lane, for
    /// lanes taken from a pool of awkward numbers.
    fn every_operation_is_the_f64_one_per_lane_in<const L: usize>() {
        const A: [f64; 8] = [0.3, -1.7, 2.5e-300, 1e300, -0.0, 5e-324, 3.0, -1e-8];
        const B: [f64; 8] = [7.1, -2.0, -3.0, 1e-5, 2.0, -1e308, 0.5, f64::INFINITY];
        let a = Lanes::<L>(core::array::from_fn(|i| A[i]));
        let b = Lanes::<L>(core::array::from_fn(|i| B[i]));
        let unary: [Unary<L>; 6] = [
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
        // Every lane within the core's sine kernel's limit (the vector
        // path), including angles that need its reduction.
        const C: [f64; 8] = [1e5, -4.2066, 1.6e6, 0.785, -2.356, 100.0, 7.0, -1e6];
        let within = Lanes::<L>(core::array::from_fn(|i| C[i]));
        // Every lane within pi/4 (the path without the reduction), and
        // pi/4 itself beside a lane beyond it (the kernel's path).
        const PI_4: f64 = core::f64::consts::FRAC_PI_4;
        const BELOW: f64 = 0.7853981633974482;
        const SMALL: [f64; 8] = [BELOW, -0.3, 1e-300, -0.0, 0.0, 5e-324, -BELOW, -0.6];
        const AT: [f64; 8] = [PI_4, -1.0, 1e-300, -0.0, -PI_4, 5e-324, BELOW, -0.6];
        let small = Lanes::<L>(core::array::from_fn(|i| SMALL[i]));
        let at = Lanes::<L>(core::array::from_fn(|i| AT[i]));
        for v in [a, b, within, small, at] {
            let (s, c) = v.sin_cos();
            for i in 0..L {
                if v.0[i].abs() <= trig::KERNEL_LIMIT {
                    let (s_f64, c_f64) = <f64 as Real>::sin_cos(v.0[i]);
                    assert_eq!(
                        (s.0[i].to_bits(), c.0[i].to_bits()),
                        (s_f64.to_bits(), c_f64.to_bits()),
                        "lane {i} of {:?}",
                        v.0
                    );
                } else {
                    // 1e300, -1e308, infinity: left to the batch's f64 step.
                    assert!(s.0[i].is_nan() && c.0[i].is_nan(), "lane {i}: {}", v.0[i]);
                }
            }
        }
        let binary: [Binary<L>; 7] = [
            (Add::add, Add::add),
            (Sub::sub, Sub::sub),
            (Mul::mul, Mul::mul),
            (Div::div, Div::div),
            (Real::powf, <f64 as Real>::powf),
            (Real::max, <f64 as Real>::max),
            (Real::min, <f64 as Real>::min),
        ];
        for (lanes, scalar) in binary {
            let got = lanes(a, b);
            for i in 0..L {
                assert_eq!(got.0[i].to_bits(), scalar(a.0[i], b.0[i]).to_bits());
            }
        }
        assert_eq!(Lanes::<L>::lit(1.0).partial_cmp(&Lanes::lit(2.0)), Some(Ordering::Less));
        assert_eq!(a.partial_cmp(&b), None);
        let mut one_nan = Lanes::<L>::lit(1.0);
        one_nan.0[L - 1] = f64::NAN;
        assert!(!one_nan.is_finite() && Lanes::<L>::lit(1.0).is_finite());
    }

    #[test]
    fn every_operation_is_the_f64_one_per_lane() {
        every_operation_is_the_f64_one_per_lane_in::<2>();
        every_operation_is_the_f64_one_per_lane_in::<4>();
        every_operation_is_the_f64_one_per_lane_in::<8>();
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
        for i in 0..got.0.len() {
            assert_eq!(got.0[i].to_bits(), clamp(x.0[i], lo.0[i], hi.0[i]).to_bits(), "lane {i}");
        }
        assert_eq!(got, Lanes([-1.0, 0.25, 3.0, -0.0]));
        let (a, b) = (Lanes([1.0, -2.0, 3.0, -4.0]), Lanes([-1.0, 2.0, -3.0, 4.0]));
        assert_eq!(a.max(b), Lanes([1.0, 2.0, 3.0, 4.0]));
        assert_eq!(a.min(b), Lanes([-1.0, -2.0, -3.0, -4.0]));
    }
}
