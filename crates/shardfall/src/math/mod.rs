//! Numbers: a seeded random generator, exact integer predicates for the cutter.

pub(crate) mod exact;
pub mod rng;
