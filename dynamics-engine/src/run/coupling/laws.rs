//! The nonlinear laws of the `outer` coupling: the predicted correction that decides which bars need them
//! ([`predicted_correction`], with [`QueriedForces`] when the source serves no closed form) and the frozen
//! secant of every Gauss point ([`frozen_laws`]: `f = S_NL(e_k(g, t)) · e`, `S_NL` queried in one batch per
//! section at the previous pass's strains, interpolated linearly in time, read at the law clock's time).
use super::super::error::RunError;
use super::history::{History, MAX_TIME_SAMPLES};
use crate::elements::{SecantAt, TimedLaw};
use crate::integrators::{FeedEnd, StepFeed, StrainRow};
use crate::model::{M6, V6};
use crate::section_source::SectionSource;
use shared::matrix::{mat6_to_na, vec6_from_na};
use shared::{LawModel, LawOutput};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use vamflex_law::ConstitutiveLaw;

/// Predicted relative nonlinear correction of one body over a history: per group `G` (force strains,
/// curvatures), `max |f(e) − K6 e|_G / max |K6 e|_G` over every state `e` of `hist`, the largest of the two;
/// `forces` is the nonlinear law's `f(e)` (the closed-form law, or [`QueriedForces`]).
pub(super) fn predicted_correction(forces: impl Fn(&V6) -> V6, k6: &M6, hist: &[Vec<V6>]) -> f64 {
    let (mut d, mut s) = ([0.0f64; 2], [0.0f64; 2]);
    for step in hist {
        for e in step {
            let fl = k6 * e;
            let fn_ = forces(e);
            for c in 0..6 {
                let g = c / 3;
                d[g] = d[g].max((fn_[c] - fl[c]).abs());
                s[g] = s[g].max(fl[c].abs());
            }
        }
    }
    (0..2)
        .filter(|&g| s[g] > 0.0)
        .map(|g| d[g] / s[g])
        .fold(0.0, f64::max)
}

/// The trapeze law of section `id` at `states`, `output` only, in one batch; a failure names the query as
/// `WHAT of section ID`.
fn trapeze_query(
    source: &dyn SectionSource,
    id: &str,
    states: &[shared::Vec6],
    output: LawOutput,
    what: &str,
) -> Result<Vec<shared::api::StiffnessResult>, RunError> {
    source
        .stiffness(id, LawModel::Trapeze, states, &[output])
        .map_err(|source| RunError::Query {
            what: format!("{what} of section {id}"),
            source,
        })
}

/// Trapeze forces at the states of a sampled history, answered by the source in one batch: the prediction
/// of a section whose source serves no closed-form law. Forces only, at those states only (not a law: it
/// has no energy or tangent, and no value elsewhere).
pub(super) struct QueriedForces {
    /// The sampled states, `[time][point]`.
    pub hist: Vec<Vec<V6>>,
    forces: std::collections::HashMap<[u64; 6], V6>,
}

impl QueriedForces {
    /// Query the forces of body `b`'s section `id` at the sampled times of `h`.
    pub fn new(
        source: &dyn SectionSource,
        id: &str,
        h: &History,
        b: usize,
    ) -> Result<Self, RunError> {
        let times = h.sample_times();
        let hist: Vec<Vec<V6>> = times.iter().map(|&t| h.at(b, t)).collect();
        let states: Vec<shared::Vec6> = hist.iter().flatten().map(vec6_from_na).collect();
        let res = trapeze_query(source, id, &states, LawOutput::Forces, "trapeze forces")?;
        let mut forces = std::collections::HashMap::new();
        for (e, r) in states.iter().zip(res) {
            let f = r.forces.ok_or(RunError::MissingOutput("forces"))?;
            forces.insert(e.map(f64::to_bits), shared::matrix::vec6_to_na(&f));
        }
        Ok(QueriedForces { hist, forces })
    }

    /// The forces at `e`, one of the sampled states (NaN at any other state).
    pub fn forces(&self, e: &V6) -> V6 {
        self.forces
            .get(&vec6_from_na(e).map(f64::to_bits))
            .copied()
            .unwrap_or_else(|| V6::repeat(f64::NAN))
    }
}

/// One sample time of a body's queried secants: the time (s) and the secant of every Gauss point.
struct Sample {
    t: f64,
    secants: Box<[M6]>,
}

/// The queried secants of one body's Gauss points at the sample times, in time order: a step reads every
/// point at the same two samples, which lie together. Complete when frozen at a finished pass; filled
/// sample by sample by a [`SecantStream`] when the pass it is frozen at still runs (the pipeline,
/// docs/theory/coupling.md §3): `len` samples are published, and a read past the last one asks the
/// stream for more.
struct SecantTable {
    samples: Box<[OnceLock<Sample>]>,
    len: AtomicUsize,
    complete: AtomicBool,
}

impl SecantTable {
    fn complete(samples: Vec<Sample>) -> Self {
        let n = samples.len();
        SecantTable {
            samples: samples.into_iter().map(OnceLock::from).collect(),
            len: AtomicUsize::new(n),
            complete: AtomicBool::new(true),
        }
    }

    fn growing(capacity: usize) -> Self {
        SecantTable {
            samples: (0..capacity).map(|_| OnceLock::new()).collect(),
            len: AtomicUsize::new(0),
            complete: AtomicBool::new(false),
        }
    }

    /// Publishes the next sample (only the stream's one filler calls it); false when full.
    fn push(&self, s: Sample) -> bool {
        let n = self.len.load(Ordering::Acquire);
        match self.samples.get(n) {
            Some(slot) if slot.set(s).is_ok() => {
                self.len.store(n + 1, Ordering::Release);
                true
            }
            _ => false,
        }
    }

    /// Published sample `k` (`k < len`).
    fn sample(&self, k: usize) -> &Sample {
        self.samples[k].get().expect("published samples are set")
    }
}

/// The `outer` law of Gauss point `point` of a [`SecantTable`]: `f = S(t) e`, `S` interpolated
/// linearly in time between the queried secants, at the time `t` the integrator passes.
struct FrozenSecant {
    table: Arc<SecantTable>,
    point: usize,
    /// What fills the table while the previous pass runs (None: the table is complete).
    stream: Option<Arc<SecantStream>>,
}

impl FrozenSecant {
    fn s(&self, t: f64) -> M6 {
        let tb = self.table.as_ref();
        let mut n = tb.len.load(Ordering::Acquire);
        let bracketed = |n: usize| n > 0 && tb.sample(n - 1).t >= t;
        if !tb.complete.load(Ordering::Acquire) && !bracketed(n) {
            if let Some(st) = &self.stream {
                st.fill_through(t);
            }
            n = tb.len.load(Ordering::Acquire);
        }
        if n == 0 {
            // only a stream that was abandoned before its first sample (its pass is discarded)
            return M6::repeat(f64::NAN);
        }
        let at = |k: usize| tb.sample(k).secants[self.point];
        let time = |k: usize| tb.sample(k).t;
        // the first published sample at or after t (as `partition_point` over the times)
        let (mut lo, mut hi) = (0, n);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if time(mid) < t {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let k = lo;
        if k == 0 {
            return at(0);
        }
        if k >= n {
            return at(n - 1);
        }
        let (t0, t1) = (time(k - 1), time(k));
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        at(k - 1) * (1.0 - w) + at(k) * w
    }
}

impl TimedLaw for FrozenSecant {
    fn energy_at(&self, e: &V6, t: f64) -> f64 {
        SecantAt { s: self.s(t) }.energy(e)
    }
    fn forces_at(&self, e: &V6, t: f64) -> V6 {
        SecantAt { s: self.s(t) }.forces(e)
    }
    fn tangent_at(&self, e: &V6, t: f64) -> M6 {
        SecantAt { s: self.s(t) }.tangent(e)
    }
    fn secant_at(&self, t: f64) -> Option<M6> {
        Some(self.s(t))
    }
}

/// The per-point laws of one body, reading `table`.
fn point_laws(
    table: Arc<SecantTable>,
    points: usize,
    stream: Option<&Arc<SecantStream>>,
) -> Vec<Arc<dyn TimedLaw>> {
    (0..points)
        .map(|point| {
            Arc::new(FrozenSecant {
                table: table.clone(),
                point,
                stream: stream.cloned(),
            }) as Arc<dyn TimedLaw>
        })
        .collect()
}

/// The secants of one section's distinct states, queried once each (bit-identical states are sent
/// once): `slot` of a state's bits is its index in `secants`.
#[derive(Default)]
struct Queried {
    slot: HashMap<[u64; 6], usize>,
    secants: Vec<M6>,
}

impl Queried {
    /// The slots of `states`, querying the states not seen before in one batch (none if all were).
    fn slots(
        &mut self,
        source: &dyn SectionSource,
        id: &str,
        states: impl Iterator<Item = V6>,
    ) -> Result<Vec<usize>, RunError> {
        let mut fresh: Vec<shared::Vec6> = Vec::new();
        let first = self.secants.len();
        let slots = states
            .map(|e| {
                let w = vec6_from_na(&e);
                *self.slot.entry(w.map(f64::to_bits)).or_insert_with(|| {
                    fresh.push(w);
                    first + fresh.len() - 1
                })
            })
            .collect();
        if !fresh.is_empty() {
            let res = trapeze_query(source, id, &fresh, LawOutput::Secant, "secant query")?;
            for r in res {
                let s = r.secant.as_ref().ok_or(RunError::MissingOutput("secant"))?;
                self.secants.push(mat6_to_na(s));
            }
        }
        Ok(slots)
    }
}

/// The frozen point laws of the bodies `bodies` that share the section `id`, from one batched secant query
/// at the sampled times of `hist` (bit-identical states are sent once). Returns the laws per body (in the
/// order of `bodies`) and the number of states sent.
#[allow(clippy::type_complexity)]
pub(super) fn frozen_laws(
    source: &dyn SectionSource,
    id: &str,
    hist: &History,
    bodies: &[usize],
) -> Result<(Vec<Vec<Arc<dyn TimedLaw>>>, usize), RunError> {
    let times = hist.sample_times();
    let mut queried = Queried::default();
    let rows: Vec<Vec<Vec<V6>>> = bodies
        .iter()
        .map(|&b| times.iter().map(|&t| hist.at(b, t)).collect())
        .collect();
    let slots = queried.slots(source, id, rows.iter().flatten().flatten().copied())?;
    let mut slots = slots.into_iter();
    let mut out = Vec::with_capacity(bodies.len());
    for per_time in &rows {
        let np = per_time.first().map_or(0, |v| v.len());
        let samples = times
            .iter()
            .zip(per_time)
            .map(|(&t, row)| Sample {
                t,
                secants: row
                    .iter()
                    .map(|_| queried.secants[slots.next().expect("one slot per state")])
                    .collect(),
            })
            .collect();
        out.push(point_laws(
            Arc::new(SecantTable::complete(samples)),
            np,
            None,
        ));
    }
    Ok((out, queried.secants.len()))
}

/// The frozen secants of the next pass filled while the pass they are frozen at still runs (the
/// pipeline, docs/theory/coupling.md §3): each sample is that pass's published state, queried when a law
/// first reads past the last sample so far. The samples, the states sent and the secants are those
/// [`frozen_laws`] makes from the finished pass as long as it records at most [`MAX_TIME_SAMPLES`]
/// times; past that (the finished pass would be thinned) or when the feed is abandoned, the stream is
/// `starved` and [`SecantStream::finish`] says so (the pipeline lets no pass follow a pass of more
/// times, and discards a follower whose feed it abandons).
pub(super) struct SecantStream {
    source: Arc<dyn SectionSource>,
    feed: Arc<StepFeed>,
    state: Mutex<StreamState>,
}

/// One section's part of a [`SecantStream`]: its id, its bodies (index, table) and the states queried
/// so far.
struct GroupFill {
    id: String,
    members: Vec<(usize, Arc<SecantTable>)>,
    queried: Queried,
}

struct StreamState {
    groups: Vec<GroupFill>,
    /// Rows taken from the feed, and the last one (the blend's earlier end).
    taken: usize,
    last: Option<StrainRow>,
    starved: bool,
    error: Option<RunError>,
}

impl SecantStream {
    /// A stream over `feed` for the groups `(section id, bodies)`; returns it and each group's laws per
    /// body (as [`frozen_laws`]), with `points[b]` Gauss points for body `b`.
    #[allow(clippy::type_complexity)]
    pub fn new(
        source: Arc<dyn SectionSource>,
        feed: Arc<StepFeed>,
        groups: &[(String, Vec<usize>)],
        points: &[usize],
    ) -> (Arc<Self>, Vec<Vec<Vec<Arc<dyn TimedLaw>>>>) {
        let tables: Vec<Vec<(usize, Arc<SecantTable>)>> = groups
            .iter()
            .map(|(_, bodies)| {
                bodies
                    .iter()
                    .map(|&b| (b, Arc::new(SecantTable::growing(MAX_TIME_SAMPLES))))
                    .collect()
            })
            .collect();
        let stream = Arc::new(SecantStream {
            source,
            feed,
            state: Mutex::new(StreamState {
                groups: groups
                    .iter()
                    .zip(&tables)
                    .map(|((id, _), t)| GroupFill {
                        id: id.clone(),
                        members: t.clone(),
                        queried: Queried::default(),
                    })
                    .collect(),
                taken: 0,
                last: None,
                starved: false,
                error: None,
            }),
        });
        let laws = tables
            .into_iter()
            .map(|members| {
                members
                    .into_iter()
                    .map(|(b, table)| point_laws(table, points[b], Some(&stream)))
                    .collect()
            })
            .collect();
        (stream, laws)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, StreamState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Publishes samples until one at or after `t` is published, the pass it follows has ended (then
    /// every table is complete), or the stream is starved.
    fn fill_through(&self, t: f64) {
        let mut st = self.lock();
        let st = &mut *st;
        if st.starved || st.error.is_some() {
            return;
        }
        let mut rows = Vec::new();
        let end = self.feed.rows_through(t, st.taken, &mut rows);
        for row in rows {
            if st.taken == MAX_TIME_SAMPLES {
                st.starved = true;
                return;
            }
            if let Err(e) = self.push_row(st, &row) {
                st.error = Some(e);
                st.starved = true;
                return;
            }
            st.taken += 1;
            st.last = Some(row);
        }
        match end {
            FeedEnd::Finished => {
                for g in &st.groups {
                    for (_, table) in &g.members {
                        table.complete.store(true, Ordering::Release);
                    }
                }
            }
            FeedEnd::Abandoned => st.starved = true,
            FeedEnd::Open => {}
        }
    }

    /// The sample at `row`'s time: every body's state as [`History::at`] reads it at a recorded time,
    /// its new states queried, its secants published.
    fn push_row(&self, st: &mut StreamState, row: &StrainRow) -> Result<(), RunError> {
        let to_v6 =
            |r: &[[f64; 6]]| -> Vec<V6> { r.iter().map(|e| V6::from_column_slice(e)).collect() };
        for GroupFill {
            id,
            members,
            queried,
        } in &mut st.groups
        {
            let states: Vec<Vec<V6>> = members
                .iter()
                .map(|&(b, _)| {
                    let cur = to_v6(&row.strains[b]);
                    match &st.last {
                        None => cur,
                        Some(prev) => {
                            History::blend(&to_v6(&prev.strains[b]), &cur, prev.t, row.t, row.t)
                        }
                    }
                })
                .collect();
            let slots =
                queried.slots(self.source.as_ref(), id, states.iter().flatten().copied())?;
            let mut slots = slots.into_iter();
            for ((_, table), body) in members.iter().zip(&states) {
                let secants = body
                    .iter()
                    .map(|_| queried.secants[slots.next().expect("one slot per state")])
                    .collect();
                if !table.push(Sample { t: row.t, secants }) {
                    return Err(RunError::MissingOutput("secant sample"));
                }
            }
        }
        Ok(())
    }

    /// After the pass that read the stream: fills the rest (the pass it follows has finished), so that
    /// the states sent are all of that pass's; returns them, or None when the stream starved (the pass
    /// must be run again on the finished pass) and the query's error if one failed.
    pub fn finish(&self) -> Result<Option<usize>, RunError> {
        self.fill_through(f64::INFINITY);
        let mut st = self.lock();
        if let Some(e) = st.error.take() {
            return Err(e);
        }
        Ok((!st.starved).then(|| st.groups.iter().map(|g| g.queried.secants.len()).sum()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elements::law::{ClockedLaw, LawRef};
    use crate::math::autodiff::{DualN, Real};
    use crate::state::LawTimes;

    use crate::math::test_rng::Lcg;

    /// The previous representation of a point's frozen law, its own secants per sample time: the
    /// oracle of the table's.
    struct PerPoint {
        times: Vec<f64>,
        secants: Vec<M6>,
    }

    impl PerPoint {
        fn s(&self, t: f64) -> M6 {
            let ts = &self.times;
            let k = ts.partition_point(|&x| x < t);
            if k == 0 {
                return self.secants[0];
            }
            if k >= ts.len() {
                return self.secants[ts.len() - 1];
            }
            let (t0, t1) = (ts[k - 1], ts[k]);
            let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
            self.secants[k - 1] * (1.0 - w) + self.secants[k] * w
        }
    }

    /// A body of three points at four sample times; its point 1 and that point's own secants.
    fn point_of_a_table(rng: &mut Lcg) -> (FrozenSecant, PerPoint) {
        let times = vec![0.0, 0.1, 0.25, 0.3];
        // not symmetric, so that the tangent's symmetric part differs from the secant
        let secants: Vec<M6> = (0..4 * 3)
            .map(|_| M6::from_fn(|_, _| rng.next() * 1e6))
            .collect();
        let own = PerPoint {
            times: times.clone(),
            secants: (0..4).map(|k| secants[k * 3 + 1]).collect(),
        };
        let samples = times
            .iter()
            .enumerate()
            .map(|(k, &t)| Sample {
                t,
                secants: secants[k * 3..k * 3 + 3].into(),
            })
            .collect();
        let table = Arc::new(SecantTable::complete(samples));
        (
            FrozenSecant {
                table,
                point: 1,
                stream: None,
            },
            own,
        )
    }

    /// A point of a body's secant table reads the bits of its own secants interpolated as before,
    /// before, between, at and after the samples.
    #[test]
    fn secant_table_reads_the_bits_of_the_per_point_secants() {
        let (law, own) = point_of_a_table(&mut Lcg(0x7ab1e));
        for t in [
            -0.1,
            0.0,
            0.03,
            0.1,
            0.1 + 1e-17,
            0.2,
            0.25,
            0.299,
            0.3,
            0.5,
        ] {
            let (a, b) = (law.s(t), own.s(t));
            assert!(
                a.iter()
                    .zip(b.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
                "t = {t}"
            );
        }
    }

    /// The law read through its clocked form gives the bits of the law read at every call (the oracle:
    /// `FrozenSecant`'s own `s(t)` per call), in the residual (f64) and in the tangent (dual numbers,
    /// whose derivative part goes through the law's tangent), along a sequence of clocks as a run makes
    /// them (each step's two law times, then its end time at the commit, which the next step's jump time
    /// equals), and at a time that was not clocked. A stale slot would read another time's secant.
    #[test]
    fn clocked_frozen_secant_reads_the_bits_of_the_law_read_per_call() {
        let mut rng = Lcg(0xc10c);
        let (law, own) = point_of_a_table(&mut rng);
        let own_energy = |e: &V6, t: f64| 0.5 * e.dot(&(own.s(t) * e));
        let none = ClockedLaw::default();
        let unclocked = LawRef::Point(&law, &none);
        let same = |a: f64, b: f64| assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
        let mut clocked = ClockedLaw::default();
        let ends = [-0.1, 0.02, 0.05, 0.12, 0.175, 0.25, 0.3, 0.4];
        for w in ends.windows(2) {
            let (t_i, t_f) = (w[0], w[1]);
            let step = LawTimes {
                jump: t_i,
                main: 0.5 * (t_i + t_f),
            };
            for times in [step, step, LawTimes::at(t_f)] {
                clocked.clock(&law, times);
                let read = LawRef::Point(&law, &clocked);
                for t in [times.jump, times.main, t_i + 0.3 * (t_f - t_i)] {
                    let e: [f64; 6] = std::array::from_fn(|_| rng.next() * 1e-3);
                    let (a, b) = (read.forces(&e, t), unclocked.forces(&e, t));
                    (0..6).for_each(|i| same(a[i], b[i]));
                    let ev = V6::from_column_slice(&e);
                    let (a, b) = (read.forces_f64(&ev, t), law.forces_at(&ev, t));
                    (0..6).for_each(|i| same(a[i], b[i]));
                    same(read.energy(&ev, t), own_energy(&ev, t));
                    let ed: [DualN<3>; 6] = std::array::from_fn(|i| DualN {
                        v: e[i],
                        d: std::array::from_fn(|_| rng.next()),
                    });
                    let (a, b) = (read.forces(&ed, t), unclocked.forces(&ed, t));
                    for i in 0..6 {
                        same(a[i].re(), b[i].re());
                        (0..3).for_each(|l| same(a[i].d[l], b[i].d[l]));
                    }
                }
            }
            // the tangent is the symmetric part of the blend of the two bracketing samples
            let t = step.main;
            if (0.1..=0.25).contains(&t) {
                let w = (t - 0.1) / 0.15;
                let s = own.secants[1] * (1.0 - w) + own.secants[2] * w;
                let k = (s + s.transpose()) * 0.5;
                let got = law.tangent_at(&V6::zeros(), t);
                assert!((got - k).norm() <= 1e-12 * k.norm());
                assert_eq!(got, got.transpose());
            }
        }
    }
}
