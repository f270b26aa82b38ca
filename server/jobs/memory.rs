//! The process-wide memory budget (issue 30 item 1): every upload, run and calibration
//! charges what it is estimated to need before it allocates, and gives it back when it
//! ends (its [`Charge`] is dropped). Concurrent work shares `--memory-budget-mb`: a run
//! waits in the queue for room; an upload or a calibration waits a few seconds, then
//! gets 503 `memory_busy` with `Retry-After`. One budget per server (in `AppState`).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::Notify;

use crate::error::ApiError;

#[derive(Debug)]
pub struct MemoryBudget {
    limit: u64,
    used: Mutex<u64>,
    /// Woken whenever a charge is given back.
    freed: Notify,
}

/// Bytes of the budget held by one piece of work, given back on drop.
#[derive(Debug)]
pub struct Charge {
    budget: Arc<MemoryBudget>,
    bytes: u64,
}

impl Charge {
    pub fn bytes(&self) -> u64 {
        self.bytes
    }
}

impl Drop for Charge {
    fn drop(&mut self) {
        if self.bytes == 0 {
            return;
        }
        {
            let mut used = self.budget.lock();
            *used = used.saturating_sub(self.bytes);
        }
        self.budget.freed.notify_waiters();
    }
}

/// How long an upload or a calibration waits for room before its 503.
pub const REQUEST_WAIT: Duration = Duration::from_secs(5);

impl MemoryBudget {
    pub fn new(limit_bytes: u64) -> Arc<MemoryBudget> {
        Arc::new(MemoryBudget {
            limit: limit_bytes,
            used: Mutex::new(0),
            freed: Notify::new(),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, u64> {
        self.used.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn limit(&self) -> u64 {
        self.limit
    }

    pub fn used(&self) -> u64 {
        *self.lock()
    }

    /// `bytes` now if they fit, else `None`. Work larger than the whole budget never
    /// fits (callers refuse it first, with a 422 naming the field).
    pub fn try_charge(self: &Arc<Self>, bytes: u64) -> Option<Charge> {
        let mut used = self.lock();
        if used.saturating_add(bytes) > self.limit {
            return None;
        }
        *used += bytes;
        Some(Charge {
            budget: self.clone(),
            bytes,
        })
    }

    /// `bytes`, waiting up to `wait` for other work to give memory back; then 503
    /// `memory_busy` with `Retry-After`.
    pub async fn charge(self: &Arc<Self>, bytes: u64, wait: Duration) -> Result<Charge, ApiError> {
        let deadline = tokio::time::Instant::now() + wait;
        loop {
            let freed = self.freed.notified();
            if let Some(charge) = self.try_charge(bytes) {
                return Ok(charge);
            }
            if tokio::time::timeout_at(deadline, freed).await.is_err() {
                return Err(ApiError::MemoryBusy {
                    needed_bytes: bytes,
                    used_bytes: self.used(),
                    limit_bytes: self.limit,
                    retry_after_s: 2,
                });
            }
        }
    }

    /// `bytes` once they fit (at most the whole budget), or `None` once `give_up` says
    /// so (checked every 200 ms and whenever memory is given back): a queued run.
    pub async fn charge_when_free(
        self: &Arc<Self>,
        bytes: u64,
        give_up: impl Fn() -> bool,
    ) -> Option<Charge> {
        let bytes = bytes.min(self.limit);
        loop {
            let freed = self.freed.notified();
            if let Some(charge) = self.try_charge(bytes) {
                return Some(charge);
            }
            if give_up() {
                return None;
            }
            let _ = tokio::time::timeout(Duration::from_millis(200), freed).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn charges_share_the_budget_and_come_back_on_drop() {
        let budget = MemoryBudget::new(100);
        let a = budget.try_charge(60).expect("fits");
        assert!(budget.try_charge(50).is_none(), "60 + 50 > 100");
        let err = budget
            .charge(50, Duration::from_millis(20))
            .await
            .unwrap_err();
        assert_eq!(err.status(), axum::http::StatusCode::SERVICE_UNAVAILABLE);
        // Given back while another waits: the waiter gets it.
        let waiter = {
            let budget = budget.clone();
            tokio::spawn(async move { budget.charge(50, Duration::from_secs(5)).await })
        };
        tokio::time::sleep(Duration::from_millis(20)).await;
        drop(a);
        let b = waiter.await.unwrap().expect("charged once freed");
        assert_eq!((b.bytes(), budget.used()), (50, 50));
        drop(b);
        assert_eq!(budget.used(), 0);
    }

    #[tokio::test]
    async fn a_queued_charge_waits_until_free_or_gives_up() {
        let budget = MemoryBudget::new(100);
        let held = budget.try_charge(100).unwrap();
        assert!(budget.charge_when_free(10, || true).await.is_none());
        let waiter = {
            let budget = budget.clone();
            tokio::spawn(async move { budget.charge_when_free(500, || false).await })
        };
        tokio::time::sleep(Duration::from_millis(20)).await;
        drop(held);
        // Larger than the budget: the whole budget, once it is free.
        let all = waiter.await.unwrap().unwrap();
        assert_eq!(all.bytes(), 100);
    }
}
