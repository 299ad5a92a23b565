//! A run without a log admits a sample by checking the numbers its log
//! messages would hold without building them (`LoggedModel::state_finite`,
//! `Logged::terms_finite`): over states of every magnitude, non-finite
//! entries included, each check agrees with the check of the message
//! built as JSON (`finite_json`), for every model and controller kind.

use ballbot_scenario::controller::{ballbot_controller, open_loop, Logged};
use ballbot_scenario::log::finite_json;
use ballbot_scenario::model::LoggedModel;
use ballbot_scenario::plant::{each_ballbot, Plant};
use ballbot_scenario::{shipped, Scenario};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// States drawn per model and controller.
const STATES_DRAWN: usize = 2000;

/// Magnitudes from everyday to overflowing their squares and products,
/// and the non-finite values.
const MAGNITUDES: [f64; 9] = [0.0, 0.3, 2.0, 1e100, 1e150, 1e160, 1e300, f64::INFINITY, f64::NAN];

fn plan(name: &str) -> Scenario {
    shipped::find(name.as_ref()).unwrap().read().unwrap()
}

/// A state whose entries each take a random magnitude and sign; most
/// entries stay small, so that one large entry decides.
fn state<const N: usize>(rng: &mut ChaCha8Rng) -> [f64; N] {
    core::array::from_fn(|_| {
        let m = if rng.random_bool(0.7) { MAGNITUDES[1] } else { *MAGNITUDES.choose(rng).unwrap() };
        if rng.random_bool(0.5) {
            -m
        } else {
            m
        }
    })
}

/// Both checks agree at random states, for `model` and `controller`
/// (updated at each state, as a run does before the check).
fn agree<P: LoggedModel<N, M>, const N: usize, const M: usize>(
    name: &str,
    model: &P,
    mut controller: Box<dyn Logged<N, M>>,
    rng: &mut ChaCha8Rng,
) {
    let (mut finite, mut not) = (0, 0);
    for _ in 0..STATES_DRAWN {
        let x = state::<N>(rng);
        let t = *[0.0, 1.5, 1e300].choose(rng).unwrap();
        let fast = model.state_finite(t, &x);
        assert_eq!(fast, finite_json(&model.state_message(t, &x)), "{name}: state at t = {t}, x = {x:?}");
        let _ = controller.update(t, 1e-3, &x);
        let terms = controller.terms_finite(&x);
        assert_eq!(terms, finite_json(&controller.terms(&x)), "{name}: terms at x = {x:?}");
        if fast {
            finite += 1;
        } else {
            not += 1;
        }
    }
    // The draws reach both answers.
    assert!(finite > 0 && not > 0, "{name}: {finite} finite, {not} not");
}

#[test]
fn the_no_log_checks_agree_with_the_messages() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for name in ["lqr", "pid", "robot-kugle-lqr", "robot-rezero-pid", "thesis-lqr", "thesis-pid", "cart-arc"]
    {
        let plan = plan(name);
        each_ballbot!(&plan.plant,
            m => agree(name, m, ballbot_controller(&plan.controller).unwrap(), &mut rng),
            Plant::Thesis(m) => agree(name, m, ballbot_controller(&plan.controller).unwrap(), &mut rng),
            Plant::Cart(m) => agree(name, m, open_loop(&plan.controller).unwrap(), &mut rng),
        );
    }
}
