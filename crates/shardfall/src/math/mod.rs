//! Numbers: a seeded random generator, exact integer predicates for the cutter, and the
//! union-find every connected-components pass shares.

pub(crate) mod exact;
pub mod rng;
pub(crate) mod union_find;
