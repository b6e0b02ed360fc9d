//! Evaluation of a section's constitutive law at strain states (architecture.md §2): the entry the
//! CLI `stiffness` command and the HTTP `/stiffness` route share.
use crate::analysis::Section;
use crate::error::SectionError;
use shared::api::StiffnessResult;
use shared::matrix::{mat6_from_na, mat6_to_na, vec6_from_na, vec6_to_na};
use shared::{LawModel, LawOutput, Vec6};

/// Evaluate `model` at every state of `strains` (order `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`), returning only
/// the requested `outputs`, in the order of `strains`.
pub fn evaluate(
    section: &Section,
    model: LawModel,
    strains: &[Vec6],
    outputs: &[LawOutput],
) -> Result<Vec<StiffnessResult>, SectionError> {
    match model {
        LawModel::Linear => {
            // u = ½ eᵀ K6 e: tangent and secant are K6 itself.
            let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
            Ok(strains
                .iter()
                .map(|e| {
                    let mut r = StiffnessResult::default();
                    for o in outputs {
                        match o {
                            LawOutput::Forces => {
                                r.forces = Some(vec6_from_na(&(k6 * vec6_to_na(e))))
                            }
                            LawOutput::Tangent => r.tangent = Some(mat6_from_na(&k6)),
                            LawOutput::Secant => r.secant = Some(mat6_from_na(&k6)),
                        }
                    }
                    r
                })
                .collect())
        }
        LawModel::Trapeze | LawModel::Exact => Err(SectionError::input(
            "not_implemented",
            "model",
            format!("model {model:?} is not implemented yet"),
        )),
    }
}
