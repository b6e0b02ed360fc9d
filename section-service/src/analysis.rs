//! Entry point of the linear cross-section analysis.
use crate::error::SectionError;
use shared::api::SectionOptions;
use shared::{Mesh, SectionProperties};

/// The result of a linear section analysis: the wire properties plus everything later steps need
/// (warping fields for recovery, the factorization's load columns for the nonlinear law).
#[derive(Debug, Clone)]
pub struct Section {
    pub properties: SectionProperties,
}

/// Analyse a cross-section: validate the mesh, assemble, factor once, solve the Giavotto system.
pub fn analyze(mesh: &Mesh, options: &SectionOptions) -> Result<Section, SectionError> {
    let _ = (mesh, options);
    Err(SectionError::numerical(
        "not_implemented",
        "the linear section analysis is not implemented yet",
    ))
}
