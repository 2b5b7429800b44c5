//! [`SupportGraph`]: pieces, bonds, anchors, and the incremental release of the pieces
//! that no longer reach an anchor.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};

use super::GraphError;

/// The support graph of a destroyed scene.
///
/// Nodes are *pieces*, named by caller-given `u32` ids (sparse, allocated by the caller,
/// never reused while the piece lives). A piece is *anchored* when it holds itself up: it
/// rests on the ground or on its object's original base (see
/// [`rests_on_base`](super::rests_on_base)). Edges are *bonds*: undirected, between two
/// different pieces, with the area they share in square metres. There is at most one
/// bond per pair; [`add_bond`](Self::add_bond) on a bonded pair adds to its area.
///
/// After a blast the caller removes the destroyed pieces (or
/// [replaces](Self::replace_piece) re-fractured ones) and calls
/// [`release_unsupported`](Self::release_unsupported), which removes and returns every
/// piece with no path to an anchor. The graph remembers which pieces the changes since
/// the last call could have cut off and examines only those.
///
/// Everything is deterministic: the same sequence of calls gives the same results, and
/// every list comes out in ascending id order (bond lists in the order bonds were made).
///
/// ```
/// use shardfall::graph::SupportGraph;
///
/// // A tower: 0 on the ground, 1 on 0, 2 on 1.
/// let mut g = SupportGraph::new();
/// g.add_piece(0, true).unwrap();
/// g.add_piece(1, false).unwrap();
/// g.add_piece(2, false).unwrap();
/// g.add_bond(0, 1, 0.25).unwrap();
/// g.add_bond(1, 2, 0.25).unwrap();
/// assert!(g.release_unsupported().is_empty());
///
/// g.remove_piece(1).unwrap(); // the blast takes the middle
/// assert_eq!(g.release_unsupported(), vec![2]);
/// assert_eq!(g.pieces().collect::<Vec<_>>(), vec![0]);
/// ```
#[derive(Clone, Debug, Default)]
pub struct SupportGraph {
    /// Id → slot. A `BTreeMap` so every walk over the pieces is in id order.
    index: BTreeMap<u32, u32>,
    slots: Vec<Slot>,
    /// Slots of removed pieces, reused last-freed first.
    free: Vec<u32>,
    bond_count: usize,
    /// Ids of the pieces that may have lost support since the last release.
    dirty: Vec<u32>,
    /// Number of the current (or last) release call.
    epoch: u64,
    /// Number of the current (or last) search within all release calls.
    search: u64,
    /// Scratch: the pieces reached by one search.
    reached: Vec<u32>,
    /// Scratch: the frontier of one search, lowest `(hint, order reached)` first.
    frontier: BinaryHeap<Reverse<(u32, u32, u32)>>,
}

#[derive(Clone, Debug)]
struct Slot {
    id: u32,
    anchored: bool,
    /// Neighbour slots and bond areas, in the order the bonds were made.
    bonds: Vec<(u32, f64)>,
    /// In `dirty` (and not yet examined).
    queued: bool,
    /// The search that last reached this piece.
    seen: u64,
    /// The release call that last proved this piece supported.
    supported: u64,
    /// A guess at the number of bonds to the nearest anchor (`u32::MAX`: no idea), which
    /// steers the searches; never trusted for the result. 0 for anchors, relaxed along
    /// every new bond; a removal leaves it stale (too low), which only costs time.
    hint: u32,
}

/// One connected set of pieces, from [`SupportGraph::islands`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Island {
    /// The pieces, in ascending id order.
    pub pieces: Vec<u32>,
    /// True when one of the pieces is anchored.
    pub anchored: bool,
}

fn check_area(a: u32, b: u32, area: f64) -> Result<(), GraphError> {
    if a == b {
        return Err(GraphError::SelfBond(a));
    }
    if !(area.is_finite() && area >= 0.0) {
        return Err(GraphError::InvalidArea { a, b, area });
    }
    Ok(())
}

impl SupportGraph {
    /// An empty graph.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a piece without bonds. An unanchored piece is examined by the next
    /// [`release_unsupported`](Self::release_unsupported) (it is released then unless it
    /// has been bonded to a supported piece meanwhile).
    ///
    /// # Errors
    /// [`GraphError::DuplicatePiece`] when `id` is already in the graph.
    pub fn add_piece(&mut self, id: u32, anchored: bool) -> Result<(), GraphError> {
        if self.index.contains_key(&id) {
            return Err(GraphError::DuplicatePiece(id));
        }
        self.insert_piece(id, anchored);
        Ok(())
    }

    /// Sets whether a piece is anchored. Clearing the flag makes the next release examine
    /// the piece.
    ///
    /// # Errors
    /// [`GraphError::UnknownPiece`] when `id` is not in the graph.
    pub fn set_anchored(&mut self, id: u32, anchored: bool) -> Result<(), GraphError> {
        let s = self.slot(id)?;
        let was = std::mem::replace(&mut self.slots[s as usize].anchored, anchored);
        if anchored {
            self.slots[s as usize].hint = 0;
        }
        if was && !anchored {
            self.mark(s);
        }
        Ok(())
    }

    /// Bonds two pieces with a shared `area` (m², zero allowed). When the pair is already
    /// bonded the areas are summed (so a contact found in several parts adds up).
    ///
    /// # Errors
    /// [`GraphError::UnknownPiece`] for an id not in the graph, [`GraphError::SelfBond`]
    /// when `a == b`, [`GraphError::InvalidArea`] for a negative or non-finite area.
    pub fn add_bond(&mut self, a: u32, b: u32, area: f64) -> Result<(), GraphError> {
        let sa = self.slot(a)?;
        let sb = self.slot(b)?;
        check_area(a, b, area)?;
        self.link(sa, sb, area);
        Ok(())
    }

    /// Removes a piece and all its bonds; its neighbours are examined by the next release.
    ///
    /// # Errors
    /// [`GraphError::UnknownPiece`] when `id` is not in the graph.
    pub fn remove_piece(&mut self, id: u32) -> Result<(), GraphError> {
        let s = self.slot(id)?;
        let bonds = std::mem::take(&mut self.slots[s as usize].bonds);
        for &(n, _) in &bonds {
            let list = &mut self.slots[n as usize].bonds;
            if let Some(k) = list.iter().position(|&(m, _)| m == s) {
                list.remove(k);
            }
            self.mark(n);
        }
        self.bond_count -= bonds.len();
        // Keep the allocation for the slot's next piece.
        let mut bonds = bonds;
        bonds.clear();
        self.slots[s as usize].bonds = bonds;
        self.free_slot(s);
        Ok(())
    }

    /// Removes the bond between `a` and `b`, returning its area, or `None` when they were
    /// not bonded. Both pieces are examined by the next release.
    ///
    /// # Errors
    /// [`GraphError::UnknownPiece`] for an id not in the graph.
    pub fn remove_bond(&mut self, a: u32, b: u32) -> Result<Option<f64>, GraphError> {
        let sa = self.slot(a)?;
        let sb = self.slot(b)?;
        let list = &mut self.slots[sa as usize].bonds;
        let Some(k) = list.iter().position(|&(m, _)| m == sb) else {
            return Ok(None);
        };
        let (_, area) = list.remove(k);
        let list = &mut self.slots[sb as usize].bonds;
        if let Some(k) = list.iter().position(|&(m, _)| m == sa) {
            list.remove(k);
        }
        self.bond_count -= 1;
        self.mark(sa);
        self.mark(sb);
        Ok(Some(area))
    }

    /// Replaces piece `old` by the pieces it was re-fractured into, as one change: `old`
    /// and its bonds go, `new_pieces` (`(id, anchored)`) come in, bonded among themselves
    /// by `internal_bonds` and to the rest of the graph by `external_bonds` (each
    /// `(a, b, area)`; an external bond has exactly one end among the new pieces, the
    /// other a piece already in the graph). Everything is checked before anything changes.
    ///
    /// The old neighbours and the new pieces are examined by the next release.
    ///
    /// # Errors
    /// [`GraphError::UnknownPiece`] when `old` or the outer end of an external bond is not
    /// in the graph (that includes `old` itself: it is gone), [`GraphError::DuplicatePiece`]
    /// for a new id already in the graph (`old` included) or listed twice,
    /// [`GraphError::SelfBond`], [`GraphError::InvalidArea`], and
    /// [`GraphError::MisplacedBond`] for a bond listed on the wrong side.
    pub fn replace_piece(
        &mut self,
        old: u32,
        new_pieces: &[(u32, bool)],
        internal_bonds: &[(u32, u32, f64)],
        external_bonds: &[(u32, u32, f64)],
    ) -> Result<(), GraphError> {
        self.slot(old)?;
        let mut fresh = BTreeSet::new();
        for &(id, _) in new_pieces {
            if self.index.contains_key(&id) || !fresh.insert(id) {
                return Err(GraphError::DuplicatePiece(id));
            }
        }
        for &(a, b, area) in internal_bonds {
            check_area(a, b, area)?;
            if !(fresh.contains(&a) && fresh.contains(&b)) {
                return Err(GraphError::MisplacedBond { a, b });
            }
        }
        for &(a, b, area) in external_bonds {
            check_area(a, b, area)?;
            let outer = match (fresh.contains(&a), fresh.contains(&b)) {
                (true, false) => b,
                (false, true) => a,
                _ => return Err(GraphError::MisplacedBond { a, b }),
            };
            if outer == old || !self.index.contains_key(&outer) {
                return Err(GraphError::UnknownPiece(outer));
            }
        }
        self.remove_piece(old)?;
        for &(id, anchored) in new_pieces {
            self.insert_piece(id, anchored);
        }
        for &(a, b, area) in internal_bonds.iter().chain(external_bonds) {
            let (sa, sb) = (self.index[&a], self.index[&b]);
            self.link(sa, sb, area);
        }
        Ok(())
    }

    /// True when `id` is a piece of the graph.
    #[must_use]
    pub fn contains(&self, id: u32) -> bool {
        self.index.contains_key(&id)
    }

    /// True when `id` is a piece of the graph and is anchored.
    #[must_use]
    pub fn is_anchored(&self, id: u32) -> bool {
        self.index
            .get(&id)
            .is_some_and(|&s| self.slots[s as usize].anchored)
    }

    /// The area of the bond between `a` and `b`, or `None` when they are not bonded (or
    /// one is not in the graph).
    #[must_use]
    pub fn bond_area(&self, a: u32, b: u32) -> Option<f64> {
        let sb = *self.index.get(&b)?;
        let sa = *self.index.get(&a)?;
        self.slots[sa as usize]
            .bonds
            .iter()
            .find(|&&(m, _)| m == sb)
            .map(|&(_, area)| area)
    }

    /// The pieces bonded to `id` with the bond areas, in the order the bonds were made;
    /// empty when `id` is not in the graph.
    pub fn neighbors(&self, id: u32) -> impl Iterator<Item = (u32, f64)> + '_ {
        let bonds = self
            .index
            .get(&id)
            .map_or(&[][..], |&s| &self.slots[s as usize].bonds[..]);
        bonds
            .iter()
            .map(move |&(n, area)| (self.slots[n as usize].id, area))
    }

    /// Number of pieces.
    #[must_use]
    pub fn piece_count(&self) -> usize {
        self.index.len()
    }

    /// Number of bonds.
    #[must_use]
    pub fn bond_count(&self) -> usize {
        self.bond_count
    }

    /// The piece ids, ascending.
    pub fn pieces(&self) -> impl Iterator<Item = u32> + '_ {
        self.index.keys().copied()
    }

    /// Removes every piece with no path to an anchored piece and returns their ids,
    /// ascending.
    ///
    /// Incremental: the graph keeps the invariant that after a release every piece reaches
    /// an anchor, so only the pieces the changes since the last call may have cut off can
    /// fall. Those *seeds* are the neighbours of removed pieces, the ends of removed bonds,
    /// pieces added since and pieces whose anchor flag was cleared. From each seed not yet
    /// settled in this call, a breadth-first search runs until it reaches an anchored
    /// piece or one proven supported earlier in the call; then every piece it reached is
    /// proven supported. A search that runs out has walked a whole island without an
    /// anchor: those pieces are released. Searches are best-first on a per-piece guess of
    /// the distance to an anchor (exact for a structure bonded bottom-up, relaxed along
    /// each new bond, left stale by removals); the guess steers, never decides.
    ///
    /// Cost: `O(k log k)` for `k` seeds, plus the searches. Every piece is expanded by at
    /// most one search per call (a search's pieces end proven supported or released), so
    /// the searches together cost at most `O((P + B) log P)` over the islands holding the
    /// seeds, plus `O(log n)` per released piece (`n` pieces in the graph). Usually far
    /// less: a search from beside a blast in a standing structure follows the guesses
    /// down to the nearest anchor, or to a piece already proven, in about as many steps
    /// as it is bonds away, and the rest of the scene is never visited. Adding bonds and
    /// anchors cannot cut support off and makes no seeds.
    pub fn release_unsupported(&mut self) -> Vec<u32> {
        self.epoch += 1;
        let epoch = self.epoch;
        let mut seeds = std::mem::take(&mut self.dirty);
        // Searching in id order makes the searches (not only the result) repeatable.
        seeds.sort_unstable();
        seeds.dedup();
        let mut released = Vec::new();
        let mut reached = std::mem::take(&mut self.reached);
        let mut frontier = std::mem::take(&mut self.frontier);
        for &id in &seeds {
            let Some(&s) = self.index.get(&id) else {
                continue;
            };
            let slot = &mut self.slots[s as usize];
            slot.queued = false;
            if slot.supported == epoch {
                continue;
            }
            self.search += 1;
            let search = self.search;
            slot.seen = search;
            let mut found = slot.anchored;
            reached.clear();
            reached.push(s);
            frontier.clear();
            frontier.push(Reverse((slot.hint, 0, s)));
            // Best-first on the hints: through a standing structure the search heads
            // straight for the ground instead of flooding everything within that distance.
            'search: while !found {
                let Some(Reverse((_, _, u))) = frontier.pop() else {
                    break;
                };
                let u = u as usize;
                for k in 0..self.slots[u].bonds.len() {
                    let v = self.slots[u].bonds[k].0;
                    let next = &mut self.slots[v as usize];
                    if next.anchored || next.supported == epoch {
                        found = true;
                        break 'search;
                    }
                    if next.seen != search {
                        next.seen = search;
                        frontier.push(Reverse((next.hint, reached.len() as u32, v)));
                        reached.push(v);
                    }
                }
            }
            if found {
                for &u in &reached {
                    self.slots[u as usize].supported = epoch;
                }
            } else {
                // The island is closed under bonds: all its bonds go with it, counted
                // once from each end.
                let mut ends = 0;
                for &u in &reached {
                    let slot = &mut self.slots[u as usize];
                    ends += slot.bonds.len();
                    slot.bonds.clear();
                    released.push(slot.id);
                    self.free_slot(u);
                }
                self.bond_count -= ends / 2;
            }
        }
        self.reached = reached;
        self.frontier = frontier;
        seeds.clear();
        self.dirty = seeds;
        released.sort_unstable();
        released
    }

    /// The connected components, by a full traversal (for tests and debugging; the
    /// runtime uses [`release_unsupported`](Self::release_unsupported)). Islands come in
    /// the order of their smallest id.
    #[must_use]
    pub fn islands(&self) -> Vec<Island> {
        let mut done = vec![false; self.slots.len()];
        let mut out = Vec::new();
        let mut queue = Vec::new();
        for &s in self.index.values() {
            if done[s as usize] {
                continue;
            }
            done[s as usize] = true;
            queue.clear();
            queue.push(s);
            let mut head = 0;
            while head < queue.len() {
                let u = queue[head] as usize;
                head += 1;
                for &(v, _) in &self.slots[u].bonds {
                    if !std::mem::replace(&mut done[v as usize], true) {
                        queue.push(v);
                    }
                }
            }
            let mut pieces: Vec<u32> = queue.iter().map(|&u| self.slots[u as usize].id).collect();
            pieces.sort_unstable();
            let anchored = queue.iter().any(|&u| self.slots[u as usize].anchored);
            out.push(Island { pieces, anchored });
        }
        out
    }

    fn slot(&self, id: u32) -> Result<u32, GraphError> {
        self.index
            .get(&id)
            .copied()
            .ok_or(GraphError::UnknownPiece(id))
    }

    fn insert_piece(&mut self, id: u32, anchored: bool) {
        let s = if let Some(s) = self.free.pop() {
            let slot = &mut self.slots[s as usize];
            slot.id = id;
            slot.anchored = anchored;
            slot.queued = false;
            slot.hint = if anchored { 0 } else { u32::MAX };
            s
        } else {
            self.slots.push(Slot {
                id,
                anchored,
                bonds: Vec::new(),
                queued: false,
                seen: 0,
                supported: 0,
                hint: if anchored { 0 } else { u32::MAX },
            });
            (self.slots.len() - 1) as u32
        };
        self.index.insert(id, s);
        if !anchored {
            self.mark(s);
        }
    }

    /// Bonds two distinct live slots (checked by the caller), summing onto an existing bond.
    fn link(&mut self, sa: u32, sb: u32, area: f64) {
        let (ha, hb) = (self.slots[sa as usize].hint, self.slots[sb as usize].hint);
        self.slots[sa as usize].hint = ha.min(hb.saturating_add(1));
        self.slots[sb as usize].hint = hb.min(ha.saturating_add(1));
        if let Some(bond) = self.slots[sa as usize]
            .bonds
            .iter_mut()
            .find(|(m, _)| *m == sb)
        {
            bond.1 += area;
            if let Some(back) = self.slots[sb as usize]
                .bonds
                .iter_mut()
                .find(|(m, _)| *m == sa)
            {
                back.1 += area;
            }
            return;
        }
        self.slots[sa as usize].bonds.push((sb, area));
        self.slots[sb as usize].bonds.push((sa, area));
        self.bond_count += 1;
    }

    /// Queues a live slot for the next release.
    fn mark(&mut self, s: u32) {
        let slot = &mut self.slots[s as usize];
        if !slot.queued {
            slot.queued = true;
            self.dirty.push(slot.id);
        }
    }

    /// Drops a slot (bonds already cleared) from the index and frees it.
    fn free_slot(&mut self, s: u32) {
        let slot = &mut self.slots[s as usize];
        self.index.remove(&slot.id);
        slot.queued = false;
        slot.anchored = false;
        // A stale `seen`/`supported` stamp could make the slot's next piece look settled.
        slot.seen = 0;
        slot.supported = 0;
        self.free.push(s);
    }
}
