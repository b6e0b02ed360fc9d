//! Errors of the section library. Every error names the input field it concerns, so that the CLI can
//! print one clear line and the HTTP layer can answer 4xx with `{ "error": { "code", "message", "field" } }`.
use shared::ErrorInfo;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", .0)]
pub struct SectionError(pub ErrorInfo);

impl SectionError {
    /// An input error: `code` snake_case, `field` a path such as `elements[12].nodes`.
    pub fn input(code: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        SectionError(ErrorInfo::new(code, message, Some(field.into())))
    }
    /// A failure of the computation itself (no input field to blame).
    pub fn numerical(code: &str, message: impl Into<String>) -> Self {
        SectionError(ErrorInfo::new(code, message, None))
    }
    pub fn info(&self) -> &ErrorInfo {
        &self.0
    }
}
