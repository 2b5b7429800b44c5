//! Items grouped by a dense key with a stable counting sort.

/// The indices `0..keys.len()` grouped by their key (`keys[i] < n`): `order[start[k]..
/// start[k + 1]]` are the indices with key `k`, ascending.
pub(crate) fn by_key(keys: &[u32], n: usize) -> (Vec<usize>, Vec<u32>) {
    let mut start = vec![0usize; n + 1];
    for &k in keys {
        start[k as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut next = start.clone();
    let mut order = vec![0u32; keys.len()];
    for (i, &k) in keys.iter().enumerate() {
        order[next[k as usize]] = i as u32;
        next[k as usize] += 1;
    }
    (start, order)
}

#[cfg(test)]
mod tests {
    use super::by_key;

    #[test]
    fn groups_are_stable_and_complete() {
        let keys = [2u32, 0, 2, 1, 0, 2];
        let (start, order) = by_key(&keys, 4);
        assert_eq!(start, [0, 2, 3, 6, 6]);
        assert_eq!(order, [1, 4, 3, 0, 2, 5]);
        let (start, order) = by_key(&[], 2);
        assert_eq!((start, order), (vec![0, 0, 0], vec![]));
    }
}
