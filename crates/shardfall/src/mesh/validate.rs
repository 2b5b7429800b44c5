//! Validation (stub).
use super::Mesh;
/// Errors.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// Empty.
    #[error("empty mesh")]
    Empty,
}
/// Report.
#[derive(Debug, Default)]
pub struct ValidationReport {}
impl Mesh {
    /// Validate.
    pub fn validate(&self) -> Result<ValidationReport, MeshError> {
        Ok(ValidationReport {})
    }
}
