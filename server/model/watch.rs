//! How a caller follows and stops a long simulation. Not physics: the dynamic model
//! (MODEL.md 5) integrates sample by sample, so it reports the fraction of the output grid
//! done and stops at the next sample once cancelled. Plain atomics, so the core stays free
//! of any runtime, web or database type; a thread reads what another writes.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

/// Progress in millionths, and whether the caller wants the run stopped.
#[derive(Debug, Default)]
pub struct Watch {
    done_ppm: AtomicU32,
    cancelled: AtomicBool,
}

impl Watch {
    /// The fraction of the run done so far, 0..1.
    pub fn progress(&self) -> f64 {
        f64::from(self.done_ppm.load(Ordering::Relaxed)) / 1e6
    }

    /// Called by the model: `fraction` of the run is done.
    pub fn report(&self, fraction: f64) {
        let ppm = (fraction.clamp(0.0, 1.0) * 1e6) as u32;
        self.done_ppm.store(ppm, Ordering::Relaxed);
    }

    /// Asks the model to stop at its next sample.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_is_clamped_and_cancel_is_seen_from_another_thread() {
        let watch = std::sync::Arc::new(Watch::default());
        assert_eq!(watch.progress(), 0.0);
        watch.report(0.25);
        assert_eq!(watch.progress(), 0.25);
        watch.report(7.0);
        assert_eq!(watch.progress(), 1.0);
        let other = watch.clone();
        std::thread::spawn(move || other.cancel()).join().unwrap();
        assert!(watch.is_cancelled());
    }
}
