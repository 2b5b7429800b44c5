//! Library (stub).
/// Library.
pub struct PatternLibrary {}
