//! The `exact` sectional law in `dynamics-engine modes` (docs/theory/linearization.md §1, "Which law"):
//! the section source's helical-strain solve (docs/theory/nonlinear-laws.md §2.4) answered point by
//! point, as a [`ConstitutiveLaw`] the static solver and the linearization can read.
//!
//! Every strain state the engine asks about costs one query for both the forces and the tangent
//! (the Jacobian's dual-number kernels ask for both at the same strain, several times per assembly),
//! so answers are kept per strain state, bit for bit. The law's energy, which the static solver and
//! the modes do not read, is the work of the forces along the straight path from zero strain
//! (four-point Gauss–Legendre in the path parameter).
//!
//! A [`ConstitutiveLaw`] cannot fail: a failed query gives NaN forces (the Newton iteration then
//! fails) and is kept in [`ExactLaw::failure`], which `modes` reports instead of the Newton failure.
use crate::math::{M6, V6};
use crate::section_source::{SectionSource, SourceError};
use shared::matrix::{mat6_to_na, vec6_from_na, vec6_to_na};
use shared::{LawModel, LawOutput};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};
use vamflex_law::ConstitutiveLaw;

/// Strain states kept before the store starts again (a static solve of a few elements asks for a
/// few hundred; the bound only caps the memory of a long one).
const KEPT: usize = 20_000;

/// The `exact` law of one section of a source.
pub struct ExactLaw {
    source: Arc<dyn SectionSource>,
    section_id: String,
    answers: Mutex<HashMap<[u64; 6], (V6, M6)>>,
    failure: Mutex<Option<SourceError>>,
}

impl ExactLaw {
    pub fn new(source: Arc<dyn SectionSource>, section_id: String) -> ExactLaw {
        ExactLaw {
            source,
            section_id,
            answers: Mutex::new(HashMap::new()),
            failure: Mutex::new(None),
        }
    }

    /// The first failed query, if any.
    pub fn failure(&self) -> Option<SourceError> {
        self.failure
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Strain states answered by the source so far (distinct states).
    pub fn states(&self) -> usize {
        self.answers
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }

    fn answer(&self, e: &V6) -> (V6, M6) {
        let key: [u64; 6] = std::array::from_fn(|i| e[i].to_bits());
        if let Some(a) = self
            .answers
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(&key)
        {
            return *a;
        }
        let nan = (V6::repeat(f64::NAN), M6::repeat(f64::NAN));
        let got = self.source.stiffness(
            &self.section_id,
            LawModel::Exact,
            &[vec6_from_na(e)],
            &[LawOutput::Forces, LawOutput::Tangent],
        );
        let a = match got {
            Ok(r) => match r.first().and_then(|r| Some((r.forces?, r.tangent?))) {
                Some((f, k)) => (vec6_to_na(&f), mat6_to_na(&k)),
                None => {
                    self.fail(SourceError::Protocol(
                        "the exact law's answer lacks forces or tangent".into(),
                    ));
                    return nan;
                }
            },
            Err(err) => {
                self.fail(err);
                return nan;
            }
        };
        let mut store = self.answers.lock().unwrap_or_else(PoisonError::into_inner);
        if store.len() >= KEPT {
            store.clear();
        }
        store.insert(key, a);
        a
    }

    fn fail(&self, err: SourceError) {
        let mut f = self.failure.lock().unwrap_or_else(PoisonError::into_inner);
        if f.is_none() {
            *f = Some(err);
        }
    }
}

impl ConstitutiveLaw for ExactLaw {
    fn energy(&self, e: &V6) -> f64 {
        // u(e) = ∫₀¹ f(t e)·e dt (u(0) = 0, f = ∂u/∂e)
        const G: [(f64, f64); 4] = [
            (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
            (0.330_009_478_207_571_87, 0.326_072_577_431_273_07),
            (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
            (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
        ];
        G.iter()
            .map(|&(t, w)| w * self.answer(&(e * t)).0.dot(e))
            .sum()
    }
    fn forces(&self, e: &V6) -> V6 {
        self.answer(e).0
    }
    fn tangent(&self, e: &V6) -> M6 {
        self.answer(e).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::section_source::{ResolvedSection, SectionRef, SourceCounters};
    use shared::api::StiffnessResult;
    use shared::recovery::{RecoverInput, RecoverOutput};
    use shared::Vec6;

    /// A source whose `exact` law is `u = e₁² + e₁³` in the first strain only.
    struct Cubic;
    impl SectionSource for Cubic {
        fn resolve(&self, _: &SectionRef) -> Result<ResolvedSection, SourceError> {
            Err(SourceError::Unsupported("test".into()))
        }
        fn stiffness(
            &self,
            _: &str,
            _: LawModel,
            strains: &[Vec6],
            _: &[LawOutput],
        ) -> Result<Vec<StiffnessResult>, SourceError> {
            if strains[0][1] != 0.0 {
                return Err(SourceError::Unreachable("down".into()));
            }
            Ok(strains
                .iter()
                .map(|e| {
                    let mut f = [0.0; 6];
                    let mut k = [[0.0; 6]; 6];
                    f[0] = 2.0 * e[0] + 3.0 * e[0] * e[0];
                    k[0][0] = 2.0 + 6.0 * e[0];
                    StiffnessResult {
                        forces: Some(f),
                        tangent: Some(k),
                        secant: None,
                    }
                })
                .collect())
        }
        fn recover(&self, _: &str, _: &RecoverInput) -> Result<RecoverOutput, SourceError> {
            Err(SourceError::Unsupported("test".into()))
        }
        fn counters(&self) -> SourceCounters {
            SourceCounters::default()
        }
        fn describe(&self) -> String {
            "cubic".into()
        }
    }

    #[test]
    fn answers_forces_tangent_and_the_path_energy_and_keeps_a_failure() {
        let law = ExactLaw::new(Arc::new(Cubic), "x".into());
        let e = V6::new(0.3, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!((law.forces(&e)[0] - (0.6 + 0.27)).abs() < 1e-15);
        assert!((law.tangent(&e)[(0, 0)] - (2.0 + 1.8)).abs() < 1e-15);
        // four-point Gauss integrates the cubic path exactly
        assert!((law.energy(&e) - (0.09 + 0.027)).abs() < 1e-15);
        assert_eq!(law.states(), 5);
        assert!(law.failure().is_none());
        let bad = V6::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        assert!(law.forces(&bad)[0].is_nan());
        assert!(matches!(law.failure(), Some(SourceError::Unreachable(_))));
    }
}
