//! Union-find over `u32` ids in a caller's `parent` slice (`parent[x] == x` for a root),
//! shared by every connected-components pass (mesh components, cap assembly, repair,
//! shells, tree splits). The lower root always wins a union, so numbering components in
//! order of their root gives them in order of their lowest member, whatever the order of
//! the unions: the output of those passes does not depend on how edges were visited.

/// `0..n`: every id its own root.
pub(crate) fn singletons(n: usize) -> Vec<u32> {
    (0..n as u32).collect()
}

/// The root of `x`, halving the path on the way.
pub(crate) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

/// Joins the sets of `a` and `b` under the lower root; false when they were one set.
pub(crate) fn union(parent: &mut [u32], a: u32, b: u32) -> bool {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return false;
    }
    parent[ra.max(rb) as usize] = ra.min(rb);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lower_root_wins_whatever_the_order() {
        let mut p = singletons(6);
        assert!(union(&mut p, 5, 3));
        assert!(union(&mut p, 4, 5));
        assert!(!union(&mut p, 3, 4));
        assert!(union(&mut p, 1, 0));
        for x in [3, 4, 5] {
            assert_eq!(find(&mut p, x), 3);
        }
        assert_eq!(find(&mut p, 1), 0);
        assert_eq!(find(&mut p, 2), 2);
    }
}
