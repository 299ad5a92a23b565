//! LQR design on a model linearised at a target: the weights a file or the
//! CLI gives, and the gain on all states.

use ballbot_core::control::{
    discretize_zoh, dlqr, expand_gain, linearize_at_equilibrium, lqr, select_inputs, select_states,
    Linearize, NotEquilibrium, RiccatiError,
};
use ballbot_core::display::Num;
use ballbot_core::linalg::Mat;
use ballbot_core::models::ballbot::{q as coord, rate, STATES, STATE_NAMES};
use serde::Deserialize;

/// The thesis's tilt/heading states `(psi, psi_dot)` of the 10-state model.
pub const TILT_HEADING: [usize; 6] =
    [coord::PSI_X, coord::PSI_Y, coord::PSI_Z, rate(coord::PSI_X), rate(coord::PSI_Y), rate(coord::PSI_Z)];

/// The states an LQR regulates.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LqrStates {
    /// All 10 states: holds position and heading.
    Full,
    /// The thesis's 6 tilt/heading states: the ball drifts. Written
    /// `tilt_heading`, as on the command line; `tilt-heading` is taken too.
    #[serde(alias = "tilt-heading")]
    TiltHeading,
}

/// Where an LQR is designed: the model linearised there, the controller
/// regulating to it.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum OperatingPoint {
    /// Upright at rest: the equilibrium of a balanced wheel set.
    Upright,
    /// The robot's rest state ([`ballbot_core::Ballbot::trim`]): upright for
    /// a balanced wheel set, tilted so that body and wheels balance over the
    /// ball for one whose wheels' centroid is off the body axis. The default
    /// where the upright is no equilibrium.
    Trim,
}

/// A weight matrix: its diagonal, or all of it row by row.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Weights {
    /// The diagonal entries.
    Diagonal(Vec<f64>),
    /// Every entry, row by row.
    Full(Vec<Vec<f64>>),
}

/// Why an LQR design failed.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignError {
    /// `Q` is malformed (the message says how).
    Q(String),
    /// `R` is malformed (the message says how).
    R(String),
    /// The Riccati equation has no usable solution.
    Riccati(RiccatiError),
    /// The target is no equilibrium at zero torque (an irregular wheel set).
    NotEquilibrium(NotEquilibrium),
}

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Q(m) | Self::R(m) => f.write_str(m),
            Self::Riccati(e) => write!(f, "LQR design failed: {e}"),
            Self::NotEquilibrium(e) => write!(
                f,
                "LQR design refused: {}; a robot whose wheels' centroid is off the body axis has no \
                 upright equilibrium (the wheels' weight tilts it): design at its trim instead (`at = \"trim\"`, \
                 `ballbot lqr --at trim`)",
                e.named(STATE_NAMES.get(e.component).copied().unwrap_or("a state"))
            ),
        }
    }
}

impl std::error::Error for DesignError {}

fn weights<const N: usize>(w: &Weights, what: &str) -> Result<Mat<f64, N, N>, String> {
    let mut out = [[0.0; N]; N];
    match w {
        Weights::Diagonal(d) if d.len() == N => {
            for (i, v) in d.iter().enumerate() {
                out[i][i] = *v;
            }
        }
        Weights::Full(rows) if rows.len() == N && rows.iter().all(|r| r.len() == N) => {
            for (o, r) in out.iter_mut().zip(rows) {
                o.copy_from_slice(r);
            }
        }
        _ => {
            return Err(format!(
                "{what} has the wrong size: expected {N} diagonal entries or a {N} x {N} matrix"
            ))
        }
    }
    if let Some(v) = out.iter().flatten().find(|v| !v.is_finite()) {
        return Err(format!("{what} contains {}: expected finite numbers", Num(*v)));
    }
    Ok(out)
}

/// The LQR gain `K` (on all 10 states) of `model` with `W` wheels
/// linearised at `target` (an equilibrium: the upright, or a trim), for
/// weights on `states` (`r`: `W` x `W`);
/// discrete-time for the sample period `discrete_period` (s) if given, else
/// continuous-time.
pub fn design_lqr<const W: usize>(
    model: &dyn Linearize<f64, STATES, W>,
    states: LqrStates,
    q: &Weights,
    r: &Weights,
    target: &[f64; STATES],
    discrete_period: Option<f64>,
) -> Result<Mat<f64, W, STATES>, DesignError> {
    let rm = weights::<W>(r, "r").map_err(DesignError::R)?;
    let lin = linearize_at_equilibrium(model, target, &[0.0; W]).map_err(DesignError::NotEquilibrium)?;
    let (a, b) = match discrete_period {
        Some(dt) => discretize_zoh(&lin.a, &lin.b, dt),
        None => (lin.a, lin.b),
    };
    const N6: usize = TILT_HEADING.len();
    let solve = |a: &Mat<f64, N6, N6>, b: &Mat<f64, N6, W>, q: &Mat<f64, N6, N6>| match discrete_period {
        Some(_) => dlqr(a, b, q, &rm, None),
        None => lqr(a, b, q, &rm, None),
    };
    match states {
        LqrStates::Full => {
            let qm = weights::<STATES>(q, "q").map_err(DesignError::Q)?;
            match discrete_period {
                Some(_) => dlqr(&a, &b, &qm, &rm, None),
                None => lqr(&a, &b, &qm, &rm, None),
            }
            .map(|s| s.k)
            .map_err(DesignError::Riccati)
        }
        LqrStates::TiltHeading => {
            let q6 = weights::<N6>(q, "q").map_err(DesignError::Q)?;
            let (a6, b6) = (select_states(&a, &TILT_HEADING), select_inputs(&b, &TILT_HEADING));
            let k6 = solve(&a6, &b6, &q6).map_err(DesignError::Riccati)?.k;
            Ok(expand_gain(&k6, &TILT_HEADING))
        }
    }
}
