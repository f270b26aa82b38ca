//! The simulation threads: one per worker, at a lower scheduling priority (nice 10 on
//! Linux) so that HTTP requests stay responsive while every core simulates; when the API
//! is idle the simulations still get all of the CPU.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};

use tokio::sync::oneshot;

use crate::model::watch::Watch;

type Job = Box<dyn FnOnce() + Send>;

/// How much lower than the server's the simulation threads' priority is.
const NICE: i32 = 10;
/// The priority of the long-work threads (sweeps, mode plans): lower still, so that a run
/// sharing a core with a sweep gets most of it.
pub const HEAVY_NICE: i32 = 15;

pub struct SimPool {
    tx: Mutex<mpsc::Sender<Job>>,
}

/// How a budgeted job ended.
#[derive(Debug)]
pub enum Budgeted<T> {
    Done(T),
    /// It ran past its time budget and was stopped.
    OverBudget,
}

/// Cancels a watch when dropped: a request handler holds one while its job runs, so a
/// client that disconnects (axum drops the handler's future) stops the job.
struct CancelOnDrop(Arc<Watch>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// The job panicked (the message is logged where it happened).
#[derive(Debug, thiserror::Error)]
#[error("the simulation panicked")]
pub struct Panicked;

impl SimPool {
    pub fn new(threads: usize) -> SimPool {
        SimPool::with_nice("sim", threads, NICE)
    }

    /// A pool of `threads` threads named `omnisim-{name}-k` at priority `nice`.
    pub fn with_nice(name: &str, threads: usize, nice: i32) -> SimPool {
        let (tx, rx) = mpsc::channel::<Job>();
        let rx = Arc::new(Mutex::new(rx));
        for k in 0..threads.max(1) {
            let rx = rx.clone();
            std::thread::Builder::new()
                .name(format!("omnisim-{name}-{k}"))
                .spawn(move || {
                    lower_priority(nice);
                    loop {
                        let job = match rx.lock() {
                            Ok(rx) => rx.recv(),
                            Err(_) => return,
                        };
                        match job {
                            Ok(job) => job(),
                            Err(_) => return, // the pool was dropped
                        }
                    }
                })
                .expect("a simulation thread starts");
        }
        SimPool { tx: Mutex::new(tx) }
    }

    /// Runs `f` on a thread of the pool with a [`Watch`] that is cancelled when `budget`
    /// has passed or when the returned future is dropped (the client disconnected); `f`
    /// checks it between its pieces of work and returns early once it is cancelled.
    pub async fn run_budgeted<T: Send + 'static>(
        &self,
        budget: std::time::Duration,
        f: impl FnOnce(&Watch) -> T + Send + 'static,
    ) -> Result<Budgeted<T>, Panicked> {
        let watch = Arc::new(Watch::default());
        let _cancel_on_drop = CancelOnDrop(watch.clone());
        self.run_budgeted_on(budget, watch, f).await
    }

    /// [`SimPool::run_budgeted`] with a watch the caller keeps (to cancel the job from
    /// elsewhere, or read its progress); `OverBudget` when the budget cancelled it.
    pub async fn run_budgeted_on<T: Send + 'static>(
        &self,
        budget: std::time::Duration,
        watch: Arc<Watch>,
        f: impl FnOnce(&Watch) -> T + Send + 'static,
    ) -> Result<Budgeted<T>, Panicked> {
        let over = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let timer = {
            let (watch, over) = (watch.clone(), over.clone());
            tokio::spawn(async move {
                tokio::time::sleep(budget).await;
                over.store(true, std::sync::atomic::Ordering::SeqCst);
                watch.cancel();
            })
        };
        let job_watch = watch.clone();
        let out = self.run(move || f(&job_watch)).await;
        timer.abort();
        let out = out?;
        Ok(if over.load(std::sync::atomic::Ordering::SeqCst) {
            Budgeted::OverBudget
        } else {
            Budgeted::Done(out)
        })
    }

    /// Runs `f` on a simulation thread.
    pub async fn run<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, Panicked> {
        let (reply, answer) = oneshot::channel();
        let job: Job = Box::new(move || {
            let _ = reply.send(catch_unwind(AssertUnwindSafe(f)));
        });
        self.tx
            .lock()
            .map_err(|_| Panicked)?
            .send(job)
            .map_err(|_| Panicked)?;
        match answer.await {
            Ok(Ok(value)) => Ok(value),
            _ => Err(Panicked),
        }
    }
}

#[cfg(target_os = "linux")]
fn lower_priority(nice: i32) {
    // On Linux a thread id names the thread alone; best effort.
    let tid = rustix::thread::gettid();
    if let Err(e) = rustix::process::setpriority_process(Some(tid), nice) {
        tracing::debug!(error = %e, "could not lower the simulation thread's priority");
    }
}

#[cfg(not(target_os = "linux"))]
fn lower_priority(_nice: i32) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_job_runs_and_a_panicking_job_is_an_error_not_a_dead_pool() {
        let pool = SimPool::new(1);
        assert_eq!(pool.run(|| 2 + 2).await.unwrap(), 4);
        assert!(pool.run(|| panic!("boom")).await.is_err());
        assert_eq!(pool.run(|| 5).await.unwrap(), 5);
    }

    /// A job that checks its watch stops once its budget is spent.
    #[tokio::test]
    async fn a_job_past_its_budget_is_stopped() {
        let pool = SimPool::new(1);
        let spin = |watch: &Watch| {
            let start = std::time::Instant::now();
            while !watch.is_cancelled() {
                if start.elapsed() > std::time::Duration::from_secs(30) {
                    return false;
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            true
        };
        let out = pool
            .run_budgeted(std::time::Duration::from_millis(50), spin)
            .await
            .unwrap();
        assert!(matches!(out, Budgeted::OverBudget), "{out:?}");
        let quick = pool
            .run_budgeted(std::time::Duration::from_secs(30), |_| 7)
            .await
            .unwrap();
        assert!(matches!(quick, Budgeted::Done(7)), "{quick:?}");
    }

    /// Dropping the future (a client that went away) cancels the job's watch.
    #[tokio::test]
    async fn a_dropped_request_cancels_its_job() {
        let pool = Arc::new(SimPool::new(1));
        let (seen_tx, seen_rx) = std::sync::mpsc::channel();
        let job = {
            let pool = pool.clone();
            tokio::spawn(async move {
                pool.run_budgeted(std::time::Duration::from_secs(60), move |watch| {
                    let start = std::time::Instant::now();
                    while !watch.is_cancelled() && start.elapsed().as_secs() < 30 {
                        std::thread::sleep(std::time::Duration::from_millis(1));
                    }
                    let _ = seen_tx.send(watch.is_cancelled());
                })
                .await
            })
        };
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        job.abort();
        let cancelled = tokio::task::spawn_blocking(move || {
            seen_rx.recv_timeout(std::time::Duration::from_secs(40))
        })
        .await
        .unwrap();
        assert_eq!(cancelled, Ok(true));
    }
}
