//! A small in-memory cache of rendered series answers. A done run's series never changes
//! and run numbers (`seq`) are never reused, so an entry cannot go stale; the oldest
//! entries are dropped beyond a byte budget.

use std::collections::{HashMap, VecDeque};
use std::sync::Mutex;

use bytes::Bytes;

/// (run seq, CSV?, max_points)
pub type Key = (i64, bool, Option<usize>);

pub struct SeriesCache {
    budget_bytes: usize,
    inner: Mutex<Inner>,
}

#[derive(Default)]
struct Inner {
    entries: HashMap<Key, Bytes>,
    order: VecDeque<Key>,
    bytes: usize,
}

impl SeriesCache {
    pub fn new(budget_bytes: usize) -> SeriesCache {
        SeriesCache {
            budget_bytes,
            inner: Mutex::new(Inner::default()),
        }
    }

    pub fn get(&self, key: &Key) -> Option<Bytes> {
        self.inner
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entries
            .get(key)
            .cloned()
    }

    pub fn put(&self, key: Key, body: Bytes) {
        if body.len() > self.budget_bytes / 4 {
            return;
        }
        let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        if inner.entries.contains_key(&key) {
            return;
        }
        inner.bytes += body.len();
        inner.entries.insert(key, body);
        inner.order.push_back(key);
        while inner.bytes > self.budget_bytes {
            let Some(old) = inner.order.pop_front() else {
                break;
            };
            if let Some(b) = inner.entries.remove(&old) {
                inner.bytes -= b.len();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cache_stays_within_its_budget_dropping_the_oldest() {
        let cache = SeriesCache::new(100);
        for k in 0..10 {
            cache.put((k, true, None), Bytes::from(vec![0u8; 20]));
        }
        assert!(cache.get(&(0, true, None)).is_none());
        assert!(cache.get(&(9, true, None)).is_some());
        let inner = cache.inner.lock().unwrap();
        assert!(inner.bytes <= 100);
    }
}
