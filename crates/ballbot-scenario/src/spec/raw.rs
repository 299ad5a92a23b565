//! The scenario file's schema as serde reads it: every value keeps its
//! byte span, for messages that point at it. [`super::check`] turns it into
//! a [`super::Scenario`].

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

use super::{ControllerKind, LqrStates, ModelKind, OperatingPoint, Weights};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub(super) description: String,
    pub(super) model: RawModel,
    #[serde(default)]
    pub(super) initial: Option<Spanned<RawInitial>>,
    pub(super) simulation: RawSimulation,
    #[serde(default)]
    pub(super) controller: Option<Spanned<RawController>>,
    #[serde(default, rename = "disturbance")]
    pub(super) disturbances: Vec<Spanned<RawDisturbance>>,
    #[serde(default)]
    pub(super) output: RawOutput,
    #[serde(default)]
    pub(super) actuators: Option<Spanned<BTreeMap<Spanned<String>, Spanned<Setting>>>>,
    #[serde(default)]
    pub(super) sensors: Option<Spanned<RawSensors>>,
    #[serde(default)]
    pub(super) estimator: Option<Spanned<RawEstimator>>,
    #[serde(default)]
    pub(super) reference: Option<Spanned<RawReference>>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum ReferenceKind {
    Waypoints,
    Velocity,
    Line,
    Circle,
    Figure8,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawReference {
    pub(super) kind: Spanned<ReferenceKind>,
    pub(super) speed: Option<Spanned<f64>>,
    pub(super) max_accel: Option<Spanned<f64>>,
    pub(super) max_lean_deg: Option<Spanned<f64>>,
    pub(super) direction: Option<Spanned<f64>>,
    pub(super) heading: Option<Spanned<f64>>,
    pub(super) radius: Option<Spanned<f64>>,
    pub(super) size: Option<Spanned<f64>>,
    pub(super) points: Option<Spanned<Vec<Spanned<[f64; 2]>>>>,
    pub(super) commands: Option<Spanned<Vec<Spanned<RawCommand>>>>,
    pub(super) max_heading_accel: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCommand {
    pub(super) t: f64,
    pub(super) velocity: [f64; 2],
    #[serde(default)]
    pub(super) heading_rate: f64,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum EstimatorKind {
    True,
    Complementary,
    Kalman,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum GainKind {
    Steady,
    Varying,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEstimator {
    pub(super) kind: Spanned<EstimatorKind>,
    pub(super) time_constant: Option<Spanned<f64>>,
    pub(super) torque_noise: Option<Spanned<f64>>,
    pub(super) gain: Option<Spanned<GainKind>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSensors {
    pub(super) imu: Option<Spanned<RawImu>>,
    pub(super) encoders: Option<Spanned<RawEncoders>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawImu {
    pub(super) rate: Option<Spanned<f64>>,
    pub(super) position: Option<Spanned<Vec<f64>>>,
    pub(super) gyro_noise_density: Option<Spanned<f64>>,
    pub(super) accel_noise_density: Option<Spanned<f64>>,
    pub(super) gyro_bias: Option<Spanned<Vec<f64>>>,
    pub(super) gyro_bias_walk: Option<Spanned<f64>>,
    pub(super) accel_bias: Option<Spanned<Vec<f64>>>,
    pub(super) latency: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEncoders {
    pub(super) rate: Option<Spanned<f64>>,
    pub(super) counts_per_rev: Option<Spanned<f64>>,
    pub(super) latency: Option<Spanned<i64>>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum RawContact {
    Free,
    NoSlip,
}

#[derive(Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawModel {
    pub(super) kind: Spanned<ModelKind>,
    pub(super) robot: Option<Spanned<String>>,
    #[serde(default)]
    pub(super) params: BTreeMap<Spanned<String>, Spanned<f64>>,
    /// The robot as it actually is where it differs from `params`, which
    /// the controller, estimator and reference are designed on.
    #[serde(default)]
    pub(super) actual: Option<Spanned<BTreeMap<Spanned<String>, Spanned<f64>>>>,
    pub(super) contact: Option<Spanned<RawContact>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawInitial {
    pub(super) q: Option<Spanned<Vec<Spanned<f64>>>>,
    pub(super) q_dot: Option<Spanned<Vec<Spanned<f64>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSimulation {
    pub(super) duration: Spanned<f64>,
    pub(super) integrator: Spanned<AnyIntegrator>,
    pub(super) max_tilt_deg: Option<Spanned<f64>>,
    pub(super) seed: Option<Spanned<i64>>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum IntegratorKind {
    Rk4,
    Dopri5,
}

/// The integrator: a table, or its kind alone (`integrator = "rk4"`, the
/// defaults for the rest).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIntegrator {
    pub(super) kind: IntegratorKind,
    pub(super) dt: Option<Spanned<f64>>,
    pub(super) rtol: Option<Spanned<f64>>,
    pub(super) atol: Option<Spanned<f64>>,
}

/// The integrator in either form: `integrator = "rk4"` or `integrator = {
/// kind = "rk4", ... }`; anything else is refused naming the two forms.
pub(super) struct AnyIntegrator(pub(super) RawIntegrator);

impl<'de> Deserialize<'de> for AnyIntegrator {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = RawIntegrator;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "an integrator: \"rk4\", \"dopri5\" or a table such as { kind = \"rk4\", dt = 0.0005 }",
                )
            }
            fn visit_str<E: serde::de::Error>(self, kind: &str) -> Result<RawIntegrator, E> {
                let kind = IntegratorKind::deserialize(serde::de::value::StrDeserializer::<E>::new(kind))?;
                Ok(RawIntegrator { kind, dt: None, rtol: None, atol: None })
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<RawIntegrator, A::Error> {
                RawIntegrator::deserialize(serde::de::value::MapAccessDeserializer::new(map))
            }
        }
        d.deserialize_any(Visitor).map(Self)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawController {
    pub(super) kind: Spanned<ControllerKind>,
    pub(super) rate: Option<Spanned<f64>>,
    pub(super) torque_limit: Option<Spanned<f64>>,
    pub(super) schedule: Option<Spanned<Vec<Spanned<RawStep>>>>,
    pub(super) tuning: Option<Spanned<RawTuning>>,
    pub(super) tilt: Option<Spanned<RawGains>>,
    pub(super) heading: Option<Spanned<RawGains>>,
    pub(super) position: Option<Spanned<RawGains>>,
    pub(super) target: Option<Spanned<RawTarget>>,
    pub(super) states: Option<Spanned<LqrStates>>,
    pub(super) at: Option<Spanned<OperatingPoint>>,
    pub(super) q: Option<Spanned<Weights>>,
    pub(super) r: Option<Spanned<Weights>>,
    pub(super) gain: Option<Spanned<Vec<Vec<f64>>>>,
    pub(super) discrete: Option<Spanned<bool>>,
    pub(super) delay: Option<Spanned<i64>>,
    pub(super) horizon: Option<Spanned<i64>>,
    pub(super) mpc_rate: Option<Spanned<f64>>,
    pub(super) max_lean_deg: Option<Spanned<f64>>,
    pub(super) max_iterations: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawStep {
    pub(super) t: f64,
    pub(super) tau: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTuning {
    pub(super) tilt_bandwidth: Spanned<f64>,
    pub(super) heading_bandwidth: Spanned<f64>,
    pub(super) position_bandwidth: Option<Spanned<f64>>,
    pub(super) max_lean_deg: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGains {
    pub(super) kp: f64,
    #[serde(default)]
    pub(super) ki: f64,
    #[serde(default)]
    pub(super) kd: f64,
    #[serde(default)]
    pub(super) filter: f64,
    pub(super) limit: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTarget {
    #[serde(default)]
    pub(super) x: f64,
    #[serde(default)]
    pub(super) y: f64,
    #[serde(default)]
    pub(super) heading: f64,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub(super) enum DisturbanceKind {
    Impulse,
    Push,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDisturbance {
    pub(super) kind: DisturbanceKind,
    pub(super) t: f64,
    pub(super) impulse: Option<[f64; 3]>,
    pub(super) force: Option<[f64; 3]>,
    pub(super) duration: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOutput {
    pub(super) path: Option<Spanned<String>>,
    pub(super) state_rate: Option<Spanned<StateRate>>,
    pub(super) scene_rate: Option<Spanned<f64>>,
}

/// `output.state_rate`: a rate (Hz), or `"every"` for every control sample.
#[derive(Clone, Copy)]
pub(super) enum StateRate {
    Hz(f64),
    Every,
}

impl<'de> Deserialize<'de> for StateRate {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = StateRate;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a state rate: a number of Hz, or \"every\" for every control sample")
            }
            fn visit_f64<E: serde::de::Error>(self, hz: f64) -> Result<StateRate, E> {
                Ok(StateRate::Hz(hz))
            }
            fn visit_i64<E: serde::de::Error>(self, hz: i64) -> Result<StateRate, E> {
                Ok(StateRate::Hz(hz as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, hz: u64) -> Result<StateRate, E> {
                Ok(StateRate::Hz(hz as f64))
            }
            fn visit_str<E: serde::de::Error>(self, word: &str) -> Result<StateRate, E> {
                match word {
                    "every" => Ok(StateRate::Every),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(word), &self)),
                }
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// A value of a table whose keys take either a number or a word (the
/// `[actuators]` table: `kind = "dc_motor"`, `current_limit = 10`).
#[derive(Clone, Debug)]
pub(super) enum Setting {
    Number(f64),
    Word(String),
}

impl<'de> Deserialize<'de> for Setting {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Setting;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number or a word in quotes")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Setting, E> {
                Ok(Setting::Number(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Setting, E> {
                Ok(Setting::Number(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Setting, E> {
                Ok(Setting::Number(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Setting, E> {
                Ok(Setting::Word(v.to_owned()))
            }
        }
        d.deserialize_any(Visitor)
    }
}
