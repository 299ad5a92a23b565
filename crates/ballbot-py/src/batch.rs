//! Stepping many robots at once on every core.
//!
//! Each robot is advanced by [`rk4_step`], either alone or as one lane of
//! the model in [`Lanes`] arithmetic, which gives every lane the bits of
//! the lone `f64` step; so the result does not depend on the batch size or
//! on how the rows are split between threads and lanes.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::OnceLock;
use std::thread;

use ballbot_core::integrate::rk4_step;
use ballbot_core::{Dynamics, Real};

use crate::lanes::{Lanes, LANES};
use crate::signals::POLL;
use crate::wrapped::Model;

/// Robot-steps below which a batch stays on the calling thread: starting a
/// thread and waking another core for it takes 50 to 500 us on a virtual
/// machine, the time of a few hundred to a thousand RK4 steps.
const MIN_WORK_PER_THREAD: usize = 2048;

fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| thread::available_parallelism().map_or(1, |n| n.get()))
}

/// A request to stop, polled by the calling thread of a long batch.
pub trait Stop {
    /// Called after `work` more robot-steps; true to stop.
    fn poll(&mut self, work: usize) -> bool;
    /// Called every [`POLL`] while waiting for other threads; true to stop.
    fn check_now(&mut self) -> bool;
}

/// A batch that is never asked to stop.
pub struct Never;

impl Stop for Never {
    fn poll(&mut self, _work: usize) -> bool {
        false
    }

    fn check_now(&mut self) -> bool {
        false
    }
}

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
/// polling `stop` on this thread between steps. Returns how it ended, or
/// the error of a worker thread that could not be started (its rows are
/// then not stepped).
///
/// `torques` must hold `M` numbers per row of `states`.
pub fn rk4_in_place<S, const N: usize, const M: usize>(
    model: &S,
    states: &mut [f64],
    torques: &[f64],
    dt: f64,
    steps: usize,
    stop: &mut dyn Stop,
) -> std::io::Result<Stepped>
where
    S: Model<N, M>,
{
    let rows = states.len() / N;
    let threads = (rows.saturating_mul(steps) / MIN_WORK_PER_THREAD).clamp(1, cores());
    let per_thread = rows.div_ceil(threads).next_multiple_of(LANES).max(LANES);
    let lanes = model.lanes();
    let model = &Models { scalar: model, lanes: lanes.as_ref() };
    let cancel = &AtomicBool::new(false);
    let mut chunks = states.chunks_mut(per_thread * N).zip(torques.chunks(per_thread * M)).enumerate();
    let (done, finished) = mpsc::channel();
    thread::scope(|scope| {
        // The first chunk runs on this thread, the others on their own.
        let first = chunks.next();
        let handles = chunks
            .map(|(k, (x, tau))| {
                let done = done.clone();
                thread::Builder::new().spawn_scoped(scope, move || {
                    let mut stopped = |_| cancel.load(Ordering::Relaxed);
                    let _ = done.send(rk4_rows(model, x, tau, dt, steps, k * per_thread, &mut stopped));
                })
            })
            .collect::<Vec<_>>();
        drop(done);
        let mut stopped = |work| {
            if cancel.load(Ordering::Relaxed) {
                return true;
            }
            let stop_now = stop.poll(work);
            if stop_now {
                cancel.store(true, Ordering::Relaxed);
            }
            stop_now
        };
        let mut results =
            vec![first.and_then(|(_, (x, tau))| rk4_rows(model, x, tau, dt, steps, 0, &mut stopped))];
        let mut spawn_error = None;
        let mut running = 0;
        for handle in &handles {
            match handle {
                Ok(_) => running += 1,
                Err(e) => spawn_error = Some(std::io::Error::new(e.kind(), e.to_string())),
            }
        }
        while running > 0 {
            match finished.recv_timeout(POLL) {
                Ok(result) => {
                    results.push(result);
                    running -= 1;
                }
                Err(RecvTimeoutError::Timeout) => {
                    if stop.check_now() {
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
                // A worker ended without a result: it panicked; joining re-raises that.
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        for handle in handles.into_iter().flatten() {
            if let Err(panic) = handle.join() {
                std::panic::resume_unwind(panic);
            }
        }
        if let Some(e) = spawn_error {
            return Err(e);
        }
        if cancel.load(Ordering::Relaxed) {
            return Ok(Stepped::Stopped);
        }
        let mut non_finite: Vec<usize> = results.into_iter().flatten().flatten().collect();
        non_finite.sort_unstable();
        Ok(Stepped::All { non_finite })
    })
}

/// A model in both arithmetics.
struct Models<'a, S, L> {
    scalar: &'a S,
    lanes: Option<&'a L>,
}

/// Steps the rows of one chunk, [`LANES`] at a time where it can, calling
/// `stopped` with the robot-steps done after each step; returns the indices
/// (offset by `first_row`) of the rows that ended non-finite, or `None` if
/// `stopped` said to stop.
fn rk4_rows<S, L, const N: usize, const M: usize>(
    model: &Models<'_, S, L>,
    states: &mut [f64],
    torques: &[f64],
    dt: f64,
    steps: usize,
    first_row: usize,
    stopped: &mut dyn FnMut(usize) -> bool,
) -> Option<Vec<usize>>
where
    S: Dynamics<f64, N, M>,
    L: Dynamics<Lanes, N, M>,
{
    let mut done = 0;
    if let Some(lanes) = model.lanes {
        let groups = states.chunks_exact_mut(N * LANES).zip(torques.chunks_exact(M * LANES));
        for (x_rows, tau_rows) in groups {
            let lane =
                |rows: &[f64], width: usize, j: usize| Lanes(core::array::from_fn(|k| rows[k * width + j]));
            let tau: [Lanes; M] = core::array::from_fn(|j| lane(tau_rows, M, j));
            let mut x: [Lanes; N] = core::array::from_fn(|j| lane(x_rows, N, j));
            let h = Lanes::lit(dt);
            let mut interrupted = false;
            for _ in 0..steps {
                x = rk4_step(lanes, Lanes::lit(0.0), &x, &tau, h);
                if stopped(LANES) {
                    interrupted = true;
                    break;
                }
            }
            for (j, xj) in x.iter().enumerate() {
                for (k, v) in xj.0.iter().enumerate() {
                    x_rows[k * N + j] = *v;
                }
            }
            if interrupted {
                return None;
            }
            done += LANES;
        }
    }
    let rows = states[done * N..].chunks_exact_mut(N).zip(torques[done * M..].chunks_exact(M));
    for (row, tau_row) in rows {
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

#[cfg(test)]
mod tests {
    use super::*;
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

    /// Every batch size and thread split gives the bits of stepping alone.
    #[test]
    fn batch_equals_single_for_any_split() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        for rows in [1, 2, 7, 300, 1001, 3001] {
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
            let end = rk4_in_place::<_, 10, 4>(&model, &mut flat, &flat_tau, 1e-3, 3, &mut Never).unwrap();
            assert_eq!(end, Stepped::All { non_finite: vec![] });
            for (i, (x, u)) in x0.iter().zip(&tau).enumerate() {
                let mut single = *x;
                for _ in 0..3 {
                    single = rk4_step(&model, 0.0, &single, u, 1e-3);
                }
                let got = &flat[i * 10..(i + 1) * 10];
                assert!(
                    got.iter().zip(&single).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "row {i} of {rows}"
                );
            }
        }
    }

    #[test]
    fn empty_batch() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        let end = rk4_in_place::<_, 10, 4>(&model, &mut [], &[], 1e-3, 5, &mut Never).unwrap();
        assert_eq!(end, Stepped::All { non_finite: vec![] });
    }

    #[test]
    fn non_finite_rows_are_reported_in_order() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        let rows = 6000;
        let mut flat = vec![0.0; rows * 10];
        for bad_row in [3, 2999, 5999] {
            flat[bad_row * 10 + 7] = f64::NAN;
        }
        let tau = vec![0.0; rows * 4];
        let end = rk4_in_place::<_, 10, 4>(&model, &mut flat, &tau, 1e-3, 1, &mut Never).unwrap();
        assert_eq!(end, Stepped::All { non_finite: vec![3, 2999, 5999] });
    }

    /// A stopped batch leaves every row after a whole number of steps, on
    /// one thread and split between threads.
    #[test]
    fn stopping_leaves_whole_steps() {
        let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
        for rows in [3, 5000] {
            let x0 = BallbotState::tilted(0.02, -0.01).to_array();
            let mut flat: Vec<f64> = (0..rows).flat_map(|_| x0).collect();
            let tau = vec![0.0; rows * 4];
            let steps = 1000;
            let end = rk4_in_place::<_, 10, 4>(&model, &mut flat, &tau, 1e-3, steps, &mut After { work: 40 })
                .unwrap();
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
            assert!(advanced > 0 && advanced < rows, "{advanced} of {rows} rows advanced");
        }
    }
}
