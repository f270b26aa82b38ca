//! Rendered figures (SVG, PNG) of done runs, comparisons, logs and validations, by id and
//! parameters: what they draw never changes, and a route looks the resource up before it
//! reads here (a deleted run is a 404). The oldest go beyond a byte budget. One is owned
//! by each server's `AppState`.

use std::sync::Mutex;

use bytes::Bytes;

use super::lru::ByteLru;

/// Rendered figures kept at most, bytes.
const BUDGET_BYTES: usize = 32 << 20;

pub struct FigureCache {
    lru: Mutex<ByteLru<String, Bytes>>,
}

impl Default for FigureCache {
    fn default() -> Self {
        FigureCache {
            lru: Mutex::new(ByteLru::new(BUDGET_BYTES, Bytes::len)),
        }
    }
}

impl FigureCache {
    pub fn get(&self, key: &str) -> Option<Bytes> {
        self.lru.lock().unwrap_or_else(|e| e.into_inner()).get(key)
    }

    pub fn put(&self, key: String, body: Bytes) {
        self.lru
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .put(key, body);
    }
}
