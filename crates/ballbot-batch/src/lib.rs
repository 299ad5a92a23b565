//! Many ballbots at once, on every core, each in SIMD lanes with the bits
//! of simulating it alone.
//!
//! - [`rows`]: open-loop batches, every row's state advanced by RK4 under
//!   its own held torque (Python's `step_batch`);
//! - [`closed`]: closed-loop batches, every lane a whole run with its own
//!   robot, initial state, controller and disturbances, period by period
//!   (scenario plans run together, sweeps);
//! - [`lanes`]: the scalar that carries `L` robots through the core's
//!   generic models, and [`vectorised`]: which models have that form, with
//!   each lane's own parameters;
//! - [`simd`]: the instruction sets the kernels are compiled for, chosen at
//!   run time; [`schedule`]: the blocks of work shared between threads and
//!   the stop request polled between them.
//!
//! Nothing here depends on how the results are used: the Python binding,
//! the scenario runner and the command line all call in.

pub mod closed;
mod kernels;
pub mod lanes;
pub mod rows;
pub mod schedule;
pub mod simd;
pub mod vectorised;

pub use closed::{run_closed, Lane, Period};
pub use lanes::Lanes;
pub use rows::{rk4_in_place, Stepped};
pub use schedule::{Never, Stop, Stopped};
pub use simd::Isa;
pub use vectorised::Vectorised;
