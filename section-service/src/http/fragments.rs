//! The in-memory hot tier of the strain-state cache: the serialized JSON of one state's result, ready to be
//! copied into a `/stiffness` answer.
//!
//! Why JSON fragments and not numbers: for a cached batch, formatting the floats (78 per state with all three
//! outputs) is most of the server's work, so a hit copies the bytes serde_json produced when the state was
//! first computed. A `/stiffness` answer is `{"results":[` + the states' fragments joined by `,` + `]}`,
//! which is byte for byte what serializing `StiffnessResponse` gives (compact JSON, fields in the order
//! forces, tangent, secant of `shared::api::StiffnessResult`), so a hit and a fresh computation answer the
//! same bytes.
//!
//! The rules of the persistent cache (`crate::cache`) hold here too:
//! - Key = [`crate::cache::strain_key`]: section id ‖ model ‖ output mask ‖ the 6 strains' IEEE-754 bits. The
//!   whole key is stored and compared on lookup, so `0.0` and `-0.0`, or two values 1 ulp apart, never share
//!   an entry, and no hash collision can serve another state's answer.
//! - Every fragment carries a CRC-32 of its bytes, checked on every hit; a mismatch drops the entry, is
//!   counted in [`FragmentCache::corrupt_entries`], and the state is recomputed (or read from disk).
//! - Bounded: at most `max_bytes` (keys + fragments + a fixed per-entry overhead), evicted by CLOCK (second
//!   chance: an entry hit since the hand last passed survives one more sweep), an approximation of LRU whose
//!   hits cost a flag write instead of a list update.
//!
//! The cache is split into shards (chosen from the strain bits) with one mutex each, so the async workers
//! rarely wait on one another; a lookup holds a shard's lock for one hash probe.
//!
//! Hits served from memory do not refresh the on-disk LRU order of `crate::cache` (that would cost three sled
//! writes per hit): a state that stays hot in memory can thus age out of the disk tier first, which costs
//! only one recomputation after a restart.
use axum::body::Bytes;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

const SHARDS: usize = 16;
/// Bytes charged per entry beyond key and fragment (slot, index entry, `Bytes` header), so that the bound
/// holds for many tiny entries too.
const ENTRY_OVERHEAD: usize = 96;

struct Slot {
    key: Box<[u8]>,
    json: Bytes,
    crc: u32,
    /// CLOCK's reference bit: set by a hit, cleared when the hand passes.
    referenced: bool,
}

impl Slot {
    fn cost(&self) -> usize {
        self.key.len() + self.json.len() + ENTRY_OVERHEAD
    }
}

#[derive(Default)]
struct Shard {
    index: HashMap<Box<[u8]>, usize>,
    slots: Vec<Option<Slot>>,
    free: Vec<usize>,
    hand: usize,
    bytes: usize,
}

impl Shard {
    fn remove_slot(&mut self, i: usize) -> Option<Slot> {
        let slot = self.slots[i].take()?;
        self.index.remove(&slot.key);
        self.bytes -= slot.cost();
        self.free.push(i);
        Some(slot)
    }

    /// Evict one entry by CLOCK. Terminates within two sweeps whenever the shard holds an entry.
    fn evict_one(&mut self) -> bool {
        if self.index.is_empty() {
            return false;
        }
        loop {
            if self.hand >= self.slots.len() {
                self.hand = 0;
            }
            let i = self.hand;
            self.hand += 1;
            match &mut self.slots[i] {
                None => {}
                Some(s) if s.referenced => s.referenced = false,
                Some(_) => {
                    self.remove_slot(i);
                    return true;
                }
            }
        }
    }
}

/// The strain keys ([`crate::cache::strain_key`]) of a batch, in one buffer.
pub struct StrainKeys {
    flat: Vec<u8>,
    len: usize,
}

impl StrainKeys {
    pub fn new(
        section_id: &str,
        model: shared::LawModel,
        mask: u8,
        strains: &[shared::Vec6],
    ) -> Self {
        let len = section_id.len() + 2 + 48;
        let mut flat = Vec::with_capacity(len * strains.len());
        for e in strains {
            crate::cache::push_strain_key(&mut flat, section_id, model, mask, e);
        }
        StrainKeys { flat, len }
    }
    /// The key of state `i`.
    pub fn get(&self, i: usize) -> &[u8] {
        &self.flat[i * self.len..(i + 1) * self.len]
    }
    pub fn iter(&self) -> impl Iterator<Item = &[u8]> {
        self.flat.chunks_exact(self.len)
    }
}

/// See the module documentation.
pub struct FragmentCache {
    shards: Vec<Mutex<Shard>>,
    /// Bound of each shard, bytes.
    shard_bytes: usize,
    hits: AtomicU64,
    misses: AtomicU64,
    evictions: AtomicU64,
    corrupt: AtomicU64,
}

fn lock(m: &Mutex<Shard>) -> std::sync::MutexGuard<'_, Shard> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl FragmentCache {
    /// A cache of at most `max_bytes`; `0` disables it (every lookup misses, inserts are dropped).
    pub fn new(max_bytes: usize) -> Self {
        FragmentCache {
            shards: (0..SHARDS).map(|_| Mutex::new(Shard::default())).collect(),
            shard_bytes: max_bytes / SHARDS,
            hits: AtomicU64::new(0),
            misses: AtomicU64::new(0),
            evictions: AtomicU64::new(0),
            corrupt: AtomicU64::new(0),
        }
    }

    pub fn enabled(&self) -> bool {
        self.shard_bytes > 0
    }

    /// The shard of a strain key: a mix of its last 16 bytes (strain bits, where keys of one batch differ).
    fn shard(&self, key: &[u8]) -> &Mutex<Shard> {
        let tail = &key[key.len().saturating_sub(16)..];
        let h = tail.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
        });
        &self.shards[(h >> 32) as usize % SHARDS]
    }

    /// The fragment stored under exactly `key`, if present and intact.
    pub fn get(&self, key: &[u8]) -> Option<Bytes> {
        if !self.enabled() {
            return None;
        }
        let mut shard = lock(self.shard(key));
        let found = shard.index.get(key).copied().and_then(|i| {
            let slot = shard.slots[i].as_mut()?;
            if crc32fast::hash(&slot.json) != slot.crc {
                return Some(Err(i));
            }
            slot.referenced = true;
            Some(Ok(slot.json.clone()))
        });
        match found {
            Some(Ok(json)) => {
                self.hits.fetch_add(1, Ordering::Relaxed);
                Some(json)
            }
            Some(Err(i)) => {
                shard.remove_slot(i);
                self.corrupt.fetch_add(1, Ordering::Relaxed);
                self.misses.fetch_add(1, Ordering::Relaxed);
                None
            }
            None => {
                self.misses.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    /// Store `json` under `key` (replacing an entry of the same key), evicting as needed to stay in bounds.
    /// An entry larger than a shard's bound is not stored.
    pub fn insert(&self, key: &[u8], json: Bytes) {
        let cost = key.len() + json.len() + ENTRY_OVERHEAD;
        if cost > self.shard_bytes {
            return;
        }
        let crc = crc32fast::hash(&json);
        let mut shard = lock(self.shard(key));
        if let Some(i) = shard.index.get(key).copied() {
            shard.remove_slot(i);
        }
        let mut evicted = 0;
        while shard.bytes + cost > self.shard_bytes && shard.evict_one() {
            evicted += 1;
        }
        if evicted > 0 {
            self.evictions.fetch_add(evicted, Ordering::Relaxed);
        }
        let key: Box<[u8]> = key.into();
        let slot = Slot {
            key: key.clone(),
            json,
            crc,
            referenced: false,
        };
        shard.bytes += cost;
        let i = match shard.free.pop() {
            Some(i) => {
                shard.slots[i] = Some(slot);
                i
            }
            None => {
                shard.slots.push(Some(slot));
                shard.slots.len() - 1
            }
        };
        shard.index.insert(key, i);
    }

    pub fn hits(&self) -> u64 {
        self.hits.load(Ordering::Relaxed)
    }
    pub fn misses(&self) -> u64 {
        self.misses.load(Ordering::Relaxed)
    }
    pub fn evictions(&self) -> u64 {
        self.evictions.load(Ordering::Relaxed)
    }
    /// Entries whose checksum failed on a hit (dropped, never served).
    pub fn corrupt_entries(&self) -> u64 {
        self.corrupt.load(Ordering::Relaxed)
    }
    /// Bytes charged (keys + fragments + per-entry overhead); never above the bound given to [`Self::new`].
    pub fn bytes(&self) -> usize {
        self.shards.iter().map(|s| lock(s).bytes).sum()
    }
    pub fn entries(&self) -> usize {
        self.shards.iter().map(|s| lock(s).index.len()).sum()
    }

    /// Flip one byte of the fragment stored under `key` (tests of the checksum).
    #[cfg(test)]
    fn corrupt_for_test(&self, key: &[u8]) {
        let mut shard = lock(self.shard(key));
        let i = shard.index[key];
        let slot = shard.slots[i].as_mut().expect("indexed slot");
        let mut v = slot.json.to_vec();
        v[0] ^= 0x01;
        slot.json = Bytes::from(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::strain_key;
    use shared::LawModel;

    fn key(i: u64) -> Vec<u8> {
        strain_key(
            &"a".repeat(64),
            LawModel::Trapeze,
            7,
            &[f64::from_bits(i), 0.0, 0.0, 0.0, 0.0, 0.0],
        )
    }

    #[test]
    fn exact_keys_only_and_checksummed() {
        let c = FragmentCache::new(1 << 20);
        let zero = strain_key(&"a".repeat(64), LawModel::Trapeze, 1, &[0.0; 6]);
        let neg = strain_key(
            &"a".repeat(64),
            LawModel::Trapeze,
            1,
            &[0.0, 0.0, 0.0, 0.0, 0.0, -0.0],
        );
        c.insert(&zero, Bytes::from_static(b"{\"forces\":[0.0]}"));
        assert_eq!(c.get(&zero).as_deref(), Some(&b"{\"forces\":[0.0]}"[..]));
        assert!(c.get(&neg).is_none(), "-0.0 must not share 0.0's entry");
        // One ulp apart in the first strain: another key.
        let x = 1e-3f64;
        let a = strain_key(
            &"a".repeat(64),
            LawModel::Trapeze,
            1,
            &[x, 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        let b = strain_key(
            &"a".repeat(64),
            LawModel::Trapeze,
            1,
            &[f64::from_bits(x.to_bits() + 1), 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        c.insert(&a, Bytes::from_static(b"A"));
        assert!(c.get(&b).is_none());
        // A flipped byte is detected on the hit, dropped, and reported as a miss.
        c.corrupt_for_test(&a);
        assert!(c.get(&a).is_none());
        assert_eq!(c.corrupt_entries(), 1);
        assert!(c.get(&a).is_none(), "the corrupt entry is gone");
        assert_eq!(c.entries(), 1);
    }

    #[test]
    fn bounded_and_second_chance_eviction() {
        let frag = Bytes::from(vec![b'x'; 1000]);
        let one = key(0).len() + frag.len() + ENTRY_OVERHEAD;
        let c = FragmentCache::new(SHARDS * 20 * one);
        for i in 0..2000 {
            c.insert(&key(i), frag.clone());
            // The bound holds after every insert.
            assert!(c.bytes() <= SHARDS * 20 * one);
        }
        assert!(c.evictions() > 0);
        assert!(c.entries() <= SHARDS * 20);
        // A state hit between inserts survives a stream of new states that evicts everything else (CLOCK's
        // reference bit), as long as it keeps being used.
        let hot = key(1_000_000);
        c.insert(&hot, frag.clone());
        for i in 0..20_000 {
            assert!(c.get(&hot).is_some(), "hot entry evicted at insert {i}");
            c.insert(&key(10_000 + i), frag.clone());
        }
        // Disabled cache: no entries at all.
        let off = FragmentCache::new(0);
        off.insert(&hot, frag);
        assert!(off.get(&hot).is_none());
        assert_eq!(off.entries(), 0);
    }
}
