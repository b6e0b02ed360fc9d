//! The `outer` coupling of a body with sections at stations: every resolved station's secant is queried
//! at the strains of the Gauss points that read that station (those between it and its neighbours), and
//! every Gauss point's frozen law is the blend `(1 − w) S_a(e_g) e + w S_b(e_g) e` of its two stations'
//! secants at its own strain, with the weights of `BeamStations::locate`.
//!
//! Why at the Gauss points' own strains and not at one strain per station (the strain interpolated to the
//! station's `eta`): at the fixed point `S_a(e_g) e_g = f_a(e_g)`, so the converged `outer` law of a point is
//! `(1 − w) f_a(e_g) + w f_b(e_g)`, the `inline` mode's blend; and two identical stations give every point
//! `S(e_g)`, the law of the body with that one section. A secant frozen at one strain per station would
//! apply the station's strain to points far from it and converge to neither.
use super::super::error::RunError;
use super::history::History;
use super::laws::{frozen_laws, predicted_correction, QueriedForces};
use super::sources::StationSet;
use crate::elements::TimedLaw;
use crate::model::{StationLaw, M6, V6};
use crate::section_source::SectionSource;
use std::sync::Arc;
use vamflex_law::LinearLaw;

/// The frozen laws of one station: the points that read it (ascending) and their laws, in that order.
type StationLaws = (Vec<usize>, Vec<Arc<dyn TimedLaw>>);

/// Which stations each Gauss point reads: per point, `(station, weight)` with a positive weight (one or
/// two terms).
fn readers(set: &StationSet, hist: &History, b: usize, length: f64) -> Vec<Vec<(usize, f64)>> {
    hist.s[b]
        .iter()
        .map(|&s| {
            let (k, w) = set.laws.locate(s / length);
            let mut terms = Vec::with_capacity(2);
            if w < 1.0 {
                terms.push((k, 1.0 - w));
            }
            if w > 0.0 {
                terms.push((k + 1, w));
            }
            terms
        })
        .collect()
}

/// The Gauss points (indices into the body's points) that read station `k`.
fn points_of(readers: &[Vec<(usize, f64)>], k: usize) -> Vec<usize> {
    (0..readers.len())
        .filter(|&g| readers[g].iter().any(|&(j, _)| j == k))
        .collect()
}

/// The strain histories of body `b` at the given groups of points, one "body" per group.
fn sub_history(hist: &History, b: usize, groups: &[Vec<usize>]) -> History {
    History {
        t: hist.t.clone(),
        s: groups
            .iter()
            .map(|p| p.iter().map(|&g| hist.s[b][g]).collect())
            .collect(),
        e: groups
            .iter()
            .map(|p| {
                hist.e[b]
                    .iter()
                    .map(|row| p.iter().map(|&g| row[g]).collect())
                    .collect()
            })
            .collect(),
    }
}

/// The predicted nonlinear correction of a body with stations over `hist` (its body `b`, reference length
/// `length`): the largest over its resolved stations of `predicted_correction` of the station's law
/// against its `K6` at the strains of the points that read it.
pub(super) fn predicted(
    set: &StationSet,
    source: &dyn SectionSource,
    hist: &History,
    b: usize,
    length: f64,
) -> Result<f64, RunError> {
    let r = readers(set, hist, b, length);
    let mut worst: f64 = 0.0;
    for (k, id) in set.ids.iter().enumerate() {
        let Some(id) = id else { continue };
        let sub = sub_history(hist, b, &[points_of(&r, k)]);
        let c = match &set.laws.laws[k] {
            StationLaw::Law(t) => predicted_correction(|e| t.forces(e), &set.k6[k], &sub.e[0]),
            // no closed form from this source: its batched forces at a time sample
            StationLaw::Linear(_) => {
                let q = QueriedForces::new(source, id, &sub, 0)?;
                predicted_correction(|e| q.forces(e), &set.k6[k], &q.hist)
            }
        };
        worst = worst.max(c);
    }
    Ok(worst)
}

/// The frozen point laws of a body with stations at the strains of `prev` (module docs), one batched
/// secant query per distinct station section; returns the laws in the order of the body's Gauss points
/// and the number of states sent.
pub(super) fn frozen(
    set: &StationSet,
    source: &dyn SectionSource,
    prev: &History,
    b: usize,
    length: f64,
) -> Result<(Vec<Arc<dyn TimedLaw>>, usize), RunError> {
    let r = readers(set, prev, b, length);
    let n = set.ids.len();
    // per station: the frozen laws of the points that read it, in the order of `points_of`
    let mut laws: Vec<Option<StationLaws>> = vec![None; n];
    let mut queried = 0;
    let mut done = vec![false; n];
    for k in 0..n {
        let Some(id) = &set.ids[k] else { continue };
        if done[k] {
            continue;
        }
        // stations with the same section share one query
        let members: Vec<usize> = (k..n)
            .filter(|&j| set.ids[j].as_deref() == Some(id.as_str()))
            .collect();
        let groups: Vec<Vec<usize>> = members.iter().map(|&j| points_of(&r, j)).collect();
        let sub = sub_history(prev, b, &groups);
        let idx: Vec<usize> = (0..members.len()).collect();
        let (per, q) = frozen_laws(source, id, &sub, &idx)?;
        queried += q;
        for ((&j, pts), l) in members.iter().zip(groups).zip(per) {
            done[j] = true;
            laws[j] = Some((pts, l));
        }
    }
    let linear: Vec<Arc<dyn TimedLaw>> = set
        .k6
        .iter()
        .map(|k6: &M6| Arc::new(LinearLaw { k6: *k6 }) as Arc<dyn TimedLaw>)
        .collect();
    let law_of = |k: usize, g: usize| -> Arc<dyn TimedLaw> {
        match &laws[k] {
            Some((pts, l)) => {
                let at = pts.binary_search(&g).expect("the point reads the station");
                l[at].clone()
            }
            None => linear[k].clone(),
        }
    };
    let out = r
        .iter()
        .enumerate()
        .map(|(g, terms)| match terms.as_slice() {
            [(k, _)] => law_of(*k, g),
            [(a, wa), (c, w)] => Arc::new(Blend {
                a: law_of(*a, g),
                b: law_of(*c, g),
                wa: *wa,
                w: *w,
            }) as Arc<dyn TimedLaw>,
            _ => unreachable!("a point reads one or two stations"),
        })
        .collect();
    Ok((out, queried))
}

/// `wa · a + w · b` at the law clock's time (`wa = 1 − w`, as `locate` gives them).
struct Blend {
    a: Arc<dyn TimedLaw>,
    b: Arc<dyn TimedLaw>,
    wa: f64,
    w: f64,
}

impl TimedLaw for Blend {
    fn energy_at(&self, e: &V6, t: f64) -> f64 {
        self.wa * self.a.energy_at(e, t) + self.w * self.b.energy_at(e, t)
    }
    fn forces_at(&self, e: &V6, t: f64) -> V6 {
        self.a.forces_at(e, t) * self.wa + self.b.forces_at(e, t) * self.w
    }
    fn tangent_at(&self, e: &V6, t: f64) -> M6 {
        self.a.tangent_at(e, t) * self.wa + self.b.tangent_at(e, t) * self.w
    }
}
