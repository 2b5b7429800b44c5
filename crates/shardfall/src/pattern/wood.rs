//! wood (stub)
