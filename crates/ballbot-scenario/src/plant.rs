//! The model of a resolved scenario, built once when it is resolved: the
//! robot's run-time wheel count becomes a type here, and only here.

use ballbot_core::models::ballbot::{ParamError, MAX_WHEELS, MIN_WHEELS, STATES};
use ballbot_core::models::cart::Cart;
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams, ThesisBallbot};

use crate::spec::ModelSpec;

/// A scenario's model, built and validated, one variant per wheel count of
/// the physical ballbot.
#[derive(Clone, Debug)]
pub enum Plant {
    /// The physical ballbot on three wheels.
    Ballbot3(Ballbot<f64, 3>),
    /// On four wheels.
    Ballbot4(Ballbot<f64, 4>),
    /// On five wheels.
    Ballbot5(Ballbot<f64, 5>),
    /// On six wheels.
    Ballbot6(Ballbot<f64, 6>),
    /// The thesis's model.
    Thesis(ThesisBallbot<f64>),
    /// The two-wheeled cart.
    Cart(Cart<f64>),
}

// The variants are the counts from MIN_WHEELS to MAX_WHEELS.
const _: () = assert!(MIN_WHEELS == 3 && MAX_WHEELS == 6);

/// `$body` with `$m` bound to the physical ballbot of whichever wheel count
/// `$plant` has (the body is compiled once per count); the other plants by
/// the arms that follow:
///
/// ```
/// use ballbot_scenario::plant::Plant;
/// let kugle = ballbot_robot::load("kugle", "".as_ref())?;
/// let plant = Plant::build(&ballbot_scenario::ModelSpec::Ballbot(kugle))?;
/// let wheels = ballbot_scenario::each_ballbot!(&plant, m => m.params().wheel_azimuths.len(), _ => 0);
/// assert_eq!(wheels, 3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[macro_export]
macro_rules! each_ballbot {
    ($plant:expr, $m:ident => $body:expr, $($rest:pat => $other:expr),+ $(,)?) => {
        match $plant {
            $crate::plant::Plant::Ballbot3($m) => $body,
            $crate::plant::Plant::Ballbot4($m) => $body,
            $crate::plant::Plant::Ballbot5($m) => $body,
            $crate::plant::Plant::Ballbot6($m) => $body,
            $($rest => $other),+
        }
    };
}
pub use crate::each_ballbot;

macro_rules! from_ballbot {
    ($($variant:ident = $w:literal),*) => {$(
        impl From<Ballbot<f64, $w>> for Plant {
            fn from(model: Ballbot<f64, $w>) -> Self {
                Self::$variant(model)
            }
        }
    )*};
}
from_ballbot!(Ballbot3 = 3, Ballbot4 = 4, Ballbot5 = 5, Ballbot6 = 6);

impl Plant {
    /// The model inside, to be taken back as its own type.
    pub fn as_any(&self) -> &dyn std::any::Any {
        each_ballbot!(self, m => m as &dyn std::any::Any, Plant::Thesis(m) => m, Plant::Cart(m) => m)
    }

    /// The rest state at `heading` (rad) of a ballbot whose upright is no
    /// equilibrium ([`Ballbot::trim`]: tilted so that body and wheels
    /// balance over the ball); `None` where the upright is the rest.
    pub fn rest(&self, heading: f64) -> Option<[f64; STATES]> {
        each_ballbot!(self, m => (!m.is_balanced()).then(|| m.trim(heading).to_array()), _ => None)
    }

    /// The model of `spec`, built: an error names the parameter (and the
    /// wheel) that describes no physical robot.
    pub fn build(spec: &ModelSpec) -> Result<Self, ParamError> {
        match spec {
            ModelSpec::Ballbot(robot) => with_wheel_count!(robot.wheels(), W => {
                let azimuths: [f64; W] = core::array::from_fn(|i| robot.azimuths[i]);
                Ballbot::new(BallbotParams::from_parts(&robot.scalars, azimuths)).map(Self::from)
            }, else Err(ParamError {
                field: "wheel_azimuths",
                wheel: None,
                value: robot.wheels() as f64,
                reason: "must list 3 to 6 wheels",
            })),
            ModelSpec::Thesis(p) => ThesisBallbot::new(*p).map(Self::Thesis),
            ModelSpec::Cart(p, contact) => Cart::new(*p, *contact).map(Self::Cart),
        }
    }
}

/// Two plants are equal when they are the same model with the same numbers.
impl PartialEq for Plant {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::Ballbot3(a), Self::Ballbot3(b)) => a.params() == b.params(),
            (Self::Ballbot4(a), Self::Ballbot4(b)) => a.params() == b.params(),
            (Self::Ballbot5(a), Self::Ballbot5(b)) => a.params() == b.params(),
            (Self::Ballbot6(a), Self::Ballbot6(b)) => a.params() == b.params(),
            (Self::Thesis(a), Self::Thesis(b)) => a.params() == b.params(),
            (Self::Cart(a), Self::Cart(b)) => a.params() == b.params() && a.contact() == b.contact(),
            _ => false,
        }
    }
}
