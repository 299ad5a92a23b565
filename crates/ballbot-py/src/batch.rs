//! Stepping many robots at once on every core.
//!
//! Each robot is advanced by [`rk4_step`], either alone or as one lane of
//! the model in [`Lanes`] arithmetic, which gives every lane the bits of
//! the lone `f64` step; so the result does not depend on the batch size or
//! on how the rows are split between threads and lanes.

use std::sync::OnceLock;
use std::thread;

use ballbot_core::integrate::rk4_step;
use ballbot_core::{Dynamics, Real};

use crate::lanes::{Lanes, LANES};
use crate::model::Model;

/// Robot-steps below which a batch stays on the calling thread: starting a
/// thread and waking another core for it takes 50 to 500 us on a virtual
/// machine, the time of a few hundred to a thousand RK4 steps.
const MIN_WORK_PER_THREAD: usize = 2048;

fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Advances every row of `states` (`n x N`, row-major) by `steps` RK4 steps
/// of `dt` (s) with the matching row of `torques` (`n x M`) held, in place.
/// Returns the rows that are no longer finite, in order, or the error of a
/// worker thread that could not be started (its rows are then not stepped).
///
/// `torques` must hold `M` numbers per row of `states`.
pub fn rk4_in_place<S, const N: usize, const M: usize>(
    model: &S,
    states: &mut [f64],
    torques: &[f64],
    dt: f64,
    steps: usize,
) -> std::io::Result<Vec<usize>>
where
    S: Model<N, M>,
{
    let rows = states.len() / N;
    let threads = (rows.saturating_mul(steps) / MIN_WORK_PER_THREAD).clamp(1, cores());
    let per_thread = rows.div_ceil(threads).next_multiple_of(LANES).max(LANES);
    let lanes = model.lanes();
    let model = &Models { scalar: model, lanes: lanes.as_ref() };
    let mut chunks = states.chunks_mut(per_thread * N).zip(torques.chunks(per_thread * M)).enumerate();
    thread::scope(|scope| {
        // The first chunk runs on this thread, the others on their own.
        let first = chunks.next();
        let handles = chunks
            .map(|(k, (x, tau))| {
                thread::Builder::new()
                    .spawn_scoped(scope, move || rk4_rows(model, x, tau, dt, steps, k * per_thread))
            })
            .collect::<Vec<_>>();
        let mut bad = first.map_or_else(Vec::new, |(_, (x, tau))| rk4_rows(model, x, tau, dt, steps, 0));
        let mut spawn_error = None;
        for handle in handles {
            match handle {
                Ok(h) => bad.extend(h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))),
                Err(e) => spawn_error = Some(e),
            }
        }
        match spawn_error {
            Some(e) => Err(e),
            None => Ok(bad),
        }
    })
}

/// A model in both arithmetics.
struct Models<'a, S, L> {
    scalar: &'a S,
    lanes: Option<&'a L>,
}

/// Steps the rows of one chunk, [`LANES`] at a time where it can; returns
/// the indices (offset by `first_row`) of the rows that ended non-finite.
fn rk4_rows<S, L, const N: usize, const M: usize>(
    model: &Models<'_, S, L>,
    states: &mut [f64],
    torques: &[f64],
    dt: f64,
    steps: usize,
    first_row: usize,
) -> Vec<usize>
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
            for _ in 0..steps {
                x = rk4_step(lanes, Lanes::lit(0.0), &x, &tau, h);
            }
            for (j, xj) in x.iter().enumerate() {
                for (k, v) in xj.0.iter().enumerate() {
                    x_rows[k * N + j] = *v;
                }
            }
            done += LANES;
        }
    }
    let mut bad = Vec::new();
    let rows = states[done * N..].chunks_exact_mut(N).zip(torques[done * M..].chunks_exact(M));
    for (row, tau_row) in rows {
        let tau: [f64; M] = core::array::from_fn(|j| tau_row[j]);
        let mut x: [f64; N] = core::array::from_fn(|j| row[j]);
        for _ in 0..steps {
            x = rk4_step(model.scalar, 0.0, &x, &tau, dt);
        }
        row.copy_from_slice(&x);
    }
    for (i, row) in states.chunks_exact(N).enumerate() {
        if !row.iter().all(|v| v.is_finite()) {
            bad.push(first_row + i);
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;
    use ballbot_core::{Ballbot, BallbotParams, BallbotState};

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
            let bad = rk4_in_place::<_, 10, 4>(&model, &mut flat, &flat_tau, 1e-3, 3).unwrap();
            assert!(bad.is_empty());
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
        assert!(rk4_in_place::<_, 10, 4>(&model, &mut [], &[], 1e-3, 5).unwrap().is_empty());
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
        assert_eq!(rk4_in_place::<_, 10, 4>(&model, &mut flat, &tau, 1e-3, 1).unwrap(), vec![3, 2999, 5999]);
    }
}
