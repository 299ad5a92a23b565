//! Degrees at the file boundary, and the hints for a value written in the
//! other unit: robot files give angles in degrees, the parameter table
//! (and so `[model.params]` and `--param`) in radians.

use std::f64::consts::FRAC_PI_2;

use ballbot_core::display::Num;
use ballbot_core::models::ballbot::ParamError;
use ballbot_core::BallbotParams;

use crate::robot::Robot;

/// Ulps either side of `to_degrees` searched for a value that converts back
/// exactly: the two roundings (to degrees and back) move it by at most two.
const SEARCH_ULPS: usize = 8;

/// `rad` in degrees as a file writes it: the degree value with the
/// shortest decimal form among those whose `to_radians` is `rad` bit for
/// bit; `rad.to_degrees()` if none is (an angle set in radians that no
/// double in degrees converts to: it reads back within one ulp).
pub fn degrees(rad: f64) -> f64 {
    let d = rad.to_degrees();
    if !d.is_finite() {
        return d;
    }
    let mut best: Option<(usize, f64)> = None;
    let (mut below, mut above) = (d, d);
    for _ in 0..=SEARCH_ULPS {
        for candidate in [below, above] {
            if candidate.to_radians().to_bits() == rad.to_bits() {
                let len = format!("{candidate:?}").len();
                if best.map_or(true, |(l, _)| len < l) {
                    best = Some((len, candidate));
                }
            }
        }
        below = -next_up(-below);
        above = next_up(above);
    }
    best.map_or(d, |(_, v)| v)
}

/// The next double above the finite `x`.
fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

/// A hint for a contact zenith given in degrees (`wheels.zenith_deg`) that
/// looks like radians: at most pi/2, which as degrees puts the wheels at
/// the top of the ball.
pub(crate) fn zenith_looks_like_radians(zenith_deg: f64) -> Option<String> {
    (zenith_deg > 0.0 && zenith_deg <= FRAC_PI_2).then(|| {
        format!(
            "it looks like radians ({} rad is {} deg): zenith_deg is in degrees",
            Num(zenith_deg),
            Num(zenith_deg.to_degrees())
        )
    })
}

/// A hint for wheel azimuths in degrees (`wheels.azimuths_deg`) that look
/// like radians: all within one turn's worth of radians, 2 pi.
pub(crate) fn azimuths_look_like_radians(azimuths_deg: &[f64]) -> Option<String> {
    let turn = std::f64::consts::TAU * (1.0 + 1e-9);
    azimuths_deg.iter().all(|a| a.abs() <= turn).then(|| {
        // To a tenth of a degree: enough to recognise the intended set.
        let degrees: Vec<String> =
            azimuths_deg.iter().map(|a| Num((a.to_degrees() * 10.0).round() / 10.0).to_string()).collect();
        format!(
            "they all lie within 2 pi and look like radians ([{}] deg): azimuths_deg is in degrees",
            degrees.join(", ")
        )
    })
}

/// A hint for the refused value of `e` (an error of [`Robot::check`]) when
/// its parameter is an angle in radians and the value, read as degrees and
/// converted, would be accepted: `contact_zenith = 40`.
pub(crate) fn degrees_hint(robot: &Robot, e: &ParamError) -> Option<String> {
    let names = BallbotParams::<f64>::NAMES;
    let i = names.iter().position(|n| *n == e.field)?;
    if BallbotParams::<f64>::UNITS[i] != "rad" || e.wheel.is_some() {
        return None;
    }
    let value = robot.scalars[i];
    let mut as_radians = robot.clone();
    as_radians.scalars[i] = value.to_radians();
    as_radians.check().is_ok().then(|| {
        format!("{} looks like degrees: {} deg is {} rad", Num(value), Num(value), Num(value.to_radians()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_read_back_to_the_same_radians_and_stay_short() {
        for d in [0.0, 90.0, 120.0, 240.0, 38.8721, 72.0, -30.0, 359.999, 1e-9, 123.456_789_012_345] {
            let back = degrees(f64::to_radians(d));
            assert_eq!(back.to_radians().to_bits(), d.to_radians().to_bits(), "{d}");
            assert!(format!("{back:?}").len() <= format!("{d:?}").len(), "{d} -> {back}");
        }
        assert_eq!(degrees(120f64.to_radians()), 120.0);
        assert!(degrees(f64::NAN).is_nan());
        assert_eq!(degrees(f64::INFINITY), f64::INFINITY);
    }

    #[test]
    fn every_radian_value_from_degrees_has_an_exact_degree_form() {
        // 20,000 degree values spread over several turns, including ones
        // with many digits: each one's radians convert back exactly.
        let mut x = 0.123_456_789_f64;
        for _ in 0..20_000 {
            x = (x * 7919.0 + 0.618_033_988_749_894_9).fract();
            let d = (x - 0.5) * 2000.0;
            let r = d.to_radians();
            assert_eq!(degrees(r).to_radians().to_bits(), r.to_bits(), "{d}");
        }
    }

    #[test]
    fn radian_looking_angles_get_the_hint() {
        let hint = zenith_looks_like_radians(0.785).unwrap();
        assert!(hint.contains("0.785 rad is 44.9"), "{hint}");
        assert!(zenith_looks_like_radians(45.0).is_none());
        assert!(zenith_looks_like_radians(-1.0).is_none());
        let hint = azimuths_look_like_radians(&[0.0, 2.0944, 4.18879]).unwrap();
        assert!(hint.contains("look like radians"), "{hint}");
        assert!(azimuths_look_like_radians(&[0.0, 120.0, 240.0]).is_none());
    }
}
