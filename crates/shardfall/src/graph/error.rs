//! The errors of the support graph: every one is bad caller data, and the graph is left
//! unchanged when one is returned.

use thiserror::Error;

/// Why a [`SupportGraph`](super::SupportGraph) operation was refused. The graph is
/// unchanged after any error.
#[derive(Clone, Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum GraphError {
    /// The id names no piece of the graph (never added, or already removed or released).
    #[error("unknown piece {0}")]
    UnknownPiece(u32),
    /// A piece with this id is already in the graph (or is listed twice in one call).
    /// Ids are allocated by the caller and must not be reused while the piece lives.
    #[error("piece {0} already exists")]
    DuplicatePiece(u32),
    /// A bond from a piece to itself.
    #[error("bond from piece {0} to itself")]
    SelfBond(u32),
    /// A bond area that is negative, NaN or infinite. Areas are in square metres.
    #[error("bond {a}-{b} has invalid area {area}")]
    InvalidArea {
        /// One end of the bond.
        a: u32,
        /// The other end.
        b: u32,
        /// The offending area.
        area: f64,
    },
    /// In [`SupportGraph::replace_piece`](super::SupportGraph::replace_piece): an internal
    /// bond with an end that is not one of the new pieces, or an external bond with no
    /// end (or both ends) among them.
    #[error("bond {a}-{b} does not join the pieces it is listed for")]
    MisplacedBond {
        /// One end of the bond.
        a: u32,
        /// The other end.
        b: u32,
    },
}
