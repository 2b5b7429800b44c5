//! Which level of detail of a tree is kept: the most detailed one.

use crate::scene::SceneObject;

/// Splits a level-of-detail suffix off a node name: `"Oak_LOD1"` → `("Oak", 1)`.
///
/// The suffix is `LOD` (any case) followed by one or more decimal digits at the very end
/// of the name, optionally preceded by one separator: `_`, `-`, `.` or a space, which is
/// dropped. `"OakLOD2"` → `("Oak", 2)`, `"pine.lod0"` → `("pine", 0)`, `"LOD3"` →
/// `("", 3)`, `"Oak_LOD01"` → `("Oak", 1)`. Names without such a suffix (`"Oak"`,
/// `"Oak_LOD"`, `"Oak_LOD1_bark"`) and numbers that do not fit a `u32` give `None`.
///
/// Scene loaders use it to group sibling nodes (`Oak_LOD0`, `Oak_LOD1`, ...) into one
/// [`SceneObject`] named by the base; [`select_lod`] uses it to rank levels.
#[must_use]
pub fn lod_suffix(name: &str) -> Option<(&str, u32)> {
    let bytes = name.as_bytes();
    let digits = bytes
        .iter()
        .rev()
        .take_while(|b| b.is_ascii_digit())
        .count();
    if digits == 0 || bytes.len() < digits + 3 {
        return None;
    }
    let digit_start = bytes.len() - digits;
    let lod_start = digit_start - 3;
    if !bytes[lod_start..digit_start].eq_ignore_ascii_case(b"lod") {
        return None;
    }
    // Every byte from `lod_start` on is ASCII, so these are character boundaries.
    let level: u32 = name[digit_start..].parse().ok()?;
    let mut base = &name[..lod_start];
    if let Some(stripped) = base
        .strip_suffix('_')
        .or_else(|| base.strip_suffix('-'))
        .or_else(|| base.strip_suffix('.'))
        .or_else(|| base.strip_suffix(' '))
    {
        base = stripped;
    }
    Some((base, level))
}

/// Index in `object.lods` of the most detailed level of detail, the one a destroyed tree
/// keeps (the others are discarded, as in the paper).
///
/// `object.lods` is documented most-detailed-first, but names are trusted over order:
/// among the levels whose name carries a [`lod_suffix`], the one with the smallest number
/// wins; when no name has a suffix, or several share the smallest number, the level with
/// the most triangles wins, and among equals the first. An object without levels gives 0
/// (which [`TreeCache::split`](super::TreeCache::split) reports as
/// [`TreeError::NoLods`](super::TreeError::NoLods)). Cost: one pass over the level names
/// and part triangle counts, independent of mesh size.
#[must_use]
pub fn select_lod(object: &SceneObject) -> usize {
    let triangles = |i: usize| -> usize {
        object.lods[i]
            .parts
            .iter()
            .map(|p| p.mesh.triangle_count())
            .sum()
    };
    let best_level = object
        .lods
        .iter()
        .filter_map(|l| lod_suffix(&l.name).map(|(_, n)| n))
        .min();
    let candidates = (0..object.lods.len()).filter(|&i| match best_level {
        Some(n) => lod_suffix(&object.lods[i].name).is_some_and(|(_, m)| m == n),
        None => true,
    });
    let mut best: Option<(usize, usize)> = None;
    for i in candidates {
        let t = triangles(i);
        if best.is_none_or(|(_, bt)| t > bt) {
            best = Some((i, t));
        }
    }
    best.map_or(0, |(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suffixes() {
        assert_eq!(lod_suffix("Oak_LOD1"), Some(("Oak", 1)));
        assert_eq!(lod_suffix("Oak_lod1"), Some(("Oak", 1)));
        assert_eq!(lod_suffix("Oak-LOD2"), Some(("Oak", 2)));
        assert_eq!(lod_suffix("Oak.LOD0"), Some(("Oak", 0)));
        assert_eq!(lod_suffix("Oak LOD0"), Some(("Oak", 0)));
        assert_eq!(lod_suffix("OakLOD3"), Some(("Oak", 3)));
        assert_eq!(lod_suffix("LOD0"), Some(("", 0)));
        assert_eq!(lod_suffix("Oak_LOD01"), Some(("Oak", 1)));
        assert_eq!(lod_suffix("Oak__LOD1"), Some(("Oak_", 1)));
        assert_eq!(lod_suffix("Oak"), None);
        assert_eq!(lod_suffix("Oak_LOD"), None);
        assert_eq!(lod_suffix("Oak_LOD1_bark"), None);
        assert_eq!(lod_suffix("OD1"), None);
        assert_eq!(lod_suffix("Oak_LOD99999999999"), None);
        assert_eq!(lod_suffix("é_LOD99999999999"), None);
        assert_eq!(lod_suffix("é_LOD2"), Some(("é", 2)));
        assert_eq!(lod_suffix("éLOD2"), Some(("é", 2)));
        assert_eq!(lod_suffix("é2"), None);
        assert_eq!(lod_suffix("Eiche_äLOD1"), Some(("Eiche_ä", 1)));
        assert_eq!(lod_suffix(""), None);
    }
}
