//! The distributions of a sweep's draws, sampled by the core's
//! counter-based generator: a case's draw depends on the sweep's seed, the
//! draw's place and the case's index alone, never on which thread or Ray
//! worker runs it or in which order.

use ballbot_core::display::Num;
use ballbot_core::sim::noise::{Noise, MAX_DRAWS};
use serde::Deserialize;

/// A named distribution.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DistKind {
    /// `mean + sd z` for a standard normal `z`.
    Normal,
    /// Uniform from `min` to `max`.
    Uniform,
    /// `exp(mean + sd z)`: `mean` and `sd` are the logarithm's.
    #[serde(rename = "lognormal", alias = "log_normal", alias = "log-normal")]
    LogNormal,
}

impl DistKind {
    /// The name a sweep file gives it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Normal => "normal",
            Self::Uniform => "uniform",
            Self::LogNormal => "lognormal",
        }
    }
}

/// A distribution with its bounds, absolute or relative to the base value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dist {
    /// Its kind.
    pub kind: DistKind,
    /// The normal's mean (of the logarithm for a log-normal); unused for
    /// a uniform.
    pub mean: f64,
    /// The normal's standard deviation (of the logarithm for a
    /// log-normal); unused for a uniform.
    pub sd: f64,
    /// The lowest value a draw may take (the uniform's low end); draws
    /// outside the bounds are drawn again (a truncated distribution).
    pub min: f64,
    /// The highest (the uniform's high end).
    pub max: f64,
    /// True: the draw is relative to the base scenario's value, a fraction
    /// added to it (`base (1 + draw)`) for a normal or uniform, a factor on
    /// it (`base draw`) for a log-normal.
    pub relative: bool,
}

/// The least probability the bounds may keep of a normal or log-normal: a
/// narrower window is almost surely a mistake, and would cost many draws.
pub const LEAST_MASS: f64 = 0.01;

/// Batches of [`MAX_DRAWS`] normals tried before a truncated draw gives
/// up: with [`LEAST_MASS`] kept, failing has probability `0.99^32000`.
const ATTEMPTS: u64 = 1000;

/// The standard normal's distribution function.
fn phi(z: f64) -> f64 {
    0.5 * libm::erfc(-z / core::f64::consts::SQRT_2)
}

impl Dist {
    /// The bounds of the underlying standard normal `z`.
    fn z_bounds(&self) -> (f64, f64) {
        let z = |x: f64| match self.kind {
            DistKind::LogNormal if x <= 0.0 => f64::NEG_INFINITY,
            DistKind::LogNormal => (x.ln() - self.mean) / self.sd,
            _ => (x - self.mean) / self.sd,
        };
        (z(self.min), z(self.max))
    }

    /// An error if the bounds keep less than [`LEAST_MASS`] of a normal or
    /// log-normal.
    pub fn check_mass(&self) -> Result<(), String> {
        if self.kind == DistKind::Uniform {
            return Ok(());
        }
        let (lo, hi) = self.z_bounds();
        let mass = phi(hi) - phi(lo);
        if mass < LEAST_MASS {
            return Err(format!(
                "min = {} and max = {} keep {mass:.2e} of the {} distribution, at least {LEAST_MASS}: \
                 widen them or move the mean",
                Num(self.min),
                Num(self.max),
                self.kind.name()
            ));
        }
        Ok(())
    }

    /// A value the distribution can take (its mean or median, held within
    /// the bounds): what the sweep's check resolves a draw's path with.
    pub fn probe(&self) -> f64 {
        let centre = match self.kind {
            DistKind::Normal => self.mean,
            DistKind::Uniform => 0.5 * (self.min + self.max),
            DistKind::LogNormal => self.mean.exp(),
        };
        centre.clamp(self.min, self.max)
    }

    /// The draw of case `case` for the draw in place `place`, from the
    /// sweep's generator.
    pub fn sample(&self, noise: &mut Noise, place: u64, case: u64) -> f64 {
        for attempt in 0..ATTEMPTS {
            // A stream per (place, attempt); the case is the sample.
            let z: [f64; MAX_DRAWS] = noise.normals(DRAW_STREAMS + place * ATTEMPTS + attempt, case);
            for z in z {
                let x = match self.kind {
                    DistKind::Normal => self.mean + self.sd * z,
                    DistKind::Uniform => self.min + (self.max - self.min) * phi(z),
                    DistKind::LogNormal => (self.mean + self.sd * z).exp(),
                };
                if (self.min..=self.max).contains(&x) {
                    return x;
                }
            }
        }
        // Unreachable in practice (see ATTEMPTS); the nearest bound keeps
        // the case valid rather than failing it.
        self.probe()
    }
}

/// The first stream of the draws; the streams below are the case seeds'.
pub(crate) const DRAW_STREAMS: u64 = 1 << 32;

/// The noise seed of case `case`: a random non-negative whole number (a
/// scenario's `simulation.seed`) from the sweep's generator.
pub fn case_seed(noise: &mut Noise, case: u64) -> u64 {
    noise.word(0, case) >> 1
}
