//! Blocks of a batch shared between threads, and the stop request the
//! calling thread polls while they run.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Mutex, OnceLock, PoisonError};
use std::thread;
use std::time::Duration;

/// Robot-steps below which a batch stays on the calling thread: starting a
/// thread and waking another core for it takes 50 to 500 us on a virtual
/// machine, the time of a few hundred to a thousand RK4 steps.
pub const MIN_WORK_PER_THREAD: usize = 2048;

/// How often the calling thread looks at its [`Stop`] while it waits for
/// the other threads (s).
pub const POLL: Duration = Duration::from_millis(5);

/// The cores this process may use.
pub fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Threads worth starting for `work` robot-steps: one per
/// [`MIN_WORK_PER_THREAD`], at least one, at most one per core.
pub fn threads_for(work: usize) -> usize {
    (work / MIN_WORK_PER_THREAD).clamp(1, cores())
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

/// A batch its [`Stop`] stopped before the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stopped;

/// Runs `kernel` on every block of `blocks` on `threads` threads (this
/// one among them), polling `stop` on this thread; the results in no
/// particular order, or [`Stopped`].
///
/// Each thread takes the next block left until none is, so a thread that
/// another job on the machine slows down takes fewer (a fixed share per
/// thread would leave the call waiting for the slowest), and the blocks of
/// a thread the system could not start are taken by the others. `kernel`
/// calls its `stopped` argument with the robot-steps it did since the last
/// call and returns `None` when that said to stop. A panic in a thread is
/// raised again here, once every thread has ended.
pub fn in_blocks<B, R, I, K>(
    blocks: I,
    threads: usize,
    kernel: K,
    stop: &mut dyn Stop,
) -> Result<Vec<R>, Stopped>
where
    I: Iterator<Item = B> + Send,
    B: Send,
    R: Send,
    K: Fn(B, &mut dyn FnMut(usize) -> bool) -> Option<R> + Sync,
{
    let blocks = Mutex::new(blocks);
    // The blocks left; a thread that panics holds no lock (`next` cannot panic).
    let next_block = || blocks.lock().unwrap_or_else(PoisonError::into_inner).next();
    // Every block this thread takes, or `None` once `stopped` said to stop.
    let take_blocks = |stopped: &mut dyn FnMut(usize) -> bool| {
        let mut results = Vec::new();
        while let Some(block) = next_block() {
            results.push(kernel(block, stopped)?);
        }
        Some(results)
    };
    let take_blocks = &take_blocks;
    let cancel = &AtomicBool::new(false);
    let (done, finished) = mpsc::channel();
    thread::scope(|scope| {
        let handles = (1..threads.max(1))
            .map(|_| {
                let done = done.clone();
                thread::Builder::new().spawn_scoped(scope, move || {
                    let mut stopped = |_| cancel.load(Ordering::Relaxed);
                    let _ = done.send(take_blocks(&mut stopped));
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
        let mut results = vec![take_blocks(&mut stopped)];
        let mut running = handles.iter().filter(|handle| handle.is_ok()).count();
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
        if cancel.load(Ordering::Relaxed) {
            return Err(Stopped);
        }
        results
            .into_iter()
            .map(|r| r.ok_or(Stopped))
            .collect::<Result<Vec<_>, _>>()
            .map(|r| r.into_iter().flatten().collect())
    })
}
