//! Exact integer predicates.
