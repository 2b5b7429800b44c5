//! Per-crater maps from `(tile, index)` to a `u32`, as dense per-tile arrays stamped with
//! the crater's generation: a look-up is an array read, and starting a new crater is one
//! increment (no clearing), whatever the size of the previous one.

#[derive(Default, Clone)]
pub(super) struct Stamped {
    generation: u32,
    /// Per tile, per index: (generation written, value).
    slots: Vec<Vec<(u32, u32)>>,
}

impl Stamped {
    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            for s in &mut self.slots {
                s.clear();
            }
            self.generation = 1;
        }
    }

    /// The value at `(tile, i)` since the last [`clear`](Self::clear).
    pub fn get(&self, tile: u32, i: u32) -> Option<u32> {
        let e = *self.slots.get(tile as usize)?.get(i as usize)?;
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
        if s.len() <= i {
            s.resize((i + 1).next_power_of_two(), (0, 0));
        }
        s[i] = (self.generation, value);
    }
}

#[cfg(test)]
mod tests {
    use super::Stamped;

    #[test]
    fn entries_last_until_clear() {
        let mut s = Stamped::default();
        s.clear();
        assert_eq!(s.get(0, 5), None);
        s.insert(2, 7, 11);
        s.insert(0, 0, 3);
        assert_eq!(s.get(2, 7), Some(11));
        assert_eq!(s.get(0, 0), Some(3));
        assert!(!s.contains(2, 6) && !s.contains(1, 0) && !s.contains(2, 1 << 20));
        s.clear();
        assert_eq!(s.get(2, 7), None);
        s.insert(2, 7, 4);
        assert_eq!(s.get(2, 7), Some(4));
    }
}
