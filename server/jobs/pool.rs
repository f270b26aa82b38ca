//! The simulation threads: one per worker, at a lower scheduling priority (nice 10 on
//! Linux) so that HTTP requests stay responsive while every core simulates; when the API
//! is idle the simulations still get all of the CPU.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};

use tokio::sync::oneshot;

type Job = Box<dyn FnOnce() + Send>;

/// How much lower than the server's the simulation threads' priority is.
const NICE: i32 = 10;

pub struct SimPool {
    tx: Mutex<mpsc::Sender<Job>>,
}

/// The job panicked (the message is logged where it happened).
#[derive(Debug, thiserror::Error)]
#[error("the simulation panicked")]
pub struct Panicked;

impl SimPool {
    pub fn new(threads: usize) -> SimPool {
        let (tx, rx) = mpsc::channel::<Job>();
        let rx = Arc::new(Mutex::new(rx));
        for k in 0..threads.max(1) {
            let rx = rx.clone();
            std::thread::Builder::new()
                .name(format!("omnisim-sim-{k}"))
                .spawn(move || {
                    lower_priority();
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
fn lower_priority() {
    // On Linux a thread id names the thread alone; best effort.
    let tid = rustix::thread::gettid();
    if let Err(e) = rustix::process::setpriority_process(Some(tid), NICE) {
        tracing::debug!(error = %e, "could not lower the simulation thread's priority");
    }
}

#[cfg(not(target_os = "linux"))]
fn lower_priority() {
    let _ = NICE;
}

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
}
