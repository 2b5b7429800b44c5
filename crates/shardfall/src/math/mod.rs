//! Numbers: a seeded random generator, exact integer predicates for the cutter, the
//! union-find every connected-components pass shares, and grouping by a dense key.

pub(crate) mod buckets;
pub(crate) mod exact;
pub mod rng;
pub(crate) mod union_find;
