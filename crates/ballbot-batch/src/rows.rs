//! Open-loop batches: many robots' states advanced by RK4 under held
//! torques, on every core (Python's `step_batch`).
//!
//! Each robot is advanced by [`rk4_step`], either alone or as one lane of
//! the model in [`Lanes`] arithmetic, which gives every lane the bits of
//! the lone `f64` step; so the result does not depend on the batch size, on
//! how the rows are split between threads and lanes, or on the instruction
//! set ([`Isa`]) the kernel runs in.

use ballbot_core::integrate::rk4_step;
use ballbot_core::{Dynamics, Real};

#[cfg(target_arch = "x86_64")]
use crate::kernels::x86;
use crate::kernels::Models;
use crate::lanes::{all_finite, Lanes};
use crate::schedule::{in_blocks, threads_for, Stop, Stopped};
use crate::simd::{Isa, Kind};
use crate::vectorised::Vectorised;

/// Blocks of rows a batch is cut into per thread: enough that the threads
/// end within about one block (1/16 of each one's work) of each other
/// however unevenly the machine runs them, few enough that taking one costs
/// nothing next to stepping it.
const BLOCKS_PER_THREAD: usize = 16;

/// How a batch ended.
#[derive(Debug, PartialEq, Eq)]
pub enum Stepped {
    /// Every row took every step; these rows (in order) are no longer finite.
    All {
        /// Indices of the non-finite rows.
        non_finite: Vec<usize>,
    },
    /// [`Stop`] asked to stop: each row has taken a whole number of steps,
    /// from none to all.
    Stopped,
}

/// Advances every row of `states` (`n x N`, row-major) by `steps` RK4 steps
/// of `dt` (s) with the matching row of `torques` (`n x M`) held, in place,
/// with the kernel compiled for `isa`, on every core the work is worth,
/// polling `stop` on this thread between steps. Returns how it ended.
///
/// `torques` must hold `M` numbers per row of `states`.
// The kernels beyond the baseline are unsafe to call: see `kernels::x86`.
#[allow(unsafe_code)]
pub fn rk4_in_place<S, const N: usize, const M: usize>(
    model: &S,
    states: &mut [f64],
    torques: &[f64],
    dt: f64,
    steps: usize,
    isa: Isa,
    stop: &mut dyn Stop,
) -> Stepped
where
    S: Vectorised<N, M>,
{
    let job = Job { states, torques, dt, steps, stop };
    match isa.0 {
        #[cfg(target_arch = "x86_64")]
        Kind::Sse2 => job.run(&Models { scalar: model, lanes: S::lanes_of([model; 2]) }, rk4_rows),
        #[cfg(target_arch = "x86_64")]
        Kind::Avx2 => {
            // SAFETY: an `Isa` of AVX2 exists only where the CPU has it.
            let lanes = S::lanes_of([model; 4]).map(|l| unsafe { x86::Avx2::new(l) });
            // SAFETY: as above.
            job.run(&Models { scalar: model, lanes }, |m, c, s| unsafe { x86::avx2_rows(m, c, s) })
        }
        #[cfg(target_arch = "x86_64")]
        Kind::Avx512f => {
            // SAFETY: an `Isa` of AVX-512F exists only where the CPU has it.
            let lanes = S::lanes_of([model; 8]).map(|l| unsafe { x86::Avx512f::new(l) });
            // SAFETY: as above.
            job.run(&Models { scalar: model, lanes }, |m, c, s| unsafe { x86::avx512f_rows(m, c, s) })
        }
        #[cfg(target_arch = "aarch64")]
        Kind::Neon => job.run(&Models { scalar: model, lanes: S::lanes_of([model; 2]) }, rk4_rows),
        #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
        Kind::Portable => job.run(&Models { scalar: model, lanes: S::lanes_of([model; 4]) }, rk4_rows),
    }
}

/// The arguments of [`rk4_in_place`] but the model.
struct Job<'a> {
    states: &'a mut [f64],
    torques: &'a [f64],
    dt: f64,
    steps: usize,
    stop: &'a mut dyn Stop,
}

/// A block of rows stepped by one thread, from row `first_row` of the batch.
pub(crate) struct Chunk<'a> {
    states: &'a mut [f64],
    torques: &'a [f64],
    dt: f64,
    steps: usize,
    first_row: usize,
}

impl Job<'_> {
    /// Steps the rows in blocks of whole vectors of `L` rows with `kernel`,
    /// on as many threads as the work is worth.
    fn run<S, D, K, const N: usize, const M: usize, const L: usize>(
        self,
        model: &Models<'_, S, D>,
        kernel: K,
    ) -> Stepped
    where
        S: Dynamics<f64, N, M> + Sync,
        D: Dynamics<Lanes<L>, N, M> + Sync,
        K: Fn(&Models<'_, S, D>, Chunk<'_>, &mut dyn FnMut(usize) -> bool) -> Option<Vec<usize>> + Sync,
    {
        let Job { states, torques, dt, steps, stop } = self;
        let rows = states.len() / N;
        let threads = threads_for(rows.saturating_mul(steps));
        let per_block = rows.div_ceil(threads * BLOCKS_PER_THREAD).next_multiple_of(L).max(L);
        let blocks = states
            .chunks_mut(per_block * N)
            .zip(torques.chunks(per_block * M))
            .enumerate()
            .map(|(k, (states, torques))| Chunk { states, torques, dt, steps, first_row: k * per_block });
        match in_blocks(blocks, threads, |chunk, stopped| kernel(model, chunk, stopped), stop) {
            Ok(results) => {
                let mut non_finite: Vec<usize> = results.into_iter().flatten().collect();
                non_finite.sort_unstable();
                Stepped::All { non_finite }
            }
            Err(Stopped) => Stepped::Stopped,
        }
    }
}

/// Steps the rows of one block, `L` at a time if the model has a lanes form
/// (a last vector at least half full filled up with copies of the block's
/// last row, whose results are dropped; a smaller rest one row at a time;
/// a lane a vector step leaves non-finite stepped again alone, see
/// [`redo_alone`]), calling `stopped` with the robot-steps done after each step; returns the
/// indices (offset by `first_row`) of the rows that ended non-finite, or
/// `None` if `stopped` said to stop.
#[inline(always)]
pub(crate) fn rk4_rows<S, D, const N: usize, const M: usize, const L: usize>(
    model: &Models<'_, S, D>,
    chunk: Chunk<'_>,
    stopped: &mut dyn FnMut(usize) -> bool,
) -> Option<Vec<usize>>
where
    S: Dynamics<f64, N, M>,
    D: Dynamics<Lanes<L>, N, M>,
{
    let Chunk { states, torques, dt, steps, first_row } = chunk;
    let all = states.len() / N;
    let in_vectors = match model.lanes {
        None => 0,
        // A rest of under half a vector steps alone: a vector costs about
        // as much as L / 2 robots stepped one at a time.
        Some(_) if 2 * (all % L) < L => all - all % L,
        Some(_) => all,
    };
    let (vector_states, single_states) = states.split_at_mut(in_vectors * N);
    let (vector_torques, single_torques) = torques.split_at(in_vectors * M);
    if let Some(lanes) = &model.lanes {
        for (x_rows, tau_rows) in vector_states.chunks_mut(N * L).zip(vector_torques.chunks(M * L)) {
            let rows = x_rows.len() / N;
            let lane = |values: &[f64], width: usize, j: usize| {
                Lanes(core::array::from_fn(|k| values[k.min(rows - 1) * width + j]))
            };
            let tau: [Lanes<L>; M] = core::array::from_fn(|j| lane(tau_rows, M, j));
            let mut x: [Lanes<L>; N] = core::array::from_fn(|j| lane(x_rows, N, j));
            let h = Lanes::lit(dt);
            let mut interrupted = false;
            for _ in 0..steps {
                let next = rk4_step(lanes, Lanes::lit(0.0), &x, &tau, h);
                x = if all_finite(&next) { next } else { redo_alone(model.scalar, &x, next, &tau, dt) };
                if stopped(rows) {
                    interrupted = true;
                    break;
                }
            }
            for (j, xj) in x.iter().enumerate() {
                for (k, v) in xj.0.iter().take(rows).enumerate() {
                    x_rows[k * N + j] = *v;
                }
            }
            if interrupted {
                return None;
            }
        }
    }
    for (row, tau_row) in single_states.chunks_exact_mut(N).zip(single_torques.chunks_exact(M)) {
        let tau: [f64; M] = core::array::from_fn(|j| tau_row[j]);
        let mut x: [f64; N] = core::array::from_fn(|j| row[j]);
        let mut interrupted = false;
        for _ in 0..steps {
            x = rk4_step(model.scalar, 0.0, &x, &tau, dt);
            if stopped(1) {
                interrupted = true;
                break;
            }
        }
        row.copy_from_slice(&x);
        if interrupted {
            return None;
        }
    }
    let bad = states.chunks_exact(N).enumerate().filter(|(_, row)| !row.iter().all(|v| v.is_finite()));
    Some(bad.map(|(i, _)| first_row + i).collect())
}

/// `next`, the lanes' step from `x`, with each lane that is not finite
/// stepped again alone in `f64`. Such a lane is either one the lanes'
/// `sin_cos` left NaN (an angle beyond its kernel's limit, see [`Lanes`]),
/// which the lone step computes, or one that diverged or started non-finite,
/// which it gives the bits of stepping alone (an infinity where the lanes'
/// NaN from the sine would be).
#[cold]
#[inline(never)]
fn redo_alone<S, const N: usize, const M: usize, const L: usize>(
    scalar: &S,
    x: &[Lanes<L>; N],
    mut next: [Lanes<L>; N],
    tau: &[Lanes<L>; M],
    dt: f64,
) -> [Lanes<L>; N]
where
    S: Dynamics<f64, N, M>,
{
    for k in 0..L {
        if !next.iter().all(|v| v.0[k].is_finite()) {
            let before: [f64; N] = core::array::from_fn(|j| x[j].0[k]);
            let u: [f64; M] = core::array::from_fn(|j| tau[j].0[k]);
            let alone = rk4_step(scalar, 0.0, &before, &u, dt);
            for (v, a) in next.iter_mut().zip(alone) {
                v.0[k] = a;
            }
        }
    }
    next
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::Never;
    use ballbot_core::{Ballbot, BallbotParams, BallbotState};

    /// Stops once `work` robot-steps are done on the calling thread.
    struct After {
        work: usize,
    }

    impl Stop for After {
        fn poll(&mut self, work: usize) -> bool {
            self.work = self.work.saturating_sub(work);
            self.work == 0
        }
        fn check_now(&mut self) -> bool {
            self.work == 0
        }
    }

    /// Every batch size and thread split gives the bits of stepping alone,
    /// in every instruction set of this CPU.
    #[test]
    fn batch_equals_single_for_any_split() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        for (isa, rows) in
            Isa::detected().into_iter().flat_map(|i| [1, 2, 7, 9, 300, 1001, 3001].map(|r| (i, r)))
        {
            let x0: Vec<[f64; 10]> = (0..rows)
                .map(|i| {
                    let mut s =
                        BallbotState::tilted(0.01 * (i % 13) as f64, -0.003 * (i % 7) as f64).to_array();
                    s[9] = 0.1 * (i % 3) as f64;
                    s
                })
                .collect();
            let tau: Vec<[f64; 4]> = (0..rows).map(|i| [0.01 * (i % 5) as f64, -0.02, 0.0, 0.03]).collect();
            let mut flat: Vec<f64> = x0.iter().flatten().copied().collect();
            let flat_tau: Vec<f64> = tau.iter().flatten().copied().collect();
            let end = rk4_in_place::<_, 10, 4>(&model, &mut flat, &flat_tau, 1e-3, 3, isa, &mut Never);
            assert_eq!(end, Stepped::All { non_finite: vec![] });
            for (i, (x, u)) in x0.iter().zip(&tau).enumerate() {
                let mut single = *x;
                for _ in 0..3 {
                    single = rk4_step(&model, 0.0, &single, u, 1e-3);
                }
                let got = &flat[i * 10..(i + 1) * 10];
                assert!(
                    got.iter().zip(&single).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "row {i} of {rows} in {}",
                    isa.name()
                );
            }
        }
    }

    /// Headings beyond the lanes' sine kernel, or crossing its limit within
    /// a step (where the lanes leave NaN), get the bits of stepping alone,
    /// in every instruction set of this CPU; next to rows the kernel takes.
    #[test]
    fn angles_beyond_the_sine_kernel_step_as_alone() {
        use ballbot_core::models::ballbot::q;
        use ballbot_core::trig::KERNEL_LIMIT;
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        // (heading (rad), heading rate (rad/s)): the last two cross the limit
        // in the first step's second stage.
        let headings = [
            (0.3, 0.0),
            (-3e6, 0.5),
            (1e300, 0.0),
            (KERNEL_LIMIT - 1e-3, 10.0),
            (-KERNEL_LIMIT + 1e-3, -10.0),
        ];
        let x0: Vec<[f64; 10]> = (0..17)
            .map(|i| {
                let (psi_z, rate) = headings[i % headings.len()];
                let mut s = BallbotState::tilted(0.01 * (i % 3) as f64, -0.02);
                (s.q[q::PSI_Z], s.q_dot[q::PSI_Z]) = (psi_z, rate);
                s.to_array()
            })
            .collect();
        let tau = vec![0.05; x0.len() * 4];
        for isa in Isa::detected() {
            let mut flat: Vec<f64> = x0.iter().flatten().copied().collect();
            let end = rk4_in_place::<_, 10, 4>(&model, &mut flat, &tau, 1e-3, 3, isa, &mut Never);
            assert_eq!(end, Stepped::All { non_finite: vec![] }, "{}", isa.name());
            for (i, x) in x0.iter().enumerate() {
                let mut single = *x;
                for _ in 0..3 {
                    single = rk4_step(&model, 0.0, &single, &[0.05; 4], 1e-3);
                }
                let got = &flat[i * 10..(i + 1) * 10];
                assert!(
                    got.iter().zip(&single).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "row {i} in {}: {got:?} vs {single:?}",
                    isa.name()
                );
            }
        }
    }

    #[test]
    fn empty_batch() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        for isa in Isa::detected() {
            let end = rk4_in_place::<_, 10, 4>(&model, &mut [], &[], 1e-3, 5, isa, &mut Never);
            assert_eq!(end, Stepped::All { non_finite: vec![] });
        }
    }

    #[test]
    fn non_finite_rows_are_reported_in_order() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        // 6001 rows: the last, non-finite, alone in its vector.
        let rows = 6001;
        for isa in Isa::detected() {
            let mut flat = vec![0.0; rows * 10];
            for bad_row in [3, 2999, 6000] {
                flat[bad_row * 10 + 7] = f64::NAN;
            }
            let tau = vec![0.0; rows * 4];
            let end = rk4_in_place::<_, 10, 4>(&model, &mut flat, &tau, 1e-3, 1, isa, &mut Never);
            assert_eq!(end, Stepped::All { non_finite: vec![3, 2999, 6000] }, "{}", isa.name());
        }
    }

    /// A stopped batch leaves every row after a whole number of steps, on
    /// one thread (11 rows: more than one vector of the widest lanes, and a
    /// partial one) and split between threads.
    #[test]
    fn stopping_leaves_whole_steps() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        for (isa, rows) in Isa::detected().into_iter().flat_map(|i| [11, 5000].map(|r| (i, r))) {
            let x0 = BallbotState::tilted(0.02, -0.01).to_array();
            let mut flat: Vec<f64> = (0..rows).flat_map(|_| x0).collect();
            let tau = vec![0.0; rows * 4];
            let steps = 150;
            let end =
                rk4_in_place::<_, 10, 4>(&model, &mut flat, &tau, 1e-3, steps, isa, &mut After { work: 40 });
            assert_eq!(end, Stepped::Stopped);
            let mut after = vec![x0];
            for _ in 0..steps {
                after.push(rk4_step(&model, 0.0, after.last().unwrap(), &[0.0; 4], 1e-3));
            }
            let mut advanced = 0;
            for row in flat.chunks_exact(10) {
                let k = after.iter().position(|s| s.iter().zip(row).all(|(a, b)| a.to_bits() == b.to_bits()));
                let k = k.expect("a row between two whole steps");
                advanced += usize::from(k > 0);
            }
            assert!(advanced > 0 && advanced < rows, "{advanced} of {rows} rows advanced in {}", isa.name());
        }
    }
}
