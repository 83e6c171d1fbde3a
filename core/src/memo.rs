//! Process-wide caches of values built once per key and shared: spherical meshes, vertex
//! hierarchies and spaces, a sampling tree's level geometry. Each is a `static` [`Cache`].

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

/// A process-wide map from keys to shared values, each built on first use.
#[derive(Debug)]
pub struct Cache<K, V> {
    map: OnceLock<Mutex<HashMap<K, Arc<V>>>>,
}

impl<K: Eq + Hash, V> Cache<K, V> {
    /// An empty cache (for a `static`).
    #[must_use]
    pub const fn new() -> Cache<K, V> {
        Cache {
            map: OnceLock::new(),
        }
    }

    /// The value of `key`, built by `build` on its first use. The lock is not held while
    /// building, so two threads asking for a new key at once may both build it; the first
    /// stored is kept and both get that one. A panic elsewhere while the lock was held
    /// leaves the map usable (it only ever holds whole entries).
    pub fn get_or_build(&self, key: K, build: impl FnOnce() -> V) -> Arc<V> {
        let map = self.map.get_or_init(Default::default);
        if let Some(v) = map.lock().unwrap_or_else(PoisonError::into_inner).get(&key) {
            return v.clone();
        }
        let v = Arc::new(build());
        map.lock()
            .unwrap_or_else(PoisonError::into_inner)
            .entry(key)
            .or_insert(v)
            .clone()
    }
}

impl<K: Eq + Hash, V> Default for Cache<K, V> {
    fn default() -> Cache<K, V> {
        Cache::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value is built once per key and shared; another key builds its own.
    #[test]
    fn builds_once_per_key() {
        static CACHE: Cache<u32, String> = Cache::new();
        let mut built = 0;
        let a = CACHE.get_or_build(1, || {
            built += 1;
            "one".to_string()
        });
        let b = CACHE.get_or_build(1, || {
            built += 1;
            "again".to_string()
        });
        let c = CACHE.get_or_build(2, || {
            built += 1;
            "two".to_string()
        });
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!((a.as_str(), c.as_str(), built), ("one", "two", 2));
    }
}
