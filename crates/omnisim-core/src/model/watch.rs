//! How a caller follows and stops a long simulation. Not physics: the dynamic model
//! (MODEL.md 5) integrates sample by sample, so it reports the fraction of the output grid
//! done and stops at the next sample once cancelled. Plain atomics, so the core stays free
//! of any runtime, web or database type; a thread reads what another writes.

use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};

/// Progress in millionths, and whether the caller wants the run stopped.
#[derive(Debug, Default)]
pub struct Watch {
    done_ppm: AtomicU32,
    cancelled: AtomicBool,
    /// The part of the whole job the current piece of work is, in millionths: start in
    /// the high 32 bits, end in the low ones; 0 is the whole (0, 1).
    span_ppm: AtomicU64,
}

/// A part `[start, end]` of a job, as fractions of the whole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    pub start: f64,
    pub end: f64,
}

impl Span {
    pub const WHOLE: Span = Span {
        start: 0.0,
        end: 1.0,
    };

    /// The fraction of the whole at `fraction` of this span.
    pub fn at(self, fraction: f64) -> f64 {
        self.start + fraction.clamp(0.0, 1.0) * (self.end - self.start)
    }

    /// The `k`-th of `n` equal parts of this span.
    pub fn part(self, k: usize, n: usize) -> Span {
        let n = n.max(1) as f64;
        Span {
            start: self.at(k as f64 / n),
            end: self.at((k + 1) as f64 / n),
        }
    }
}

impl Watch {
    /// The fraction of the run done so far, 0..1.
    pub fn progress(&self) -> f64 {
        f64::from(self.done_ppm.load(Ordering::Relaxed)) / 1e6
    }

    /// Called by the model: `fraction` of the current piece of work (the whole run unless
    /// a [`Span`] was set) is done.
    pub fn report(&self, fraction: f64) {
        let ppm = (self.span().at(fraction) * 1e6) as u32;
        self.done_ppm.store(ppm, Ordering::Relaxed);
    }

    /// The part of the whole job that [`report`](Self::report) now scales to.
    pub fn span(&self) -> Span {
        let packed = self.span_ppm.load(Ordering::Relaxed);
        if packed == 0 {
            return Span::WHOLE;
        }
        Span {
            start: (packed >> 32) as f64 / 1e6,
            end: (packed & 0xffff_ffff) as f64 / 1e6,
        }
    }

    /// Makes `span` the current piece of work: a job of several runs (a voltage sweep's
    /// points) reports the whole job's fraction, which never goes back at each run's
    /// start (issue 30 item 6).
    pub fn set_span(&self, span: Span) {
        let ppm = |x: f64| (x.clamp(0.0, 1.0) * 1e6) as u64;
        let packed = if span == Span::WHOLE {
            0
        } else {
            (ppm(span.start) << 32) | ppm(span.end)
        };
        self.span_ppm.store(packed, Ordering::Relaxed);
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

    #[test]
    fn a_span_scales_reports_to_the_whole_job() {
        let watch = Watch::default();
        let motions = Span::WHOLE;
        let mut last = 0.0;
        for m in 0..3 {
            for p in 0..4 {
                watch.set_span(motions.part(m, 3).part(p, 4));
                for k in 0..=10 {
                    watch.report(k as f64 / 10.0);
                    assert!(watch.progress() >= last, "went back at {m} {p} {k}");
                    last = watch.progress();
                }
            }
        }
        assert!((last - 1.0).abs() < 1e-5, "{last}");
        watch.set_span(Span::WHOLE);
        watch.report(0.5);
        assert_eq!(watch.progress(), 0.5);
    }
}
