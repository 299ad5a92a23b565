//! The core models a batch can evaluate in [`Lanes`]: `L` robots per
//! evaluation, each lane with its own robot's parameters.

use ballbot_core::models::ballbot::{INPUTS, STATES};
use ballbot_core::models::cart::{self, Cart};
use ballbot_core::{Ballbot, BallbotParams, Dynamics, ThesisBallbot};

use crate::lanes::Lanes;

/// A core model with a form in [`Lanes`] arithmetic.
pub trait Vectorised<const N: usize, const M: usize>: Dynamics<f64, N, M> + Sync {
    /// The model in `L` lanes.
    type Lanes<const L: usize>: Dynamics<Lanes<L>, N, M> + Sync;

    /// `models` side by side, lane `k` computing exactly as `models[k]`
    /// alone; `None` where they cannot share a vector (a batch then steps
    /// each robot alone in `f64`).
    fn lanes_of<const L: usize>(models: [&Self; L]) -> Option<Self::Lanes<L>>;
}

/// Lane `k` of the result is `f(models[k])[j]` at index `j`.
fn gather<S, const L: usize, const K: usize>(models: &[&S; L], f: impl Fn(&S) -> [f64; K]) -> [Lanes<L>; K] {
    let values = models.map(f);
    core::array::from_fn(|j| Lanes(core::array::from_fn(|k| values[k][j])))
}

/// Robots of one wheel count share a vector when they take the same path
/// through the model (balanced wheel sets, or irregular ones).
impl<const W: usize> Vectorised<STATES, W> for Ballbot<f64, W> {
    type Lanes<const L: usize> = Ballbot<Lanes<L>, W>;

    fn lanes_of<const L: usize>(models: [&Self; L]) -> Option<Ballbot<Lanes<L>, W>> {
        let balanced = models.first()?.is_balanced();
        if models.iter().any(|m| m.is_balanced() != balanced) {
            return None;
        }
        let scalars = gather(&models, |m| m.params().to_array());
        let azimuths = gather(&models, |m| m.params().wheel_azimuths);
        Some(Ballbot::unchecked(BallbotParams::from_parts(&scalars, azimuths), balanced))
    }
}

/// The thesis's model (the ballbot's state, four wheels) solves with pivoting LU, whose pivot choice may differ
/// between robots: a batch steps it robot by robot.
impl Vectorised<STATES, INPUTS> for ThesisBallbot<f64> {
    type Lanes<const L: usize> = ThesisBallbot<Lanes<L>>;

    fn lanes_of<const L: usize>(_: [&Self; L]) -> Option<ThesisBallbot<Lanes<L>>> {
        None
    }
}

/// A batch steps the cart robot by robot.
impl Vectorised<{ cart::STATES }, { cart::INPUTS }> for Cart<f64> {
    type Lanes<const L: usize> = Cart<Lanes<L>>;

    fn lanes_of<const L: usize>(_: [&Self; L]) -> Option<Cart<Lanes<L>>> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ballbot_core::models::ballbot::{MAX_WHEELS, MIN_WHEELS};
    use ballbot_core::with_wheel_count;

    /// For every wheel count, balanced sets and irregular ones.
    #[test]
    fn the_ballbot_has_a_lanes_form() {
        for wheels in MIN_WHEELS..=MAX_WHEELS {
            for irregular in [0.0, 17.0] {
                let lanes = with_wheel_count!(wheels, W => {
                    let degrees: [f64; W] =
                        core::array::from_fn(|i| 360.0 * i as f64 / W as f64 + irregular * (i % 2) as f64);
                    let model = Ballbot::new(BallbotParams::<f64>::default().with_wheel_azimuths_deg(degrees));
                    let model = model.unwrap();
                    Ballbot::lanes_of([&model; 8]).is_some()
                }, else false);
                assert!(
                    lanes,
                    "{wheels} wheels (+{irregular} deg): batch stepping would go one robot at a time"
                );
            }
        }
    }

    /// A balanced and an irregular wheel set take different paths: no
    /// shared vector.
    #[test]
    fn balanced_and_irregular_sets_do_not_share() {
        let balanced = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        let irregular =
            Ballbot::new(BallbotParams::<f64>::default().with_wheel_azimuths_deg([0.0, 100.0, 180.0, 270.0]));
        let irregular = irregular.unwrap();
        assert!(Ballbot::lanes_of([&balanced, &irregular]).is_none());
        assert!(Ballbot::lanes_of([&irregular, &irregular]).is_some());
    }
}
