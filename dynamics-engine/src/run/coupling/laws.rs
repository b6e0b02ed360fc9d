//! The nonlinear laws of the `outer` coupling: the predicted correction that decides which bars need them
//! ([`predicted_correction`], with [`QueriedForces`] when the source serves no closed form) and the frozen
//! secant of every Gauss point ([`frozen_laws`]: `f = S_NL(e_k(g, t)) · e`, `S_NL` queried in one batch per
//! section at the previous pass's strains, interpolated linearly in time, read at the law clock's time).
use super::super::error::RunError;
use super::history::History;
use crate::elements::TimedLaw;
use crate::model::{M6, V6};
use crate::section_source::SectionSource;
use shared::matrix::{mat6_to_na, vec6_from_na};
use shared::{LawModel, LawOutput};
use std::sync::Arc;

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

/// The `outer` law of one Gauss point: `f = S(t) e`, `S` interpolated linearly in time between the
/// queried secants, at the time `t` the integrator passes.
struct FrozenSecant {
    times: Arc<Vec<f64>>,
    secants: Vec<M6>,
}

impl FrozenSecant {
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

impl TimedLaw for FrozenSecant {
    fn energy_at(&self, e: &V6, t: f64) -> f64 {
        0.5 * e.dot(&(self.s(t) * e))
    }
    fn forces_at(&self, e: &V6, t: f64) -> V6 {
        self.s(t) * e
    }
    fn tangent_at(&self, _e: &V6, t: f64) -> M6 {
        let s = self.s(t);
        (s + s.transpose()) * 0.5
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
    let times = Arc::new(hist.sample_times());
    let mut index: std::collections::HashMap<[u64; 6], usize> = std::collections::HashMap::new();
    let mut states: Vec<shared::Vec6> = Vec::new();
    // slot[body][time][point] -> index into `states`
    let mut slots: Vec<Vec<Vec<usize>>> = Vec::with_capacity(bodies.len());
    for &b in bodies {
        let mut per_time = Vec::with_capacity(times.len());
        for &t in times.iter() {
            let row: Vec<usize> = hist
                .at(b, t)
                .iter()
                .map(|e| {
                    let w = vec6_from_na(e);
                    *index.entry(w.map(f64::to_bits)).or_insert_with(|| {
                        states.push(w);
                        states.len() - 1
                    })
                })
                .collect();
            per_time.push(row);
        }
        slots.push(per_time);
    }
    let res = trapeze_query(source, id, &states, LawOutput::Secant, "secant query")?;
    let secants: Vec<M6> = res
        .iter()
        .map(|r| {
            r.secant
                .as_ref()
                .map(mat6_to_na)
                .ok_or(RunError::MissingOutput("secant"))
        })
        .collect::<Result<_, _>>()?;
    let mut out = Vec::with_capacity(bodies.len());
    for per_time in &slots {
        let np = per_time.first().map_or(0, |v| v.len());
        let laws: Vec<Arc<dyn TimedLaw>> = (0..np)
            .map(|p| {
                Arc::new(FrozenSecant {
                    times: times.clone(),
                    secants: per_time.iter().map(|row| secants[row[p]]).collect(),
                }) as Arc<dyn TimedLaw>
            })
            .collect();
        out.push(laws);
    }
    Ok((out, states.len()))
}
