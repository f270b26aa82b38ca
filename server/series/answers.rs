//! A small in-memory cache of rendered series answers. A done run's series never changes
//! and run numbers (`seq`) are never reused, so an entry cannot go stale; the oldest
//! entries are dropped beyond a byte budget. It also remembers the `seq` of done runs by
//! id, so that a cached answer needs no database lookup; a deletion forgets the id (and
//! drops its answers), and a lookup that raced with a deletion is not remembered.

use std::collections::HashMap;
use std::convert::Infallible;
use std::sync::{Arc, Mutex};

use axum::body::Body;
use bytes::Bytes;

use super::lru::ByteLru;

/// (run seq, format, max_points)
pub type Key = (i64, super::answer::Format, Option<usize>);

/// Done runs remembered by id at most; beyond, the map starts over (ids are cheap to look
/// up again, and this bounds the memory of a server that has served millions of runs).
const MAX_IDS: usize = 65_536;

/// A rendered answer: its bytes in the blocks it was sent in (a streamed CSV answer), or
/// in one. Cloning shares them.
#[derive(Clone, Debug)]
pub struct Answer(Arc<[Bytes]>);

impl Answer {
    pub fn len(&self) -> usize {
        self.0.iter().map(Bytes::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A response body of the same bytes, shared, not copied.
    pub fn body(&self) -> Body {
        match &*self.0 {
            [one] => Body::from(one.clone()),
            blocks => {
                let blocks: Vec<Result<Bytes, Infallible>> =
                    blocks.iter().cloned().map(Ok).collect();
                Body::from_stream(futures_util::stream::iter(blocks))
            }
        }
    }
}

impl From<Bytes> for Answer {
    fn from(body: Bytes) -> Answer {
        Answer(Arc::new([body]))
    }
}

impl From<Vec<Bytes>> for Answer {
    fn from(blocks: Vec<Bytes>) -> Answer {
        Answer(blocks.into())
    }
}

pub struct SeriesCache {
    inner: Mutex<Inner>,
}

struct Inner {
    answers: ByteLru<Key, Answer>,
    /// Run id → seq, for runs known to be done.
    done: HashMap<String, i64>,
    /// Deletions so far (see [`SeriesCache::epoch`]).
    deletions: u64,
}

impl SeriesCache {
    pub fn new(budget_bytes: usize) -> SeriesCache {
        SeriesCache {
            inner: Mutex::new(Inner {
                answers: ByteLru::new(budget_bytes, Answer::len),
                done: HashMap::new(),
                deletions: 0,
            }),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A cached answer: the same bytes, shared, not copied.
    pub fn get(&self, key: &Key) -> Option<Answer> {
        self.lock().answers.get(key)
    }

    /// The largest answer the cache keeps (a quarter of its budget).
    pub fn largest_entry_bytes(&self) -> usize {
        self.lock().answers.largest_entry_bytes()
    }

    pub fn put(&self, key: Key, body: impl Into<Answer>) {
        self.lock().answers.put(key, body.into());
    }

    /// The seq of a run remembered as done.
    pub fn done_seq(&self, id: &str) -> Option<i64> {
        self.lock().done.get(id).copied()
    }

    /// Take this before looking a run up in the database and hand it to
    /// [`remember_done`](Self::remember_done): a deletion in between makes that a no-op.
    pub fn epoch(&self) -> u64 {
        self.lock().deletions
    }

    /// Remembers that the run `id` (number `seq`) is done, unless a run was deleted since
    /// `epoch` (the lookup may have seen the run before its deletion); whether it did.
    pub fn remember_done(&self, id: &str, seq: i64, epoch: u64) -> bool {
        let mut inner = self.lock();
        if inner.deletions != epoch {
            return false;
        }
        if inner.done.len() >= MAX_IDS {
            inner.done.clear();
        }
        inner.done.insert(id.to_string(), seq);
        true
    }

    /// The run `id` was deleted: forget it and its answers. Call it after the deletion is
    /// committed, so that a lookup after this sees the run gone.
    pub fn forget(&self, id: &str) {
        let mut inner = self.lock();
        inner.deletions += 1;
        if let Some(seq) = inner.done.remove(id) {
            inner.answers.remove_where(|key| key.0 == seq);
        }
    }

    /// Forgets every run remembered as done (their answers, keyed by a seq never reused,
    /// are only served again once a lookup finds the run done): for an instance sharing
    /// its store that may have missed another's deletions.
    pub fn forget_all(&self) {
        let mut inner = self.lock();
        inner.deletions += 1;
        inner.done.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::series::answer::Format;

    #[test]
    fn the_cache_stays_within_its_budget_dropping_the_oldest() {
        let cache = SeriesCache::new(100);
        for k in 0..10 {
            cache.put((k, Format::Csv, None), Bytes::from(vec![0u8; 20]));
        }
        assert!(cache.get(&(0, Format::Csv, None)).is_none());
        assert!(cache.get(&(9, Format::Csv, None)).is_some());
        assert!(cache.lock().answers.bytes() <= 100);
    }

    #[test]
    fn a_deleted_run_is_forgotten_with_its_answers() {
        let cache = SeriesCache::new(1000);
        let epoch = cache.epoch();
        cache.remember_done("a", 7, epoch);
        cache.remember_done("b", 8, epoch);
        cache.put((7, Format::Csv, None), Bytes::from_static(b"csv of 7"));
        cache.put(
            (7, Format::Json, Some(10)),
            Bytes::from_static(b"json of 7"),
        );
        cache.put((8, Format::Csv, None), Bytes::from_static(b"csv of 8"));
        assert_eq!(cache.done_seq("a"), Some(7));
        cache.forget("a");
        assert_eq!(cache.done_seq("a"), None);
        assert!(cache.get(&(7, Format::Csv, None)).is_none());
        assert!(cache.get(&(7, Format::Json, Some(10))).is_none());
        assert_eq!(cache.done_seq("b"), Some(8));
        assert!(cache.get(&(8, Format::Csv, None)).is_some());
        assert_eq!(cache.lock().answers.bytes(), 8);
    }

    #[test]
    fn a_lookup_that_raced_with_a_deletion_is_not_remembered() {
        let cache = SeriesCache::new(1000);
        let epoch = cache.epoch();
        // The lookup saw the run done; then it was deleted; then the lookup finished.
        cache.forget("a");
        cache.remember_done("a", 7, epoch);
        assert_eq!(cache.done_seq("a"), None);
        cache.remember_done("a", 7, cache.epoch());
        assert_eq!(cache.done_seq("a"), Some(7));
    }
}
