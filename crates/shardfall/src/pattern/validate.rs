//! Validation (stub).
/// Errors.
#[derive(Debug, thiserror::Error)]
pub enum PatternError {
    /// Unknown material.
    #[error("unknown material {0:?} (expected concrete or wood)")]
    UnknownMaterial(String),
}
/// Report.
#[derive(Debug, Default)]
pub struct PatternReport {}
