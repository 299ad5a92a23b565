//! Angles that wrap: a heading is the same after a whole turn, so the error
//! a controller acts on is taken the short way round.

use crate::real::Real;

/// `a` (rad) moved by whole turns into (-pi, pi]; `a` itself, bit for bit,
/// when it already lies there (and when it is not finite).
#[inline]
pub fn wrap<T: Real>(a: T) -> T {
    let pi = T::lit(core::f64::consts::PI);
    if (a > -pi && a <= pi) || !a.is_finite() {
        return a;
    }
    let turn = T::lit(core::f64::consts::TAU);
    let w = a - turn * ((a + pi) / turn).floor();
    // Rounding can leave `w` a hair outside; one more turn brings it in.
    if w <= -pi {
        w + turn
    } else if w > pi {
        w - turn
    } else {
        w
    }
}

/// The angle `measured` (rad) moved by whole turns to within half a turn of
/// `target` (so that `target - measured` lies in (-pi, pi]); `measured`
/// itself when it already is.
#[inline]
pub fn near<T: Real>(measured: T, target: T) -> T {
    let error = target - measured;
    let wrapped = wrap(error);
    if wrapped == error || !wrapped.is_finite() {
        measured
    } else {
        target - wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{PI, TAU};

    #[test]
    fn wraps_into_the_half_open_turn() {
        for a in [0.0, 1.0, -1.0, PI, -PI + 1e-12, 3.0] {
            assert_eq!(wrap(a).to_bits(), f64::to_bits(a), "{a} is inside");
        }
        assert_eq!(wrap(-PI), PI);
        for (a, want) in [(6.2, 6.2 - TAU), (-6.2, TAU - 6.2), (12.0, 12.0 - 2.0 * TAU), (3.0 * PI, PI)] {
            assert!((wrap(a) - want).abs() < 1e-14, "wrap({a}) = {}", wrap(a));
        }
        for a in [1e6, -1e6, 123.456, -7.0 * PI, 1e15] {
            let w = wrap(a);
            assert!(w > -PI && w <= PI, "wrap({a}) = {w}");
            let turns = (a - w) / TAU;
            assert!((turns - turns.round()).abs() < 1e-6 * turns.abs().max(1.0), "{a}: {turns} turns");
        }
        let f = wrap(7.0f32);
        assert!((f - (7.0 - core::f32::consts::TAU)).abs() < 1e-6);
        assert!(wrap(f64::NAN).is_nan());
        assert_eq!(wrap(f64::INFINITY), f64::INFINITY);
    }

    #[test]
    fn a_measured_angle_is_taken_the_short_way_round() {
        assert_eq!(near(0.3, 0.1), 0.3);
        assert!((near(6.2, 0.0) - (6.2 - TAU)).abs() < 1e-15);
        assert!((near(-3.0, 3.0) - (-3.0 + TAU)).abs() < 1e-15);
    }
}
