//! Sections at stations along a beam (blade bodies): what [`Model::add_beam_at_stations`]
//! (super::Model::add_beam_at_stations) takes, and the law of a point between two stations.
use std::sync::Arc;

use vamflex_law::{ConstitutiveLaw, LinearLaw};

use crate::math::{M6, V6};

/// The sectional law of one station.
// A 6x6 inline keeps a linear station free of a pointer; there are a few per beam, built once.
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
pub enum StationLaw {
    /// A linear law: its 6x6 stiffness (interpolated entry by entry between stations).
    Linear(M6),
    /// Any law (interpolated as the weighted sum of the two neighbouring laws' energies, forces and
    /// tangents).
    Law(Arc<dyn ConstitutiveLaw>),
}

impl StationLaw {
    /// The zero-strain stiffness.
    pub fn k0(&self) -> M6 {
        match self {
            StationLaw::Linear(k) => *k,
            StationLaw::Law(l) => l.tangent(&V6::zeros()),
        }
    }
}

/// Sections at stations of a beam: at the arclength fraction `eta[k]` (0 at the start, 1 at the end,
/// strictly increasing) the law `laws[k]` and the 6x6 mass per unit length `mass[k]`. Between two
/// stations both are linear in the arclength: every Gauss point reads the law at its own `eta`
/// ([`BeamStations::law_at`]) and the lumped mass integrates the interpolated mass.
#[derive(Clone)]
pub struct BeamStations {
    pub eta: Vec<f64>,
    pub laws: Vec<StationLaw>,
    pub mass: Vec<M6>,
}

impl BeamStations {
    /// The stations `k` and `k + 1` around `eta` and the weight `w` of `k + 1` (`eta` clamped to
    /// [0, 1]).
    pub fn locate(&self, eta: f64) -> (usize, f64) {
        let n = self.eta.len();
        let k = self.eta.partition_point(|&x| x <= eta).clamp(1, n - 1) - 1;
        let (a, b) = (self.eta[k], self.eta[k + 1]);
        (k, ((eta - a) / (b - a)).clamp(0.0, 1.0))
    }

    /// The mass per unit length at `eta`.
    pub fn mass_at(&self, eta: f64) -> M6 {
        let (k, w) = self.locate(eta);
        self.mass[k] * (1.0 - w) + self.mass[k + 1] * w
    }

    /// The zero-strain stiffness at `eta`.
    pub fn k0_at(&self, eta: f64) -> M6 {
        let (k, w) = self.locate(eta);
        self.laws[k].k0() * (1.0 - w) + self.laws[k + 1].k0() * w
    }

    /// The law at `eta`: the interpolated 6x6 between two linear stations, else the weighted sum of
    /// the two laws (a station's own law where `eta` is that station's).
    pub fn law_at(&self, eta: f64) -> Arc<dyn ConstitutiveLaw> {
        let (k, w) = self.locate(eta);
        match (&self.laws[k], &self.laws[k + 1]) {
            (StationLaw::Linear(a), StationLaw::Linear(b)) => Arc::new(LinearLaw {
                k6: a * (1.0 - w) + b * w,
            }),
            (a, _) if w == 0.0 => station_law(a),
            (_, b) if w == 1.0 => station_law(b),
            (a, b) => Arc::new(Blend {
                a: station_law(a),
                b: station_law(b),
                w,
            }),
        }
    }
}

/// The index of the station in `eta` (ascending) nearest to `x`, the one toward the start at a tie.
pub fn nearest_station(eta: &[f64], x: f64) -> usize {
    let mut best = 0;
    for (k, e) in eta.iter().enumerate() {
        if (e - x).abs() < (eta[best] - x).abs() {
            best = k;
        }
    }
    best
}

impl BeamStations {
    /// [`BeamStations::law_at`] as a Gauss point's own law (`Model::set_point_laws`).
    pub fn point_law_at(&self, eta: f64) -> Arc<dyn crate::elements::TimedLaw> {
        Arc::new(Shared(self.law_at(eta)))
    }
}

/// A shared station law as a point law (a `ConstitutiveLaw` is a `TimedLaw` that ignores the time).
struct Shared(Arc<dyn ConstitutiveLaw>);

impl ConstitutiveLaw for Shared {
    fn energy(&self, e: &V6) -> f64 {
        self.0.energy(e)
    }
    fn forces(&self, e: &V6) -> V6 {
        self.0.forces(e)
    }
    fn tangent(&self, e: &V6) -> M6 {
        self.0.tangent(e)
    }
}

fn station_law(l: &StationLaw) -> Arc<dyn ConstitutiveLaw> {
    match l {
        StationLaw::Linear(k) => Arc::new(LinearLaw { k6: *k }),
        StationLaw::Law(l) => l.clone(),
    }
}

/// `(1 − w) a + w b`: energy, forces and tangent alike, so the blend is a law (its forces are the
/// gradient of its energy) whenever `a` and `b` are.
struct Blend {
    a: Arc<dyn ConstitutiveLaw>,
    b: Arc<dyn ConstitutiveLaw>,
    w: f64,
}

impl ConstitutiveLaw for Blend {
    fn energy(&self, e: &V6) -> f64 {
        (1.0 - self.w) * self.a.energy(e) + self.w * self.b.energy(e)
    }
    fn forces(&self, e: &V6) -> V6 {
        self.a.forces(e) * (1.0 - self.w) + self.b.forces(e) * self.w
    }
    fn tangent(&self, e: &V6) -> M6 {
        self.a.tangent(e) * (1.0 - self.w) + self.b.tangent(e) * self.w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(d: f64) -> M6 {
        M6::identity() * d
    }

    #[test]
    fn stiffness_and_mass_are_linear_between_stations() {
        let st = BeamStations {
            eta: vec![0.0, 0.25, 1.0],
            laws: vec![
                StationLaw::Linear(diag(4.0)),
                StationLaw::Linear(diag(2.0)),
                StationLaw::Law(Arc::new(LinearLaw { k6: diag(8.0) })),
            ],
            mass: vec![diag(1.0), diag(3.0), diag(6.0)],
        };
        assert_eq!(st.locate(0.125), (0, 0.5));
        assert_eq!(st.mass_at(0.125)[(0, 0)], 2.0);
        assert_eq!(st.law_at(0.125).tangent(&V6::zeros())[(2, 2)], 3.0);
        // the blend of a linear station and a general law: 2 + (8 − 2)·(1/3) = 4
        let e = V6::repeat(1.0);
        let l = st.law_at(0.5);
        assert!((l.tangent(&e)[(1, 1)] - 4.0).abs() < 1e-14);
        assert!((l.forces(&e)[5] - 4.0).abs() < 1e-14);
        assert!((l.energy(&e) - 12.0).abs() < 1e-13);
        assert_eq!(st.k0_at(1.0)[(0, 0)], 8.0);
    }
}
