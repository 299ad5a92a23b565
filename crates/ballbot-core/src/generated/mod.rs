//! Equations of motion and parameter tables emitted by `codegen/`; never
//! edited by hand.
//!
//! Each file is flat straight-line code (see its header for how it was
//! made). It is exempt from formatting and lints because it is checked by
//! `scripts/codegen --check` against a fresh derivation instead.

#[rustfmt::skip]
#[allow(non_snake_case, clippy::all, clippy::pedantic)]
pub mod ballbot;

#[rustfmt::skip]
#[allow(non_snake_case, clippy::all, clippy::pedantic)]
pub mod cart;

#[rustfmt::skip]
#[allow(non_snake_case, clippy::all, clippy::pedantic)]
pub mod thesis;

// The parameter tables (from `ballbot_codegen/params.py`), re-exported by
// their models.

#[rustfmt::skip]
#[allow(clippy::all, clippy::pedantic)]
pub mod ballbot_params;

#[rustfmt::skip]
#[allow(clippy::all, clippy::pedantic)]
pub mod cart_params;

#[rustfmt::skip]
#[allow(clippy::all, clippy::pedantic)]
pub mod thesis_params;
