//! The identified map of each testbed, identified once: the cache the
//! test suite, the stress suite, sweeps and the Python module own.

use super::identify_map;
use crate::control::map::FrictionMap;
use crate::error::SimError;
use crate::world::testbed::Testbed;

/// Identified maps of the testbeds a caller has built controllers for, by
/// the testbed's TOML at the start (its events left out): a caller that runs
/// many experiments on few testbeds (a test suite, the stress suite, the
/// Python module) owns one and identifies each testbed once, as a real joint
/// is identified once.
#[derive(Debug)]
pub struct MapCache {
    maps: std::sync::Mutex<Vec<(String, Result<FrictionMap, String>)>>,
    /// The most testbeds it holds: past that, the one identified first is
    /// forgotten.
    capacity: usize,
}

impl Default for MapCache {
    fn default() -> Self {
        MapCache::new()
    }
}

impl MapCache {
    /// An empty cache without a bound (a caller with a known, small set of
    /// testbeds: a test suite, the stress suite).
    pub const fn new() -> Self {
        MapCache::bounded(usize::MAX)
    }

    /// An empty cache of at most `capacity` testbeds (at least one).
    pub const fn bounded(capacity: usize) -> Self {
        MapCache {
            maps: std::sync::Mutex::new(Vec::new()),
            capacity: if capacity == 0 { 1 } else { capacity },
        }
    }

    /// Forgets every map.
    pub fn clear(&self) {
        self.lock().clear();
    }

    /// The testbeds it holds maps of.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether it holds no map.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<(String, Result<FrictionMap, String>)>> {
        self.maps.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The identified map of `tb` ([`identify_map`]),
    /// identified on the first call for that testbed. Two threads asking for
    /// a new testbed at once may both identify it (with the same result).
    pub fn get(&self, tb: &Testbed) -> Result<FrictionMap, SimError> {
        // the identification runs its own experiments: neither the events
        // nor the motion program take part
        let key = Testbed {
            program: None,
            ..tb.without_events()
        }
        .to_toml();
        let found = self
            .lock()
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, m)| m.clone());
        let map = match found {
            Some(m) => m,
            None => {
                let m = match identify_map(tb) {
                    // not a property of the testbed: nothing to remember
                    Err(SimError::Interrupted) => return Err(SimError::Interrupted),
                    m => m.map_err(|e| e.to_string()),
                };
                let mut maps = self.lock();
                if maps.len() >= self.capacity {
                    drop(maps.remove(0));
                }
                maps.push((key, m.clone()));
                m
            }
        };
        map.map_err(|reason| SimError::invalid("identification", reason))
    }
}
