//! The support graph of a destroyed scene: which pieces hold which, which rest on the
//! ground, and which fall when a blast takes their support away.
//!
//! - [`SupportGraph`]: pieces (caller-given `u32` ids, some anchored) and bonds (shared
//!   area between two pieces); [`SupportGraph::release_unsupported`] removes and returns
//!   every piece that no longer reaches an anchor, examining only what the last changes
//!   could have cut off.
//! - [`contact_area`] and [`contact_bonds`]: the area two closed meshes share (coplanar,
//!   opposite-facing triangles that overlap), which re-bonds the fragments of a
//!   re-fractured piece to the old neighbours of that piece.
//! - [`rests_on_base`]: whether a piece's bottom lies on its object's original base,
//!   the usual anchor test.
//!
//! Names: a *piece* is a node, a *bond* an undirected edge with an area, an *anchor* a
//! piece that holds itself up, an *island* a connected set of pieces.

mod anchor;
mod contact;
mod error;
mod support;

pub use anchor::rests_on_base;
pub use contact::{
    contact_area, contact_area_with, contact_bonds, contact_bonds_with, ContactOptions,
};
pub use error::GraphError;
pub use support::{Island, SupportGraph};
