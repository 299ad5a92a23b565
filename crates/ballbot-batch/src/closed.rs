//! Closed-loop batches: many whole runs at once, each lane with its own
//! robot, initial state, controller and disturbances.
//!
//! A batch advances its runs a control period at a time, a vector of `L`
//! of them (the [`Isa`]'s width) per block. At each period every run
//! samples its own controller and checks its own end (in `f64`, as alone);
//! the periods that are plain RK4 with the same step are then integrated
//! together in [`Lanes`], each lane with its own robot's parameters, by the
//! core's [`rk4_period`], which every closed loop integrated by RK4 takes.
//!
//! [`rk4_period`]: ballbot_core::sim::rk4_period
//! Since a lane computes exactly as its robot alone does, every run ends
//! with the bits of running it alone, whatever the batch, its order, the
//! thread count or the instruction set. A period a lane cannot share (a
//! push on the body, an adaptive integrator, a lane whose vector result is
//! not finite) the run integrates alone.

use ballbot_core::Dynamics;

use crate::kernels::lanes_period;
#[cfg(target_arch = "x86_64")]
use crate::kernels::x86;
use crate::lanes::Lanes;
use crate::schedule::{in_blocks, threads_for, Stop, Stopped};
use crate::simd::{Isa, Kind};
use crate::vectorised::Vectorised;

/// What a run does over its next control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Period<const M: usize> {
    /// `substeps` RK4 steps of `h` (s) from the sample at `t` (s) with
    /// `applied` held (`ballbot_core::sim::rk4_period`): a period the batch may integrate
    /// with other runs'.
    Rk4 {
        /// The sample's time (s).
        t: f64,
        /// The RK4 step (s).
        h: f64,
        /// RK4 steps in the period.
        substeps: usize,
        /// The input held over the period.
        applied: [f64; M],
    },
    /// A period the run integrates itself ([`Lane::end`] with `None`).
    Alone,
    /// The run has ended.
    Ended,
}

/// One run of a batch in progress, advanced a control period at a time:
/// [`Lane::begin`], then [`Lane::end`].
pub trait Lane<const N: usize, const M: usize> {
    /// Samples the controller and starts the next period.
    fn begin(&mut self) -> Period<M>;
    /// The state the period begun starts from.
    fn state(&self) -> [f64; N];
    /// Ends the period begun: `Some(x)` is its end state, integrated by the
    /// batch as `ballbot_core::sim::rk4_period` gives it from [`Lane::state`]; with `None`
    /// the run integrates the period itself.
    fn end(&mut self, integrated: Option<[f64; N]>);
}

/// One case of a batch: what starts a run, and what is left of it.
pub trait Case<const N: usize, const M: usize>: Sync {
    /// The robot.
    type Plant: Vectorised<N, M>;
    /// The run in progress.
    type Run<'a>: Lane<N, M>
    where
        Self: 'a;
    /// What the batch returns for the case.
    type Result: Send;

    /// The robot (a lane of the vector computes as this model alone).
    fn plant(&self) -> &Self::Plant;
    /// Robot-steps the run takes at most (to share the batch between
    /// threads).
    fn work(&self) -> usize;
    /// The run at its start, or the case's result if it cannot start.
    fn start(&self) -> Result<Self::Run<'_>, Self::Result>;
    /// The result of a run that has ended ([`Period::Ended`]).
    fn finish(run: Self::Run<'_>) -> Self::Result;
}

/// Runs every case of `cases` to its end, a vector of runs at a time in
/// `isa`'s lanes, on every core the work is worth, polling `stop` on this
/// thread between periods; the results in the order of `cases`, or
/// [`Stopped`].
// The kernels beyond the baseline are unsafe to call: see `kernels::x86`.
#[allow(unsafe_code)]
pub fn run_closed<C, const N: usize, const M: usize>(
    cases: &[C],
    isa: Isa,
    stop: &mut dyn Stop,
) -> Result<Vec<C::Result>, Stopped>
where
    C: Case<N, M>,
{
    match isa.0 {
        #[cfg(target_arch = "x86_64")]
        Kind::Sse2 => in_vectors::<C, _, N, M, 2>(cases, |l| l, lanes_period, stop),
        #[cfg(target_arch = "x86_64")]
        Kind::Avx2 => in_vectors::<C, _, N, M, 4>(
            cases,
            // SAFETY: an `Isa` of AVX2 exists only where the CPU has it.
            |l| unsafe { x86::Avx2::new(l) },
            // SAFETY: as above.
            |m, t, x, u, h, s| unsafe { x86::avx2_period(m, t, x, u, h, s) },
            stop,
        ),
        #[cfg(target_arch = "x86_64")]
        Kind::Avx512f => in_vectors::<C, _, N, M, 8>(
            cases,
            // SAFETY: an `Isa` of AVX-512F exists only where the CPU has it.
            |l| unsafe { x86::Avx512f::new(l) },
            // SAFETY: as above.
            |m, t, x, u, h, s| unsafe { x86::avx512f_period(m, t, x, u, h, s) },
            stop,
        ),
        #[cfg(target_arch = "aarch64")]
        Kind::Neon => in_vectors::<C, _, N, M, 2>(cases, |l| l, lanes_period, stop),
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        Kind::Portable => in_vectors::<C, _, N, M, 4>(cases, |l| l, lanes_period, stop),
    }
}

/// A control period of a vector of runs ([`lanes_period`] compiled for an
/// instruction set): the model, the sample's time (s), the states, the
/// inputs, the RK4 step (s) and the steps.
trait PeriodKernel<D, const N: usize, const M: usize, const L: usize>:
    Fn(&D, f64, &[Lanes<L>; N], &[Lanes<L>; M], f64, usize) -> Option<[Lanes<L>; N]> + Sync
{
}

impl<F, D, const N: usize, const M: usize, const L: usize> PeriodKernel<D, N, M, L> for F where
    F: Fn(&D, f64, &[Lanes<L>; N], &[Lanes<L>; M], f64, usize) -> Option<[Lanes<L>; N]> + Sync
{
}

/// The lanes model of `C`'s plant.
type LanesOf<C, const N: usize, const M: usize, const L: usize> =
    <<C as Case<N, M>>::Plant as Vectorised<N, M>>::Lanes<L>;

/// [`run_closed`] in vectors of `L` runs, whose lanes model `wrap` compiles
/// for the instruction set.
fn in_vectors<C, D, const N: usize, const M: usize, const L: usize>(
    cases: &[C],
    wrap: impl Fn(LanesOf<C, N, M, L>) -> D + Sync,
    period: impl PeriodKernel<D, N, M, L>,
    stop: &mut dyn Stop,
) -> Result<Vec<C::Result>, Stopped>
where
    C: Case<N, M>,
    D: Dynamics<Lanes<L>, N, M>,
{
    let work = cases.iter().fold(0usize, |sum, case| sum.saturating_add(case.work()));
    let blocks = cases.chunks(L).enumerate();
    let kernel = |(k, block): (usize, &[C]), stopped: &mut dyn FnMut(usize) -> bool| {
        let model = C::Plant::lanes_of(core::array::from_fn(|i| block[i.min(block.len() - 1)].plant()));
        run_block(block, model.map(&wrap).as_ref(), &period, stopped).map(|results| (k, results))
    };
    let mut done = in_blocks(blocks, threads_for(work), kernel, stop)?;
    done.sort_unstable_by_key(|(k, _)| *k);
    Ok(done.into_iter().flat_map(|(_, results)| results).collect())
}

/// Runs the cases of `block` (at most `L`) to their ends side by side, in
/// `model`'s lanes where it has them; `None` if `stopped` said to stop.
fn run_block<C, D, const N: usize, const M: usize, const L: usize>(
    block: &[C],
    model: Option<&D>,
    period: &impl PeriodKernel<D, N, M, L>,
    stopped: &mut dyn FnMut(usize) -> bool,
) -> Option<Vec<C::Result>>
where
    C: Case<N, M>,
    D: Dynamics<Lanes<L>, N, M>,
{
    let mut results: Vec<Option<C::Result>> = block.iter().map(|_| None).collect();
    let mut runs: Vec<Option<C::Run<'_>>> = Vec::with_capacity(block.len());
    for (case, result) in block.iter().zip(&mut results) {
        match case.start() {
            Ok(run) => runs.push(Some(run)),
            Err(ended) => {
                *result = Some(ended);
                runs.push(None);
            }
        }
    }
    let mut periods = vec![Period::Ended; block.len()];
    while runs.iter().any(Option::is_some) {
        for ((run, period), result) in runs.iter_mut().zip(&mut periods).zip(&mut results) {
            *period = run.as_mut().map_or(Period::Ended, Lane::begin);
            if *period == Period::Ended {
                if let Some(ended) = run.take() {
                    *result = Some(C::finish(ended));
                }
            }
        }
        // The vector takes the periods of the first one's step and time.
        let shared = periods.iter().find_map(|p| match *p {
            Period::Rk4 { t, h, substeps, .. } => Some((t, h, substeps)),
            _ => None,
        });
        let mut work = 0usize;
        if let (Some(model), Some((t, h, substeps))) = (model, shared) {
            let takes = |p: &Period<M>| match *p {
                Period::Rk4 { t: t_p, h: h_p, substeps: s_p, .. } => {
                    t_p.to_bits() == t.to_bits() && h_p.to_bits() == h.to_bits() && s_p == substeps
                }
                _ => false,
            };
            let members: [bool; L] = core::array::from_fn(|k| periods.get(k).is_some_and(takes));
            // A vector costs about as much as L / 2 runs' periods alone.
            if 2 * members.iter().filter(|m| **m).count() >= L {
                let x = in_lanes(|k| match runs.get(k) {
                    Some(Some(run)) if members[k] => run.state(),
                    _ => [0.0; N],
                });
                let u = in_lanes(|k| match periods.get(k) {
                    Some(Period::Rk4 { applied, .. }) if members[k] => *applied,
                    _ => [0.0; M],
                });
                let end = period(model, t, &x, &u, h, substeps);
                for (k, run) in runs.iter_mut().enumerate().filter(|(k, _)| members[*k]) {
                    let x_k = end.map(|x| x.map(|v| v.0[k])).filter(|x| x.iter().all(|v| v.is_finite()));
                    if let Some(run) = run {
                        run.end(x_k);
                    }
                    periods[k] = Period::Ended;
                    work = work.saturating_add(substeps);
                }
            }
        }
        for (run, period) in runs.iter_mut().zip(&periods) {
            if let (Some(run), Period::Rk4 { .. } | Period::Alone) = (run, period) {
                run.end(None);
                work = work.saturating_add(match period {
                    Period::Rk4 { substeps, .. } => *substeps,
                    _ => 1,
                });
            }
        }
        if stopped(work) {
            return None;
        }
    }
    Some(results.into_iter().flatten().collect())
}

/// `L` lanes of `N` numbers, lane `k` holding `lane(k)`.
#[inline(always)]
fn in_lanes<const N: usize, const L: usize>(lane: impl Fn(usize) -> [f64; N]) -> [Lanes<L>; N] {
    let lanes: [[f64; N]; L] = core::array::from_fn(lane);
    core::array::from_fn(|j| Lanes(core::array::from_fn(|k| lanes[k][j])))
}
