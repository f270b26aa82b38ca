//! The calibrations a process is fitting (issue 14): each one's stop switch and progress,
//! shared by the route that starts a fit, the task that runs it and the SSE stream that
//! follows it. The fits themselves are stored in the `calibrations` table.

use std::collections::HashMap;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use tokio::sync::watch;

use crate::analysis::calibration::Progress;

/// A fit of this process: its stop switch and its progress.
pub struct Job {
    pub cancel: AtomicBool,
    pub progress: watch::Sender<Snapshot>,
}

impl Job {
    /// A fit not started yet: no progress, not cancelled.
    pub fn new() -> Job {
        Job {
            cancel: AtomicBool::new(false),
            progress: watch::channel(Snapshot {
                progress: None,
                finished: false,
            })
            .0,
        }
    }
}

impl Default for Job {
    fn default() -> Job {
        Job::new()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    pub progress: Option<Progress>,
    pub finished: bool,
}

/// The fits this process is running or about to run, by id: owned by `AppState`, so
/// every server (and every test server in one process) has its own.
#[derive(Default)]
pub struct CalibrationJobs(Mutex<HashMap<String, Arc<Job>>>);

impl CalibrationJobs {
    pub fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Job>>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn get(&self, id: &str) -> Option<Arc<Job>> {
        self.lock().get(id).cloned()
    }
}
