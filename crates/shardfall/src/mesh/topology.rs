//! Topology (stub).
/// Topology.
pub struct Topology {}
/// Edges.
pub struct EdgeReport {}
