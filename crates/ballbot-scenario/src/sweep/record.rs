//! What a sweep records of each case: scalars of the run's summary.

use crate::record::RunOutcome;
use crate::RunSummary;

/// A scalar of a run's summary, as a sweep file names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// How the run ended: `completed`, `fell`, `diverged` (text), or
    /// `invalid` for a case whose values make no scenario.
    Outcome,
    /// When it fell (s); empty if it did not.
    FallTime,
    /// When the body angles last left their band (s); empty if unsettled.
    SettlingTime,
    /// The largest tilt (rad).
    PeakTilt,
    /// The largest tilt (deg), as the summary gives it.
    PeakTiltDeg,
    /// The largest applied wheel torque (N m).
    PeakTorque,
    /// The ball's final distance from where it should be (m).
    FinalPositionError,
    /// The RMS distance from the reference (m).
    TrackingErrorRms,
    /// The largest distance from the reference (m).
    TrackingErrorPeak,
    /// Simulated time reached (s).
    TEnd,
    /// Control samples taken.
    Samples,
}

/// Every quantity, in the order the documentation lists them.
pub const QUANTITIES: [Quantity; 11] = [
    Quantity::Outcome,
    Quantity::FallTime,
    Quantity::SettlingTime,
    Quantity::PeakTilt,
    Quantity::PeakTiltDeg,
    Quantity::PeakTorque,
    Quantity::FinalPositionError,
    Quantity::TrackingErrorRms,
    Quantity::TrackingErrorPeak,
    Quantity::TEnd,
    Quantity::Samples,
];

/// A recorded value: text (the outcome) or a number, absent where the
/// summary has none.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Text.
    Text(String),
    /// A number, or none.
    Number(Option<f64>),
}

impl Quantity {
    /// The name a sweep file and the results' column give it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Outcome => "outcome",
            Self::FallTime => "fall_time",
            Self::SettlingTime => "settling_time",
            Self::PeakTilt => "peak_tilt",
            Self::PeakTiltDeg => "peak_tilt_deg",
            Self::PeakTorque => "peak_torque",
            Self::FinalPositionError => "final_position_error",
            Self::TrackingErrorRms => "tracking_error_rms",
            Self::TrackingErrorPeak => "tracking_error_peak",
            Self::TEnd => "t_end",
            Self::Samples => "samples",
        }
    }

    /// The quantity named `name`, or an error listing them.
    pub fn parse(name: &str) -> Result<Self, String> {
        QUANTITIES.into_iter().find(|q| q.name() == name).ok_or_else(|| {
            let names: Vec<&str> = QUANTITIES.iter().map(|q| q.name()).collect();
            let guess = ballbot_robot::input::did_you_mean(name, names.iter().copied())
                .map_or_else(String::new, |g| format!("did you mean `{g}`? "));
            format!("`{name}` is no recorded quantity: {guess}expected one of {}", names.join(", "))
        })
    }

    /// True for the outcome, a text column.
    pub fn is_text(self) -> bool {
        self == Self::Outcome
    }

    /// Its value in `summary`.
    pub fn of(self, summary: &RunSummary) -> Value {
        let n = Value::Number;
        match self {
            Self::Outcome => Value::Text(summary.outcome.name().to_owned()),
            Self::FallTime => n(match summary.outcome {
                RunOutcome::Fell { t, .. } => Some(t),
                _ => None,
            }),
            Self::SettlingTime => n(summary.settling_time),
            Self::PeakTilt => n(summary.peak_tilt_deg.map(f64::to_radians)),
            Self::PeakTiltDeg => n(summary.peak_tilt_deg),
            Self::PeakTorque => n(Some(summary.peak_torque)),
            Self::FinalPositionError => n(summary.final_position_error),
            Self::TrackingErrorRms => n(summary.tracking_error_rms),
            Self::TrackingErrorPeak => n(summary.tracking_error_peak),
            Self::TEnd => n(Some(summary.t_end)),
            Self::Samples => n(Some(summary.samples as f64)),
        }
    }

    /// Its value for a case that could not run.
    pub fn invalid(self) -> Value {
        match self {
            Self::Outcome => Value::Text(INVALID.to_owned()),
            _ => Value::Number(None),
        }
    }
}

/// The outcome of a case whose values make no runnable scenario.
pub const INVALID: &str = "invalid";
