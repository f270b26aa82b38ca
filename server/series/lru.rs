//! A map that drops its oldest entries beyond a byte budget: the cache of rendered
//! answers (`answers.rs`) and the series kept decoded (`decoded.rs`). An entry larger than a
//! quarter of the budget is not kept (it would push out everything else).

use std::borrow::Borrow;
use std::collections::{HashMap, VecDeque};
use std::hash::Hash;

pub struct ByteLru<K, V> {
    budget_bytes: usize,
    /// The largest entry kept (a quarter of the budget unless [`ByteLru::with_largest`]).
    largest_bytes: usize,
    size_of: fn(&V) -> usize,
    entries: HashMap<K, V>,
    /// Keys, oldest first.
    order: VecDeque<K>,
    bytes: usize,
}

impl<K: Hash + Eq + Clone, V: Clone> ByteLru<K, V> {
    pub fn new(budget_bytes: usize, size_of: fn(&V) -> usize) -> ByteLru<K, V> {
        ByteLru {
            budget_bytes,
            largest_bytes: budget_bytes / 4,
            size_of,
            entries: HashMap::new(),
            order: VecDeque::new(),
            bytes: 0,
        }
    }

    /// Keeps entries up to `largest_bytes` (at most the budget) instead of a quarter of it.
    pub fn with_largest(mut self, largest_bytes: usize) -> ByteLru<K, V> {
        self.largest_bytes = largest_bytes.min(self.budget_bytes);
        self
    }

    /// The largest entry kept.
    pub fn largest_entry_bytes(&self) -> usize {
        self.largest_bytes
    }

    /// Bytes held now.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    pub fn get<Q>(&self, key: &Q) -> Option<V>
    where
        K: Borrow<Q>,
        Q: Hash + Eq + ?Sized,
    {
        self.entries.get(key).cloned()
    }

    /// Keeps `value` under `key` (unless it is too large, or the key is already kept),
    /// dropping the oldest entries beyond the budget.
    pub fn put(&mut self, key: K, value: V) {
        let size = (self.size_of)(&value);
        if size > self.largest_entry_bytes() || self.entries.contains_key(&key) {
            return;
        }
        self.bytes += size;
        self.order.push_back(key.clone());
        self.entries.insert(key, value);
        while self.bytes > self.budget_bytes {
            let Some(old) = self.order.pop_front() else {
                break;
            };
            if let Some(gone) = self.entries.remove(&old) {
                self.bytes -= (self.size_of)(&gone);
            }
        }
    }

    /// Drops every entry whose key satisfies `doomed`.
    pub fn remove_where(&mut self, doomed: impl Fn(&K) -> bool) {
        let ByteLru {
            entries,
            order,
            bytes,
            size_of,
            ..
        } = self;
        order.retain(|key| {
            if !doomed(key) {
                return true;
            }
            if let Some(gone) = entries.remove(key) {
                *bytes -= size_of(&gone);
            }
            false
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lru() -> ByteLru<u32, Vec<u8>> {
        ByteLru::new(100, Vec::len)
    }

    #[test]
    fn the_oldest_entries_go_beyond_the_budget() {
        let mut cache = lru();
        for k in 0..10 {
            cache.put(k, vec![0; 20]);
        }
        assert!(cache.bytes() <= 100);
        assert!(cache.get(&0).is_none());
        assert_eq!(cache.get(&9), Some(vec![0; 20]));
    }

    #[test]
    fn an_entry_over_a_quarter_of_the_budget_is_not_kept() {
        let mut cache = lru();
        cache.put(1, vec![0; 26]);
        assert!(cache.get(&1).is_none());
        assert_eq!(cache.bytes(), 0);
        cache.put(2, vec![0; 25]);
        assert!(cache.get(&2).is_some());
    }

    #[test]
    fn removed_entries_give_their_bytes_back() {
        let mut cache = lru();
        for k in 0..4 {
            cache.put(k, vec![0; 10]);
        }
        cache.remove_where(|k| k % 2 == 0);
        assert_eq!(cache.bytes(), 20);
        assert!(cache.get(&0).is_none() && cache.get(&2).is_none());
        assert!(cache.get(&1).is_some() && cache.get(&3).is_some());
    }
}
