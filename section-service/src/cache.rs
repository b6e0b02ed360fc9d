//! The persistent, content-addressed result cache of the section service (docs/http-api.md, ARCHITECTURE.md §6).
//!
//! One sled database holds
//! - `requests`: section id → the canonical `SectionRequest` (mesh + options), so that a section can be
//!   re-analysed from the cache alone (the in-memory `Section` objects are not serialized);
//! - `sections`: section id → the JSON answer `{ "section_id", "properties" }` served by the API;
//! - `laws`: section id → the JSON answer of `GET /v1/sections/{id}/law` (the trapeze constants cost extra
//!   solves, so they are computed once per section, not once per process);
//! - `strains`: strain-state key → one `StiffnessResult` in binary form, with the LRU bookkeeping trees
//!   `strain_atime` (key → last-access tick) and `strain_lru` (tick ‖ key → ()).
//!
//! Keys. A section id is the lower-case hex SHA-256 of the canonical JSON of the mesh (which carries its
//! materials), of the options and of [`SOLVER_VERSION`] ([`shared::section_id`]), so a new solver never
//! serves an old entry. A strain-state key is `section id ‖ model ‖ output mask ‖ the 6 strains' IEEE-754 bits`
//! (big-endian): `0.0` and `-0.0` are different keys, and no rounding ever maps two states to one answer.
//!
//! Integrity. Every value is stored as `MAGIC ‖ crc32(payload) ‖ payload`. A value whose magic or checksum
//! does not match is counted in [`Cache::corrupt_entries`], removed, and reported as a miss, so the caller
//! recomputes it: a corrupt entry is never served. Crash safety comes from sled (log-structured, checksummed
//! segments); writes that an answer depends on (a new section) are flushed before the answer is sent.
//!
//! Size. Section entries are few and small and are kept for ever; strain-state entries are bounded by
//! [`CacheConfig::max_strain_bytes`] (keys + values) and the least recently used ones are evicted first.
use shared::api::{SectionOptions, SectionRequest, StiffnessResult};
use shared::{LawModel, LawOutput, Vec6};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Version of the numerics behind every cached value. Part of every section id: bump it whenever a change of
/// the solver can change any served number, and old entries become unreachable (and are never served).
pub const SOLVER_VERSION: &str =
    concat!("vamflex-section-", env!("CARGO_PKG_VERSION"), "+solver.15");

const MAGIC: &[u8; 4] = b"VFC1";
const HEADER: usize = 8;
const TREE_REQUESTS: &str = "requests";
const TREE_SECTIONS: &str = "sections";
const TREE_LAWS: &str = "laws";
const TREE_STRAINS: &str = "strains";
const TREE_STRAIN_ATIME: &str = "strain_atime";
const TREE_STRAIN_LRU: &str = "strain_lru";

/// Names of the sled trees, for tools and tests that inspect the database directly.
pub mod trees {
    pub const REQUESTS: &str = super::TREE_REQUESTS;
    pub const SECTIONS: &str = super::TREE_SECTIONS;
    pub const LAWS: &str = super::TREE_LAWS;
    pub const STRAINS: &str = super::TREE_STRAINS;
}

#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error("cache database: {0}")]
    Sled(#[from] sled::Error),
    #[error("cache encoding: {0}")]
    Json(#[from] serde_json::Error),
    /// Another process holds the database lock (a second service on the same directory).
    #[error("cache {dir} is in use by another process: {source}")]
    Locked {
        dir: PathBuf,
        #[source]
        source: sled::Error,
    },
    /// The store exists but cannot be opened: damaged files, files we may not read or write, a file where
    /// a directory belongs.
    #[error("cache {dir} cannot be opened: {cause}")]
    Damaged {
        dir: PathBuf,
        #[source]
        cause: DamageCause,
    },
    #[error("cannot set the damaged cache {dir} aside: {source}")]
    SetAside {
        dir: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Why a store could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum DamageCause {
    #[error("{0}")]
    Sled(#[source] sled::Error),
    /// sled panicked while reading it (the panic message).
    #[error("the database reader failed on its contents ({0})")]
    Panic(String),
    #[error("the path is not a directory")]
    NotADirectory,
}

/// What to do with a store that cannot be opened (`section-service serve --on-damaged-cache`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OnDamage {
    /// Rename it to `<dir>.damaged-<unix seconds>` and start with an empty cache.
    #[default]
    SetAside,
    /// Fail to start.
    Refuse,
}

/// The strain tree, the recency tree, the bytes of the strain entries and the next recency tick.
fn scan_strains(db: &sled::Db) -> sled::Result<(sled::Tree, sled::Tree, u64, u64)> {
    let strains = db.open_tree(TREE_STRAINS)?;
    let strain_lru = db.open_tree(TREE_STRAIN_LRU)?;
    let mut bytes = 0u64;
    for kv in strains.iter() {
        let (k, v) = kv?;
        bytes += (k.len() + v.len()) as u64;
    }
    let tick = match strain_lru.last()? {
        Some((k, _)) if k.len() >= 8 => u64::from_be_bytes(k[..8].try_into().expect("8")) + 1,
        _ => 0,
    };
    Ok((strains, strain_lru, bytes, tick))
}

fn is_lock_error(e: &sled::Error) -> bool {
    matches!(e, sled::Error::Io(io) if io.to_string().contains("could not acquire lock"))
}

/// Rename `dir` to a free `<dir>.damaged-<unix seconds>[-n]` beside it.
fn set_aside(dir: &Path) -> Result<PathBuf, CacheError> {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let base = format!("{}.damaged-{secs}", dir.display());
    let mut target = PathBuf::from(&base);
    let mut n = 1;
    while target.exists() {
        target = PathBuf::from(format!("{base}-{n}"));
        n += 1;
    }
    std::fs::rename(dir, &target).map_err(|source| CacheError::SetAside {
        dir: dir.to_path_buf(),
        source,
    })?;
    Ok(target)
}

thread_local! {
    static QUIET_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f`, turning a panic into `Err(message)`. While `f` runs, a panic on this thread prints nothing
/// (no message, no backtrace); panics elsewhere reach the hook that was installed before.
fn quiet_catch_unwind<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET_PANICS.with(|q| q.get()) {
                previous(info);
            }
        }));
    });
    QUIET_PANICS.with(|q| q.set(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET_PANICS.with(|q| q.set(false));
    r.map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "panic".into())
    })
}

#[derive(Debug, Clone)]
pub struct CacheConfig {
    /// Upper bound of the strain-state entries (keys + values, bytes); beyond it the least recently used are
    /// evicted down to 90 % of the bound.
    pub max_strain_bytes: u64,
}

impl Default for CacheConfig {
    fn default() -> Self {
        Self {
            max_strain_bytes: 1 << 30,
        }
    }
}

/// The section id of a request: content hash of canonical mesh (with materials), options and solver version.
pub fn section_id(mesh: &shared::Mesh, options: &SectionOptions) -> Result<String, CacheError> {
    section_id_for_version(mesh, options, SOLVER_VERSION)
}

fn section_id_for_version(
    mesh: &shared::Mesh,
    options: &SectionOptions,
    version: &str,
) -> Result<String, CacheError> {
    Ok(shared::section_id(mesh, options, version)?)
}

/// Bit mask of requested outputs (forces 1, tangent 2, secant 4): part of a strain-state key.
pub fn output_mask(outputs: &[LawOutput]) -> u8 {
    outputs.iter().fold(0u8, |m, o| {
        m | match o {
            LawOutput::Forces => 1,
            LawOutput::Tangent => 2,
            LawOutput::Secant => 4,
        }
    })
}

fn model_byte(model: LawModel) -> u8 {
    match model {
        LawModel::Linear => 0,
        LawModel::Trapeze => 1,
        LawModel::Exact => 2,
    }
}

/// `section id ‖ model ‖ output mask ‖ bits of e[0..6]` (big-endian).
pub fn strain_key(section_id: &str, model: LawModel, mask: u8, e: &Vec6) -> Vec<u8> {
    let mut k = Vec::with_capacity(section_id.len() + 2 + 48);
    push_strain_key(&mut k, section_id, model, mask, e);
    k
}

/// Append [`strain_key`] to `out` (many keys in one buffer).
pub fn push_strain_key(out: &mut Vec<u8>, section_id: &str, model: LawModel, mask: u8, e: &Vec6) {
    out.extend_from_slice(section_id.as_bytes());
    out.push(model_byte(model));
    out.push(mask);
    for v in e {
        out.extend_from_slice(&v.to_bits().to_be_bytes());
    }
}

fn seal(payload: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(HEADER + payload.len());
    v.extend_from_slice(MAGIC);
    v.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    v.extend_from_slice(payload);
    v
}

/// The payload of a sealed value, or `None` if magic or checksum do not match.
fn unseal(value: &[u8]) -> Option<&[u8]> {
    if value.len() < HEADER || &value[..4] != MAGIC {
        return None;
    }
    let crc = u32::from_le_bytes(value[4..8].try_into().ok()?);
    let payload = &value[HEADER..];
    (crc32fast::hash(payload) == crc).then_some(payload)
}

/// Binary form of a result: only the outputs of `mask`, in the order forces, tangent (row-major), secant.
fn encode_result(r: &StiffnessResult, mask: u8) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(78 * 8);
    let mut push = |vals: &[f64]| {
        for v in vals {
            out.extend_from_slice(&v.to_le_bytes());
        }
    };
    if mask & 1 != 0 {
        push(r.forces.as_ref()?);
    }
    if mask & 2 != 0 {
        push(r.tangent.as_ref()?.as_flattened());
    }
    if mask & 4 != 0 {
        push(r.secant.as_ref()?.as_flattened());
    }
    Some(out)
}

fn decode_result(bytes: &[u8], mask: u8) -> Option<StiffnessResult> {
    let n =
        6 * (mask & 1) as usize + 36 * ((mask >> 1) & 1) as usize + 36 * ((mask >> 2) & 1) as usize;
    if bytes.len() != 8 * n {
        return None;
    }
    let mut vals = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")));
    let mat = |vals: &mut dyn Iterator<Item = f64>| {
        let mut m = [[0.0; 6]; 6];
        for row in m.iter_mut() {
            for v in row.iter_mut() {
                *v = vals.next().expect("length checked");
            }
        }
        m
    };
    let mut r = StiffnessResult::default();
    if mask & 1 != 0 {
        let mut f = [0.0; 6];
        for v in f.iter_mut() {
            *v = vals.next().expect("length checked");
        }
        r.forces = Some(f);
    }
    if mask & 2 != 0 {
        r.tangent = Some(mat(&mut vals));
    }
    if mask & 4 != 0 {
        r.secant = Some(mat(&mut vals));
    }
    Some(r)
}

/// The persistent cache. Cheap to share behind an `Arc`; all methods take `&self`.
pub struct Cache {
    db: sled::Db,
    requests: sled::Tree,
    sections: sled::Tree,
    laws: sled::Tree,
    strains: sled::Tree,
    strain_atime: sled::Tree,
    strain_lru: sled::Tree,
    config: CacheConfig,
    /// Bytes (keys + values) of the strain-state entries.
    strain_bytes: AtomicU64,
    tick: AtomicU64,
    corrupt: AtomicU64,
    evictions: AtomicU64,
    /// Serializes the LRU bookkeeping (bump, insert, evict) so that the size account stays exact.
    lru_lock: Mutex<()>,
}

impl Cache {
    /// Open (or create) the cache in `dir`. A database left by a killed process is recovered by sled.
    ///
    /// Never panics: a panic inside sled while it reads a damaged database (it has some) is caught and
    /// reported as [`CacheError::Damaged`], without its message or backtrace on stderr. A lock held by
    /// another process is [`CacheError::Locked`]; any other failure to open or to scan the database is
    /// [`CacheError::Damaged`].
    pub fn open(dir: &Path, config: CacheConfig) -> Result<Cache, CacheError> {
        if dir.exists() && !dir.is_dir() {
            return Err(CacheError::Damaged {
                dir: dir.to_path_buf(),
                cause: DamageCause::NotADirectory,
            });
        }
        match quiet_catch_unwind(|| Self::open_inner(dir, config)) {
            Ok(Ok(c)) => Ok(c),
            Ok(Err(e)) if is_lock_error(&e) => Err(CacheError::Locked {
                dir: dir.to_path_buf(),
                source: e,
            }),
            Ok(Err(e)) => Err(CacheError::Damaged {
                dir: dir.to_path_buf(),
                cause: DamageCause::Sled(e),
            }),
            Err(msg) => Err(CacheError::Damaged {
                dir: dir.to_path_buf(),
                cause: DamageCause::Panic(msg),
            }),
        }
    }

    /// [`Cache::open`], and on a damaged store what `policy` says: [`OnDamage::SetAside`] renames `dir` to
    /// `<dir>.damaged-<unix seconds>` and opens an empty cache in `dir` (the new name is returned, for the
    /// log; the damaged store counts as one corrupt entry); [`OnDamage::Refuse`] returns the error. A lock
    /// held by another process is always an error: the store has a live owner and is not damaged.
    pub fn open_or_set_aside(
        dir: &Path,
        config: CacheConfig,
        policy: OnDamage,
    ) -> Result<(Cache, Option<(PathBuf, CacheError)>), CacheError> {
        match Self::open(dir, config.clone()) {
            Ok(c) => Ok((c, None)),
            Err(e @ CacheError::Damaged { .. }) if policy == OnDamage::SetAside => {
                let aside = set_aside(dir)?;
                let c = Self::open(dir, config)?;
                // The store as a whole is the entry that could not be read: counted once.
                c.corrupt.fetch_add(1, Ordering::Relaxed);
                Ok((c, Some((aside, e))))
            }
            Err(e) => Err(e),
        }
    }

    fn open_inner(dir: &Path, config: CacheConfig) -> Result<Cache, sled::Error> {
        // sled's background flusher keeps a closed database's file lock for up to one flush period, so a
        // cache reopened right after a shutdown (a restart in the same process, or a process still exiting)
        // waits for the lock, bounded, instead of failing.
        let open = || {
            sled::Config::new()
                .path(dir)
                .flush_every_ms(Some(200))
                .open()
        };
        let mut attempt = 0;
        let db = loop {
            match open() {
                Err(e) if is_lock_error(&e) && attempt < 60 => {
                    attempt += 1;
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
                other => break other?,
            }
        };
        let mut corrupt = 0;
        let (strains, strain_lru, bytes, tick) = match scan_strains(&db) {
            Ok(v) => v,
            Err(e) => {
                // A damaged page among the strain states: they are only a speed-up, so drop all three
                // strain trees and keep the sections. If even that fails, the store is damaged as a whole.
                corrupt += 1;
                tracing::warn!(
                    error = %e,
                    "strain-state cache unreadable: dropped, states will be recomputed"
                );
                for t in [TREE_STRAINS, TREE_STRAIN_ATIME, TREE_STRAIN_LRU] {
                    db.drop_tree(t)?;
                }
                scan_strains(&db)?
            }
        };
        let cache = Cache {
            requests: db.open_tree(TREE_REQUESTS)?,
            sections: db.open_tree(TREE_SECTIONS)?,
            laws: db.open_tree(TREE_LAWS)?,
            strain_atime: db.open_tree(TREE_STRAIN_ATIME)?,
            strains,
            strain_lru,
            db,
            config,
            strain_bytes: AtomicU64::new(bytes),
            tick: AtomicU64::new(tick),
            corrupt: AtomicU64::new(corrupt),
            evictions: AtomicU64::new(0),
            lru_lock: Mutex::new(()),
        };
        Ok(cache)
    }

    /// An entry that could not be read (sled reported corruption or an I/O error for it, or our checksum,
    /// format or decoding rejected it): counted, logged, and from then on treated as a miss.
    fn unreadable(&self, tree: &str, why: &dyn std::fmt::Display) {
        self.corrupt.fetch_add(1, Ordering::Relaxed);
        tracing::warn!(tree, error = %why, "cache entry unreadable: dropped, it will be recomputed");
    }

    /// The outcome of a write that only speeds things up (the value can be recomputed): sled's corruption
    /// of the page the key lives on is counted and logged and the value is simply not stored; any other
    /// error (disk full, I/O) is returned.
    fn best_effort<T>(&self, tree: &str, r: sled::Result<T>) -> Result<Option<T>, CacheError> {
        match r {
            Ok(v) => Ok(Some(v)),
            Err(e @ sled::Error::Corruption { .. }) => {
                self.corrupt.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(tree, error = %e, "cache write hit a corrupt page: value not stored");
                Ok(None)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Corrupt entries detected (and dropped) since this process opened the cache.
    pub fn corrupt_entries(&self) -> u64 {
        self.corrupt.load(Ordering::Relaxed)
    }

    /// Strain-state entries evicted since this process opened the cache.
    pub fn evictions(&self) -> u64 {
        self.evictions.load(Ordering::Relaxed)
    }

    /// Current bytes (keys + values) of the strain-state entries.
    pub fn strain_bytes(&self) -> u64 {
        self.strain_bytes.load(Ordering::Relaxed)
    }

    /// Number of strain-state entries (a full scan: for tests and diagnostics).
    pub fn strain_entries(&self) -> usize {
        self.strains.len()
    }

    /// Read a sealed value; one that cannot be read or fails its check is counted, removed and reported as
    /// a miss.
    fn get_sealed(
        &self,
        tree: &sled::Tree,
        name: &str,
        key: &[u8],
    ) -> Result<Option<sled::IVec>, CacheError> {
        let v = match tree.get(key) {
            Ok(None) => return Ok(None),
            Ok(Some(v)) => v,
            Err(e) => {
                self.unreadable(name, &e);
                // The removal may hit the same damaged page; the entry stays a miss either way.
                let _ = tree.remove(key);
                return Ok(None);
            }
        };
        if unseal(&v).is_some() {
            return Ok(Some(v));
        }
        self.unreadable(name, &"checksum or format mismatch");
        self.best_effort(name, tree.remove(key))?;
        Ok(None)
    }

    /// The stored API answer `{ "section_id", "properties" }` of a section (JSON bytes).
    pub fn get_section(&self, id: &str) -> Result<Option<Vec<u8>>, CacheError> {
        Ok(self
            .get_sealed(&self.sections, TREE_SECTIONS, id.as_bytes())?
            .map(|v| v[HEADER..].to_vec()))
    }

    /// The stored `/law` answer of a section (JSON bytes).
    pub fn get_law(&self, id: &str) -> Result<Option<Vec<u8>>, CacheError> {
        Ok(self
            .get_sealed(&self.laws, TREE_LAWS, id.as_bytes())?
            .map(|v| v[HEADER..].to_vec()))
    }

    /// Store the `/law` answer of a section (not flushed: it can be rebuilt from the stored request).
    pub fn put_law(&self, id: &str, answer_json: &[u8]) -> Result<(), CacheError> {
        self.best_effort(
            TREE_LAWS,
            self.laws.insert(id.as_bytes(), seal(answer_json)),
        )?;
        Ok(())
    }

    /// The canonical request a section was analysed from. A stored value that no longer parses (written by
    /// an incompatible build) is treated like a corrupt one.
    pub fn get_request(&self, id: &str) -> Result<Option<SectionRequest>, CacheError> {
        let Some(v) = self.get_sealed(&self.requests, TREE_REQUESTS, id.as_bytes())? else {
            return Ok(None);
        };
        match serde_json::from_slice(&v[HEADER..]) {
            Ok(r) => Ok(Some(r)),
            Err(e) => {
                self.unreadable(TREE_REQUESTS, &e);
                self.best_effort(TREE_REQUESTS, self.requests.remove(id.as_bytes()))?;
                Ok(None)
            }
        }
    }

    /// Store a new section (request and answer) and flush it to disk before returning, so that an answer
    /// given after this call survives a crash. The one exception: when sled reports the page the id lives
    /// on as corrupt, the section is not stored (counted and logged) and the answer is served all the same;
    /// a later request analyses it again.
    pub fn put_section(
        &self,
        id: &str,
        request: &SectionRequest,
        answer_json: &[u8],
    ) -> Result<(), CacheError> {
        let req = serde_json::to_vec(request)?;
        if self
            .best_effort(
                TREE_REQUESTS,
                self.requests.insert(id.as_bytes(), seal(&req)),
            )?
            .is_some()
        {
            self.best_effort(
                TREE_SECTIONS,
                self.sections.insert(id.as_bytes(), seal(answer_json)),
            )?;
        }
        self.db.flush()?;
        Ok(())
    }

    /// Look up strain states; `None` where the state is not cached (or was corrupt and has been dropped).
    /// Hits move to the recent end of the LRU order.
    pub fn get_strains(
        &self,
        id: &str,
        model: LawModel,
        outputs: &[LawOutput],
        strains: &[Vec6],
    ) -> Result<Vec<Option<StiffnessResult>>, CacheError> {
        let mask = output_mask(outputs);
        let mut out = Vec::with_capacity(strains.len());
        let mut hits = Vec::new();
        for e in strains {
            let key = strain_key(id, model, mask, e);
            let found = match self.strains.get(&key) {
                Ok(None) => None,
                Ok(Some(v)) => match unseal(&v).and_then(|p| decode_result(p, mask)) {
                    Some(r) => Some(r),
                    None => {
                        self.unreadable(TREE_STRAINS, &"checksum or format mismatch");
                        // A failed removal leaves an entry that keeps failing its check: still a miss.
                        let _ = self.remove_strain(&key);
                        None
                    }
                },
                Err(e) => {
                    self.unreadable(TREE_STRAINS, &e);
                    let _ = self.remove_strain(&key);
                    None
                }
            };
            if found.is_some() {
                hits.push(key);
            }
            out.push(found);
        }
        if !hits.is_empty() {
            let _g = self.lru_lock.lock().unwrap_or_else(|p| p.into_inner());
            for key in hits {
                // The recency order is bookkeeping: a damaged page there must not fail the lookup.
                if let Err(e) = self.touch(&key) {
                    self.best_effort(TREE_STRAIN_LRU, Err::<(), _>(e))?;
                }
            }
        }
        Ok(out)
    }

    /// Move `key` to the recent end of the LRU order (caller holds `lru_lock`).
    fn touch(&self, key: &[u8]) -> sled::Result<()> {
        let t = self.tick.fetch_add(1, Ordering::Relaxed);
        if let Some(old) = self.strain_atime.insert(key, &t.to_be_bytes())? {
            self.strain_lru.remove(lru_key(&old, key))?;
        }
        self.strain_lru
            .insert(lru_key(&t.to_be_bytes(), key), &[])?;
        Ok(())
    }

    fn remove_strain(&self, key: &[u8]) -> Result<(), CacheError> {
        let _g = self.lru_lock.lock().unwrap_or_else(|p| p.into_inner());
        self.remove_strain_locked(key)
    }

    fn remove_strain_locked(&self, key: &[u8]) -> Result<(), CacheError> {
        if let Some(v) = self.strains.remove(key)? {
            self.strain_bytes
                .fetch_sub((key.len() + v.len()) as u64, Ordering::Relaxed);
        }
        if let Some(old) = self.strain_atime.remove(key)? {
            self.strain_lru.remove(lru_key(&old, key))?;
        }
        Ok(())
    }

    /// Store computed strain states (results in the order of `strains`), then evict the least recently used
    /// entries beyond the size bound. Not flushed: a lost strain entry is only recomputed.
    pub fn put_strains(
        &self,
        id: &str,
        model: LawModel,
        outputs: &[LawOutput],
        strains: &[Vec6],
        results: &[StiffnessResult],
    ) -> Result<(), CacheError> {
        let mask = output_mask(outputs);
        let _g = self.lru_lock.lock().unwrap_or_else(|p| p.into_inner());
        for (e, r) in strains.iter().zip(results) {
            let Some(payload) = encode_result(r, mask) else {
                continue;
            };
            let key = strain_key(id, model, mask, e);
            let value = seal(&payload);
            let added = (key.len() + value.len()) as u64;
            match self.best_effort(TREE_STRAINS, self.strains.insert(&key, value))? {
                None => continue,
                Some(Some(old)) => {
                    self.strain_bytes
                        .fetch_sub((key.len() + old.len()) as u64, Ordering::Relaxed);
                }
                Some(None) => {}
            }
            self.strain_bytes.fetch_add(added, Ordering::Relaxed);
            if let Err(e) = self.touch(&key) {
                self.best_effort(TREE_STRAIN_LRU, Err::<(), _>(e))?;
            }
        }
        self.evict_locked()
    }

    fn evict_locked(&self) -> Result<(), CacheError> {
        let max = self.config.max_strain_bytes;
        if self.strain_bytes.load(Ordering::Relaxed) <= max {
            return Ok(());
        }
        let target = max - max / 10;
        while self.strain_bytes.load(Ordering::Relaxed) > target {
            // A damaged recency tree stops the eviction round (the bound is enforced again on the next
            // write) instead of failing the write.
            let Some(Some((lk, _))) =
                self.best_effort(TREE_STRAIN_LRU, self.strain_lru.pop_min())?
            else {
                break;
            };
            let key = &lk[8..];
            if let Some(v) = self.strains.remove(key)? {
                self.strain_bytes
                    .fetch_sub((key.len() + v.len()) as u64, Ordering::Relaxed);
                self.evictions.fetch_add(1, Ordering::Relaxed);
            }
            self.strain_atime.remove(key)?;
        }
        Ok(())
    }

    /// Flush everything to disk (on shutdown).
    pub fn flush(&self) -> Result<(), CacheError> {
        self.db.flush()?;
        Ok(())
    }
}

fn lru_key(tick: &[u8], key: &[u8]) -> Vec<u8> {
    let mut k = Vec::with_capacity(tick.len() + key.len());
    k.extend_from_slice(tick);
    k.extend_from_slice(key);
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("vamflex-cache-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn result(e: &Vec6) -> StiffnessResult {
        // Any injective function of e will do: the cache must hand back exactly what was stored.
        let mut t = [[0.0; 6]; 6];
        t[0][0] = e[0] * 3.0;
        t[5][5] = e[5];
        StiffnessResult {
            forces: Some(*e),
            tangent: Some(t),
            secant: None,
        }
    }

    const OUT: [LawOutput; 2] = [LawOutput::Forces, LawOutput::Tangent];

    #[test]
    fn a_store_that_cannot_be_opened_is_set_aside_or_refused() {
        let dir = tmp("damaged");
        {
            let c = Cache::open(&dir, CacheConfig::default()).unwrap();
            c.flush().unwrap();
        }
        // A configuration file of zeros: sled cannot read it.
        let conf = dir.join("conf");
        let n = std::fs::metadata(&conf).unwrap().len() as usize;
        std::fs::write(&conf, vec![0u8; n]).unwrap();
        let refused = Cache::open_or_set_aside(&dir, CacheConfig::default(), OnDamage::Refuse);
        assert!(
            matches!(refused, Err(CacheError::Damaged { .. })),
            "{:?}",
            refused.err()
        );
        assert!(dir.exists(), "refuse leaves the store where it is");
        let (c, aside) =
            Cache::open_or_set_aside(&dir, CacheConfig::default(), OnDamage::SetAside).unwrap();
        let (moved, why) = aside.expect("set aside");
        assert!(matches!(why, CacheError::Damaged { .. }));
        assert!(moved
            .file_name()
            .unwrap()
            .to_string_lossy()
            .contains(".damaged-"));
        assert_eq!(std::fs::read(moved.join("conf")).unwrap(), vec![0u8; n]);
        assert_eq!(c.corrupt_entries(), 1);
        assert_eq!(c.get_section("x").unwrap(), None);
        drop(c);
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(&moved);
    }

    #[test]
    fn a_file_where_the_cache_directory_belongs_is_damage() {
        let dir = tmp("file");
        std::fs::write(&dir, b"x").unwrap();
        assert!(matches!(
            Cache::open(&dir, CacheConfig::default()),
            Err(CacheError::Damaged {
                cause: DamageCause::NotADirectory,
                ..
            })
        ));
        let _ = std::fs::remove_file(&dir);
    }

    #[test]
    fn panics_become_errors_with_their_message() {
        assert_eq!(quiet_catch_unwind(|| 3), Ok(3));
        assert_eq!(
            quiet_catch_unwind(|| -> () { panic!("tried to serialize {}", "x") }),
            Err("tried to serialize x".to_string())
        );
        assert_eq!(
            quiet_catch_unwind(|| -> () { panic!("static") }),
            Err("static".to_string())
        );
    }

    #[test]
    fn seal_detects_any_single_flipped_byte() {
        let sealed = seal(b"{\"area\":1.0e-4}");
        assert!(unseal(&sealed).is_some());
        for i in 0..sealed.len() {
            let mut bad = sealed.clone();
            bad[i] ^= 0x10;
            assert!(unseal(&bad).is_none(), "flip at byte {i} not detected");
        }
    }

    #[test]
    fn section_ids_change_with_any_input_bit_and_with_the_solver_version() {
        let mesh: shared::Mesh = serde_json::from_str(
            r#"{ "nodes": [[0,0],[1,0],[0,1]], "elements": [ { "nodes": [0,1,2], "material": "m" } ],
                 "materials": { "m": { "kind": "isotropic", "E": 2.0e11, "nu": 0.3, "rho": 7800 } } }"#,
        )
        .unwrap();
        let o = SectionOptions::default();
        let id = section_id(&mesh, &o).unwrap();
        assert_eq!(id.len(), 64);
        assert_eq!(id, section_id(&mesh.clone(), &o).unwrap());
        assert_ne!(
            id,
            section_id_for_version(&mesh, &o, "another-solver").unwrap()
        );
        let mut m2 = mesh.clone();
        m2.nodes[1][0] = f64::from_bits(1.0f64.to_bits() + 1);
        assert_ne!(id, section_id(&m2, &o).unwrap());
        let mut m3 = mesh.clone();
        m3.elements[0].theta3_deg = 45.0;
        assert_ne!(id, section_id(&m3, &o).unwrap());
    }

    #[test]
    fn strain_keys_use_exact_bits() {
        let id = "ab";
        let a = strain_key(id, LawModel::Trapeze, 1, &[0.0; 6]);
        let b = strain_key(id, LawModel::Trapeze, 1, &[-0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let c = strain_key(id, LawModel::Exact, 1, &[0.0; 6]);
        let x = 1e-3f64;
        let d = strain_key(id, LawModel::Trapeze, 1, &[x, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let e = strain_key(
            id,
            LawModel::Trapeze,
            1,
            &[f64::from_bits(x.to_bits() + 1), 0.0, 0.0, 0.0, 0.0, 0.0],
        );
        assert_ne!(a, b);
        assert_ne!(a, c);
        assert_ne!(d, e);
    }

    #[test]
    fn strain_round_trip_corruption_and_persistence() {
        let dir = tmp("strains");
        let states: Vec<Vec6> = (0..10)
            .map(|i| [i as f64 * 1e-4, 0.0, 0.0, 0.0, 0.0, -1e-3])
            .collect();
        {
            let c = Cache::open(&dir, CacheConfig::default()).unwrap();
            let results: Vec<_> = states.iter().map(result).collect();
            c.put_strains("s1", LawModel::Exact, &OUT, &states, &results)
                .unwrap();
            let got = c.get_strains("s1", LawModel::Exact, &OUT, &states).unwrap();
            for (g, e) in got.iter().zip(&states) {
                assert_eq!(g.as_ref(), Some(&result(e)));
            }
            // Another model or another set of outputs is another entry.
            let other = c
                .get_strains("s1", LawModel::Trapeze, &OUT, &states)
                .unwrap();
            assert!(other.iter().all(Option::is_none));
            let forces_only = c
                .get_strains("s1", LawModel::Exact, &[LawOutput::Forces], &states)
                .unwrap();
            assert!(forces_only.iter().all(Option::is_none));
            // Flip one byte of one stored value: detected, dropped, reported as a miss, never served.
            let key = strain_key("s1", LawModel::Exact, output_mask(&OUT), &states[3]);
            let tree = c.db.open_tree(TREE_STRAINS).unwrap();
            let mut v = tree.get(&key).unwrap().unwrap().to_vec();
            v[HEADER + 5] ^= 0x01;
            tree.insert(&key, v).unwrap();
            let got = c.get_strains("s1", LawModel::Exact, &OUT, &states).unwrap();
            assert!(got[3].is_none());
            assert_eq!(got.iter().filter(|g| g.is_some()).count(), 9);
            assert_eq!(c.corrupt_entries(), 1);
            assert!(tree.get(&key).unwrap().is_none());
        }
        // Reopen: the 9 good entries are still there, and the size account is rebuilt from disk.
        let c = Cache::open(&dir, CacheConfig::default()).unwrap();
        let got = c.get_strains("s1", LawModel::Exact, &OUT, &states).unwrap();
        assert_eq!(got.iter().filter(|g| g.is_some()).count(), 9);
        assert!(c.strain_bytes() > 0);
        drop(c);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn lru_eviction_keeps_recently_used_states() {
        let dir = tmp("lru");
        let one = (strain_key(&"x".repeat(64), LawModel::Exact, 3, &[0.0; 6]).len()
            + HEADER
            + 42 * 8) as u64;
        // Room for 100 entries; evict down to 90.
        let c = Cache::open(
            &dir,
            CacheConfig {
                max_strain_bytes: 100 * one,
            },
        )
        .unwrap();
        let id = "x".repeat(64);
        let state = |i: usize| -> Vec6 { [i as f64, 0.0, 0.0, 0.0, 0.0, 0.0] };
        let first: Vec<Vec6> = (0..50).map(state).collect();
        let res: Vec<_> = first.iter().map(result).collect();
        c.put_strains(&id, LawModel::Exact, &OUT, &first, &res)
            .unwrap();
        let second: Vec<Vec6> = (50..100).map(state).collect();
        let res: Vec<_> = second.iter().map(result).collect();
        c.put_strains(&id, LawModel::Exact, &OUT, &second, &res)
            .unwrap();
        assert_eq!(c.evictions(), 0);
        // Use states 0..10 again: they become the most recent.
        let recent: Vec<Vec6> = (0..10).map(state).collect();
        assert!(c
            .get_strains(&id, LawModel::Exact, &OUT, &recent)
            .unwrap()
            .iter()
            .all(Option::is_some));
        // One more entry crosses the bound: evict to 90 % = 90 entries, i.e. 11 of the oldest.
        let extra = [state(100)];
        c.put_strains(&id, LawModel::Exact, &OUT, &extra, &[result(&extra[0])])
            .unwrap();
        assert_eq!(c.evictions(), 11);
        assert_eq!(c.strain_entries(), 90);
        assert!(c.strain_bytes() <= 90 * one);
        let all: Vec<Vec6> = (0..101).map(state).collect();
        let got = c.get_strains(&id, LawModel::Exact, &OUT, &all).unwrap();
        // The touched 0..10 and the newest survive; the oldest untouched (10..21) are gone.
        assert!(got[..10].iter().all(Option::is_some));
        assert!(got[10..21].iter().all(Option::is_none));
        assert!(got[21..].iter().all(Option::is_some));
        drop(c);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
