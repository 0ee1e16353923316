//! A bounded in-memory cache of the engine's table blocks, keyed by the block's source and
//! destination coordinates (stations send the same stops day after day; the locations are
//! sorted before they are split into blocks, so the same stops in another order hit too).
//!
//! The bound is in bytes, counted per entry as its durations (16 bytes each: an
//! `Option<f64>`), its snapping distances (8 bytes each), its coordinates (8 bytes each,
//! held twice: key and order list) and [`ENTRY_OVERHEAD`]; least recently used entries go
//! first. An entry larger than the whole bound is not kept.

use super::table::{Coord, TableBlock};
use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

/// What one entry costs beyond its numbers: the map slots, the `Arc`, the vectors' headers.
pub const ENTRY_OVERHEAD: usize = 160;

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct BlockKey {
    pub sources: Vec<Coord>,
    pub destinations: Vec<Coord>,
}

impl BlockKey {
    fn bytes(&self) -> usize {
        2 * 8 * (self.sources.len() + self.destinations.len())
    }
}

#[derive(Debug, Default)]
struct Entries {
    map: HashMap<BlockKey, (Arc<TableBlock>, u64)>,
    /// Last use tick to key: the smallest tick is the least recently used.
    order: BTreeMap<u64, BlockKey>,
    tick: u64,
    bytes: usize,
}

#[derive(Debug)]
pub struct BlockCache {
    max_bytes: usize,
    entries: Mutex<Entries>,
}

fn cost(key: &BlockKey, block: &TableBlock) -> usize {
    let durations = block.durations.len() * std::mem::size_of::<Option<f64>>();
    let snaps = 8 * (block.source_snap_m.len() + block.dest_snap_m.len());
    ENTRY_OVERHEAD + key.bytes() + durations + snaps
}

impl BlockCache {
    /// A cache of at most `max_bytes` (0: caches nothing).
    pub fn new(max_bytes: usize) -> Self {
        BlockCache {
            max_bytes,
            entries: Mutex::new(Entries::default()),
        }
    }

    fn entries(&self) -> std::sync::MutexGuard<'_, Entries> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn get(&self, key: &BlockKey) -> Option<Arc<TableBlock>> {
        let mut e = self.entries();
        e.tick += 1;
        let tick = e.tick;
        let (block, old) = e.map.get_mut(key).map(|(b, t)| {
            let old = *t;
            *t = tick;
            (b.clone(), old)
        })?;
        e.order.remove(&old);
        e.order.insert(tick, key.clone());
        Some(block)
    }

    pub fn insert(&self, key: BlockKey, block: Arc<TableBlock>) {
        let size = cost(&key, &block);
        if size > self.max_bytes {
            return;
        }
        let mut e = self.entries();
        e.tick += 1;
        let tick = e.tick;
        if let Some((old_block, old_tick)) = e.map.remove(&key) {
            e.order.remove(&old_tick);
            e.bytes -= cost(&key, &old_block);
        }
        while e.bytes + size > self.max_bytes {
            let Some((_, oldest)) = e.order.pop_first() else {
                break;
            };
            if let Some((b, _)) = e.map.remove(&oldest) {
                e.bytes -= cost(&oldest, &b);
            }
        }
        e.order.insert(tick, key.clone());
        e.map.insert(key, (block, tick));
        e.bytes += size;
    }

    /// The bytes held now, as [`BlockCache`] counts them (never above the bound).
    pub fn bytes(&self) -> usize {
        self.entries().bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(n: usize) -> (BlockKey, Arc<TableBlock>) {
        let coords: Vec<Coord> = (0..n as i32)
            .map(|k| Coord {
                lon_e6: k,
                lat_e6: k,
            })
            .collect();
        let key = BlockKey {
            sources: coords.clone(),
            destinations: coords,
        };
        let table = TableBlock {
            durations: vec![Some(1.0); n * n],
            source_snap_m: vec![0.0; n],
            dest_snap_m: vec![0.0; n],
        };
        (key, Arc::new(table))
    }

    #[test]
    fn stays_under_its_bound_evicting_the_least_recently_used() {
        let (k1, b1) = block(10);
        let one = cost(&k1, &b1);
        let cache = BlockCache::new(2 * one + one / 2);
        let (k2, b2) = block(10);
        let k2 = BlockKey {
            sources: k2.destinations.iter().rev().copied().collect(),
            ..k2
        };
        let (mut k3, b3) = (k1.clone(), b1.clone());
        k3.destinations[0].lat_e6 = 99;
        cache.insert(k1.clone(), b1);
        cache.insert(k2.clone(), b2);
        assert!(cache.get(&k1).is_some(), "k1 is now the most recent");
        cache.insert(k3.clone(), b3);
        assert!(cache.get(&k2).is_none(), "k2 was the least recently used");
        assert!(cache.get(&k1).is_some() && cache.get(&k3).is_some());
        assert!(cache.bytes() <= 2 * one + one / 2);
        let (big_key, big) = block(40);
        cache.insert(big_key.clone(), big);
        assert!(cache.get(&big_key).is_none(), "larger than the whole bound");
        assert!(BlockCache::new(0).get(&k1).is_none());
    }
}
