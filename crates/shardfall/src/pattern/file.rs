//! file (stub)
