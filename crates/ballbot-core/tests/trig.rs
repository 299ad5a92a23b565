//! The `f64` sine and cosine of `ballbot_core::trig`: within 1 ulp of the
//! exact values (300-bit mpmath references at the hardest angles) and of
//! `libm` (dense sweeps next to multiples of pi/2 and at the limit, random
//! angles), odd and even bit for bit, `libm` itself beyond the limit and
//! NaN for non-finite angles.

mod common;

use ballbot_core::trig::{self, sin_cos_kernel, KERNEL_LIMIT};
use ballbot_core::Real;
use proptest::prelude::*;
use serde::Deserialize;

/// `tests/fixtures/sin_cos_mpmath.json`, written by
/// `tests/reference/sin_cos_mpmath.py`.
#[derive(Deserialize)]
struct Fixture {
    /// `[x, sin, sin_rest, cos, cos_rest]`: bits of x and of the doubles
    /// nearest its sine and cosine, and the exact values less those in ulps.
    cases: Vec<(u64, u64, f64, u64, f64)>,
}

/// Distance from `x` to the next double away from zero.
fn ulp(x: f64) -> f64 {
    let a = x.abs();
    f64::from_bits(a.to_bits() + 1) - a
}

/// Error of `got` in ulps of the double `hi` nearest an exact value that
/// exceeds `hi` by `rest` ulps.
fn ulps_from_exact(got: f64, hi: f64, rest: f64) -> f64 {
    ((got - hi) / ulp(hi) - rest).abs()
}

/// Difference of `got` from `libm`'s `want` in ulps of `want`.
fn ulps_from_libm(got: f64, want: f64) -> f64 {
    (got - want).abs() / ulp(want)
}

/// `(sin, cos)` of `x` through every entry point, which must agree bit for
/// bit: `Real::sin_cos`, `Real::sin`, `Real::cos` and `trig`'s functions.
fn sin_cos(x: f64) -> (f64, f64) {
    let (s, c) = Real::sin_cos(x);
    for (name, v, w) in [
        ("Real::sin", Real::sin(x), s),
        ("Real::cos", Real::cos(x), c),
        ("trig::sin", trig::sin(x), s),
        ("trig::cos", trig::cos(x), c),
        ("trig::sin_cos.0", trig::sin_cos(x).0, s),
        ("trig::sin_cos.1", trig::sin_cos(x).1, c),
    ] {
        assert_eq!(v.to_bits(), w.to_bits(), "{name}({x:e}) = {v:e} differs from Real::sin_cos: {w:e}");
    }
    (s, c)
}

/// Checks `x` and `-x` against `libm` (at most 1 ulp apart) and the
/// symmetries; returns the larger difference in ulps.
fn check_against_libm(x: f64) -> f64 {
    let (s, c) = sin_cos(x);
    let (ms, mc) = sin_cos(-x);
    assert_eq!(ms.to_bits(), (-s).to_bits(), "sin(-x) != -sin(x) at x = {x:e}");
    assert_eq!(mc.to_bits(), c.to_bits(), "cos(-x) != cos(x) at x = {x:e}");
    let (es, ec) = (ulps_from_libm(s, libm::sin(x)), ulps_from_libm(c, libm::cos(x)));
    assert!(es <= 1.0 && ec <= 1.0, "x = {x:e}: sin {s:e} ({es} ulp from libm), cos {c:e} ({ec} ulp)");
    es.max(ec)
}

#[test]
fn within_1_ulp_of_300_bit_references_at_the_hardest_angles() {
    let text = include_str!("fixtures/sin_cos_mpmath.json");
    let fixture: Fixture = serde_json::from_str(text).unwrap();
    assert!(fixture.cases.len() > 2000, "{} cases", fixture.cases.len());
    let mut worst: f64 = 0.0;
    for &(x, sin, sin_rest, cos, cos_rest) in &fixture.cases {
        let (x, sin, cos) = (f64::from_bits(x), f64::from_bits(sin), f64::from_bits(cos));
        for (x, sin, sin_rest) in [(x, sin, sin_rest), (-x, -sin, -sin_rest)] {
            let (s, c) = sin_cos(x);
            let (es, ec) = (ulps_from_exact(s, sin, sin_rest), ulps_from_exact(c, cos, cos_rest));
            assert!(es < 1.0 && ec < 1.0, "x = {x:e}: sin {s:e} ({es:.3} ulp), cos {c:e} ({ec:.3} ulp)");
            worst = worst.max(es).max(ec);
        }
    }
    println!("worst error against the references: {worst:.3} ulp");
}

#[test]
fn within_1_ulp_of_libm_next_to_multiples_of_half_pi_and_at_the_limit() {
    let mut worst: f64 = 0.0;
    // Every double within 256 ulp of k pi/2 for the first multiples, and
    // for multiples spread up to the last one below the limit.
    let spread = (1..=4096).map(|i| i * 256 - 1);
    for k in (0..2048).chain(spread) {
        let centre = (k as f64 * core::f64::consts::FRAC_PI_2).to_bits() as i64;
        for d in -256..=256 {
            let x = f64::from_bits((centre + d).max(0) as u64);
            if x <= KERNEL_LIMIT {
                worst = worst.max(check_against_libm(x));
            }
        }
    }
    // The limit: the doubles below it use the kernel, those above libm.
    for d in 0..4096 {
        worst = worst.max(check_against_libm(f64::from_bits(KERNEL_LIMIT.to_bits() - d)));
        let beyond = f64::from_bits(KERNEL_LIMIT.to_bits() + 1 + d);
        assert_eq!(sin_cos(beyond), (libm::sin(beyond), libm::cos(beyond)), "x = {beyond:e}");
    }
    // A dense grid over the angles a robot sees.
    for i in 0..=200_000 {
        worst = worst.max(check_against_libm(f64::from(i) * 1e-4));
    }
    println!("largest difference from libm: {worst} ulp");
}

#[test]
fn exact_values_at_zero_and_tiny_angles() {
    assert_eq!(sin_cos(0.0), (0.0, 1.0));
    assert_eq!(sin_cos(0.0).0.to_bits(), 0.0f64.to_bits());
    assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
    assert_eq!(sin_cos(-0.0).1, 1.0);
    for x in [5e-324, 1e-300, f64::MIN_POSITIVE, 1e-20, 2f64.powi(-27)] {
        assert_eq!(sin_cos(x), (x, 1.0), "x = {x:e}");
        assert_eq!(sin_cos(-x), (-x, 1.0), "x = {x:e}");
    }
}

/// Below pi/4 (no reduction) the bits are `libm`'s: the polynomials are
/// the same and evaluated in the same order.
fn check_libm_bits(x: f64) {
    let (s, c) = sin_cos(x);
    assert_eq!((s.to_bits(), c.to_bits()), (libm::sin(x).to_bits(), libm::cos(x).to_bits()), "x = {x:e}");
}

#[test]
fn libm_bits_up_to_a_quarter_turn() {
    for i in 0..=400_000 {
        let x = core::f64::consts::FRAC_PI_4 * f64::from(i) / 400_000.0;
        check_libm_bits(x);
        check_libm_bits(-x);
    }
    for e in -1074..-1 {
        check_libm_bits(2f64.powi(e));
        check_libm_bits(-2f64.powi(e) * 1.3);
    }
}

#[test]
fn non_finite_angles_give_nan() {
    for x in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let (s, c) = sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "sin_cos({x}) = ({s}, {c})");
    }
}

/// `sin_cos(x)` has the kernel's bits (the kernel is what the lanes of a
/// batch run unless every lane is within pi/4; the function skips its
/// reduction within pi/4, as `trig::sin_cos_small`).
fn check_kernel(x: f64) {
    let (s, c) = sin_cos_kernel(x);
    assert_eq!((s.to_bits(), c.to_bits()), (Real::sin(x).to_bits(), Real::cos(x).to_bits()), "x = {x:e}");
}

#[test]
fn the_kernel_is_the_function_within_the_limit() {
    for x in [0.0, -0.0, 5e-324, 1e-300, 0.3, -2.0, 100.0, -KERNEL_LIMIT, KERNEL_LIMIT] {
        check_kernel(x);
    }
    // Both sides of pi/4, where the function stops skipping the reduction.
    let quarter = core::f64::consts::FRAC_PI_4.to_bits();
    for bits in quarter - 4096..quarter + 4096 {
        check_kernel(f64::from_bits(bits));
        check_kernel(-f64::from_bits(bits));
    }
}

proptest! {
    #![proptest_config(common::config(20_000))]

    #[test]
    fn random_angles_within_the_limit_are_within_1_ulp_of_libm(x in -KERNEL_LIMIT..=KERNEL_LIMIT) {
        check_against_libm(x);
    }

    #[test]
    fn random_robot_angles_are_within_1_ulp_of_libm(x in -20.0f64..20.0) {
        check_against_libm(x);
        check_kernel(x);
    }

    #[test]
    fn random_angles_below_a_quarter_turn_have_libms_bits(x in -core::f64::consts::FRAC_PI_4..=core::f64::consts::FRAC_PI_4) {
        check_libm_bits(x);
    }

    #[test]
    fn random_angles_have_the_kernels_bits(x in -KERNEL_LIMIT..=KERNEL_LIMIT, tiny in -1.0f64..1.0) {
        check_kernel(x);
        check_kernel(tiny);
    }

    #[test]
    fn any_double_gives_libm_beyond_the_limit_and_nan_for_non_finite(bits in any::<u64>()) {
        let x = f64::from_bits(bits);
        let (s, c) = sin_cos(x);
        if x.is_nan() || x.is_infinite() {
            prop_assert!(s.is_nan() && c.is_nan(), "sin_cos({x}) = ({s}, {c})");
        } else if x.abs() > KERNEL_LIMIT {
            prop_assert_eq!((s.to_bits(), c.to_bits()), (libm::sin(x).to_bits(), libm::cos(x).to_bits()));
        } else {
            check_against_libm(x);
        }
    }
}
