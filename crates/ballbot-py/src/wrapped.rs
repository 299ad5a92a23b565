//! The trait of the core models the Python classes wrap: the core's
//! traits, and the same model in [`Lanes`] arithmetic for batch stepping.
//! Batch stepping ([`crate::batch`]) and the Python methods
//! ([`crate::model`]) both take it; it depends on neither.

use ballbot_core::control::Linearize;
use ballbot_core::sim::BodyTilt;
use ballbot_core::Dynamics;

use crate::lanes::Lanes;

/// A core model the Python classes can wrap.
pub trait Model<const N: usize, const M: usize>:
    Dynamics<f64, N, M> + Linearize<f64, N, M> + BodyTilt<f64, N> + Sync
{
    /// The same model in [`Lanes`] arithmetic, which batch stepping uses to
    /// advance `L` robots per evaluation.
    type Lanes<const L: usize>: Dynamics<Lanes<L>, N, M> + Sync;

    /// The model with every parameter copied to all `L` lanes; `None` makes
    /// batch stepping use the `f64` model alone.
    fn lanes<const L: usize>(&self) -> Option<Self::Lanes<L>>;

    /// The state zero torques hold where the origin may not be one (a
    /// ballbot's trim at heading 0); `None` for a model without one.
    fn trim_state(&self) -> Option<[f64; N]> {
        None
    }

    /// The states' names, for messages (empty: unnamed).
    fn state_names(&self) -> &'static [&'static str] {
        &[]
    }
}
