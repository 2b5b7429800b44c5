//! Per-crater maps from `(tile, index)` to a `u32`, as per-tile arrays stamped with the
//! crater's generation: a look-up is two array reads, and starting a new crater is one
//! increment (no clearing), whatever the size of the previous one. The arrays come in
//! chunks allocated when first written, so a crater pays only for the index ranges it
//! touches, not for the tile's size.

/// Entries per chunk.
const CHUNK: usize = 1024;

type Chunk = Box<[(u32, u32)]>;

#[derive(Default, Clone)]
pub(super) struct Stamped {
    generation: u32,
    /// Per tile, per chunk of indices: (generation written, value).
    slots: Vec<Vec<Option<Chunk>>>,
}

impl Stamped {
    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.slots.clear();
            self.generation = 1;
        }
    }

    /// The value at `(tile, i)` since the last [`clear`](Self::clear).
    pub fn get(&self, tile: u32, i: u32) -> Option<u32> {
        let i = i as usize;
        let chunk = self.slots.get(tile as usize)?.get(i / CHUNK)?.as_ref()?;
        let e = chunk[i % CHUNK];
        (e.0 == self.generation).then_some(e.1)
    }

    /// Whether `(tile, i)` holds a value.
    pub fn contains(&self, tile: u32, i: u32) -> bool {
        self.get(tile, i).is_some()
    }

    /// Sets `(tile, i)` to `value`.
    pub fn insert(&mut self, tile: u32, i: u32, value: u32) {
        let (t, i) = (tile as usize, i as usize);
        if self.slots.len() <= t {
            self.slots.resize_with(t + 1, Vec::new);
        }
        let s = &mut self.slots[t];
        if s.len() <= i / CHUNK {
            s.resize_with(i / CHUNK + 1, || None);
        }
        let chunk = s[i / CHUNK].get_or_insert_with(|| vec![(0, 0); CHUNK].into_boxed_slice());
        chunk[i % CHUNK] = (self.generation, value);
    }
}

/// A set of small dense indices (weld ids, known-triangle numbers) as one array stamped
/// with a generation: membership is one array read, clearing one increment.
#[derive(Default, Clone)]
pub(super) struct DenseSet {
    generation: u32,
    stamps: Vec<u32>,
}

impl DenseSet {
    /// Forgets every member.
    pub fn clear(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamps.fill(0);
            self.generation = 1;
        }
    }

    /// Whether `i` is a member.
    pub fn contains(&self, i: u32) -> bool {
        self.stamps.get(i as usize) == Some(&self.generation)
    }

    /// Adds `i`; true when it was not a member.
    pub fn insert(&mut self, i: u32) -> bool {
        let i = i as usize;
        if self.stamps.len() <= i {
            self.stamps.resize((i + 1).max(self.stamps.len() * 2), 0);
        }
        let fresh = self.stamps[i] != self.generation;
        self.stamps[i] = self.generation;
        fresh
    }
}

#[cfg(test)]
mod tests {
    use super::{DenseSet, Stamped};

    #[test]
    fn dense_set_members_last_until_clear() {
        let mut s = DenseSet::default();
        s.clear();
        assert!(!s.contains(3));
        assert!(s.insert(3));
        assert!(!s.insert(3));
        assert!(s.insert(5000));
        assert!(s.contains(3) && s.contains(5000) && !s.contains(4));
        s.clear();
        assert!(!s.contains(3) && !s.contains(5000));
    }

    #[test]
    fn entries_last_until_clear() {
        let mut s = Stamped::default();
        s.clear();
        assert_eq!(s.get(0, 5), None);
        s.insert(2, 7, 11);
        s.insert(0, 0, 3);
        s.insert(2, 5000, 9);
        assert_eq!(s.get(2, 7), Some(11));
        assert_eq!(s.get(0, 0), Some(3));
        assert_eq!(s.get(2, 5000), Some(9));
        assert!(!s.contains(2, 6) && !s.contains(1, 0) && !s.contains(2, 1 << 20));
        assert!(!s.contains(2, 3000) && !s.contains(2, 5001));
        s.clear();
        assert_eq!(s.get(2, 7), None);
        s.insert(2, 7, 4);
        assert_eq!(s.get(2, 7), Some(4));
    }
}
