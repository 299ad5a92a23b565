//! Sensor noise: standard normal draws addressed by `(seed, stream,
//! sample)`, so that a run's noise depends on its seed alone, not on the
//! order its draws are taken in, the thread it runs on or its place in a
//! batch. ChaCha8 (`rand_chacha`) is a counter-based generator: its stream
//! and word position select the draws directly. Normals come from pairs of
//! uniforms by the Box-Muller transform, computed with `libm`, so the same
//! seed gives the same bits on every platform.

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Most standard normals one stream gives at one sample.
pub const MAX_DRAWS: usize = 32;

/// The 32-bit words of the generator that one sample of a stream spans:
/// two per uniform, one uniform per normal.
const WORDS_PER_SAMPLE: u128 = 2 * MAX_DRAWS as u128;

/// The noise of one run.
#[derive(Clone, Debug)]
pub struct Noise {
    rng: ChaCha8Rng,
}

impl Noise {
    /// The noise of the run with `seed`.
    pub fn new(seed: u64) -> Self {
        Self { rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// `K` (at most [`MAX_DRAWS`]) independent standard normal draws of
    /// `stream` at `sample`: the same numbers for the same seed, stream and
    /// sample, whatever else was drawn.
    pub fn normals<const K: usize>(&mut self, stream: u64, sample: u64) -> [f64; K] {
        const { assert!(K <= MAX_DRAWS, "at most MAX_DRAWS normals per sample") };
        self.rng.set_stream(stream);
        self.rng.set_word_pos(u128::from(sample) * WORDS_PER_SAMPLE);
        let mut out = [0.0; K];
        for pair in out.chunks_mut(2) {
            // Uniforms in (0, 1], so that the logarithm is finite.
            let (u1, u2) = (self.uniform(), self.uniform());
            let radius = libm::sqrt(-2.0 * libm::log(u1));
            let (s, c) = libm::sincos(core::f64::consts::TAU * u2);
            pair[0] = radius * c;
            if let Some(second) = pair.get_mut(1) {
                *second = radius * s;
            }
        }
        out
    }

    /// A random 64-bit word of `stream` at `sample`, by the same addressing
    /// as [`Self::normals`] (a sweep's case seeds).
    pub fn word(&mut self, stream: u64, sample: u64) -> u64 {
        self.rng.set_stream(stream);
        self.rng.set_word_pos(u128::from(sample) * WORDS_PER_SAMPLE);
        self.rng.next_u64()
    }

    /// A uniform draw in (0, 1] with 53 random bits.
    fn uniform(&mut self) -> f64 {
        ((self.rng.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_depend_on_seed_stream_and_sample_only() {
        let mut a = Noise::new(7);
        let first: [f64; 6] = a.normals(1, 40);
        // Other draws in between, in another order: the same numbers.
        let _: [f64; 32] = a.normals(1, 41);
        let _: [f64; 3] = a.normals(2, 40);
        assert_eq!(a.normals::<6>(1, 40), first);
        let mut b = Noise::new(7);
        assert_eq!(b.normals::<6>(1, 40), first);
        // A prefix is the same draws.
        assert_eq!(b.normals::<3>(1, 40), first[..3]);
        assert_ne!(Noise::new(8).normals::<6>(1, 40), first);
        assert_ne!(b.normals::<6>(2, 40), first);
        assert_ne!(b.normals::<6>(1, 39), first);
    }

    #[test]
    fn words_depend_on_seed_stream_and_sample_only() {
        let mut a = Noise::new(3);
        let w = a.word(5, 9);
        let _: [f64; 4] = a.normals(5, 10);
        assert_eq!(a.word(5, 9), w);
        assert_eq!(Noise::new(3).word(5, 9), w);
        assert_ne!(a.word(5, 10), w);
        assert_ne!(a.word(6, 9), w);
        assert_ne!(Noise::new(4).word(5, 9), w);
    }

    #[test]
    fn draws_are_standard_normal() {
        let mut noise = Noise::new(1);
        let n = 20_000u64;
        let (mut sum, mut squares, mut beyond) = (0.0, 0.0, 0usize);
        for k in 0..n {
            for v in noise.normals::<4>(3, k) {
                sum += v;
                squares += v * v;
                beyond += usize::from(v.abs() > 1.959_963_984_540_054);
            }
        }
        let count = (4 * n) as f64;
        let (mean, var) = (sum / count, squares / count - (sum / count).powi(2));
        // Five standard errors: mean sd 1/sqrt(n), variance sd sqrt(2/n),
        // the 5 % tail's count sd sqrt(n p (1 - p)).
        assert!(mean.abs() < 5.0 / count.sqrt(), "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / count).sqrt(), "variance {var}");
        let tail = beyond as f64 / count;
        assert!((tail - 0.05).abs() < 5.0 * (0.05 * 0.95 / count).sqrt(), "tail {tail}");
    }
}
