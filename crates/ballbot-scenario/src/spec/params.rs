//! Parameter tables: model parameter structs overridden key by key from a
//! file's `[model.params]`.

use ballbot_core::models::ballbot::ParamError;
use ballbot_core::models::cart::CartParams;
use ballbot_core::ThesisParams;

use super::check::Checker;
use super::raw::RawModel;
use crate::error::ScenarioError;

/// Parameter structs that can be overridden key by key from a file.
pub(super) trait ParamTable: Sized {
    const NAMES: &'static [&'static str];
    fn defaults() -> Vec<f64>;
    /// Builds and validates; an error names its field.
    fn build(values: &[f64]) -> Result<Self, ParamError>;
}

/// The thesis's and the cart's parameter structs share one shape: names,
/// defaults, an array round trip and `validate`.
macro_rules! param_table {
    ($($p:ident),*) => {$(
        impl ParamTable for $p<f64> {
            const NAMES: &'static [&'static str] = &$p::<f64>::NAMES;
            fn defaults() -> Vec<f64> {
                Self::default().to_array().to_vec()
            }
            fn build(values: &[f64]) -> Result<Self, ParamError> {
                let p = Self::from_array(&core::array::from_fn(|i| values[i]));
                p.validate().map(|()| p)
            }
        }
    )*};
}

param_table!(ThesisParams, CartParams);

/// `values` (in the order of `names`) with the file's `[model.params]`
/// overrides applied.
pub(super) fn with_overrides(
    c: &Checker<'_>,
    m: &RawModel,
    names: &[&str],
    mut values: Vec<f64>,
) -> Result<Vec<f64>, ScenarioError> {
    for (key, value) in &m.params {
        let Some(i) = names.iter().position(|n| n == key.get_ref()) else {
            return Err(c.error(
                key.span(),
                format!("unknown parameter `{}`: expected one of {}", key.get_ref(), names.join(", ")),
            ));
        };
        values[i] = *value.get_ref();
    }
    Ok(values)
}

/// The span of the file's `[model.params]` value that `e` is about, if it
/// sets one.
pub(super) fn param_span(m: &RawModel, e: &ParamError) -> Option<std::ops::Range<usize>> {
    m.params.iter().find(|(k, _)| k.get_ref() == e.field).map(|(_, v)| v.span())
}

/// A parameter error at the override that caused it, if the file has one.
pub(super) fn param_error(c: &Checker<'_>, m: &RawModel, e: &ParamError) -> ScenarioError {
    ScenarioError::at(&c.src, param_span(m, e), format!("model: {e}"))
}

pub(super) fn overridden<P: ParamTable>(c: &Checker<'_>, m: &RawModel) -> Result<P, ScenarioError> {
    let values = with_overrides(c, m, P::NAMES, P::defaults())?;
    P::build(&values).map_err(|e| param_error(c, m, &e))
}
