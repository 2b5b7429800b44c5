//! Wood or leaf: by a part's terrain type, by material or part name, else by shape.

use super::grain::{sym_eigen, Moments};
use super::TreeOptions;
use crate::scene::{TerrainInfo, TerrainType};

/// What a triangle of a tree is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Class {
    /// Trunk and branches: fractured along the grain.
    Wood = 0,
    /// Leaves, cards, canopy volumes: released whole.
    Leaf = 1,
}

/// Word beginnings that mark leaves in material and node names.
pub(crate) const LEAF_WORDS: [&str; 7] = [
    "leaf", "leaves", "foliage", "needle", "frond", "card", "canopy",
];
/// Word beginnings that mark wood in material and node names.
pub(crate) const WOOD_WORDS: [&str; 5] = ["bark", "trunk", "branch", "wood", "stem"];

/// The class a part's own terrain type gives: `TreeLeaf` and `TreeWood` decide, every
/// other type (or none) leaves the part to names and shape.
pub(crate) fn class_of_info(info: Option<&TerrainInfo>) -> Option<Class> {
    match info?.terrain {
        TerrainType::TreeLeaf => Some(Class::Leaf),
        TerrainType::TreeWood => Some(Class::Wood),
        _ => None,
    }
}

/// The class a name gives. The name is cut into words at every non-alphanumeric
/// character, at letter/digit changes and before an upper-case letter that follows a
/// lower-case one (`OakLeaves_02` → `oak`, `leaves`, `02`); a word that begins with one
/// of [`LEAF_WORDS`] or [`WOOD_WORDS`] votes for its class (case-insensitive). `None`
/// when no word votes or both classes get a vote (`leaf_and_branch`).
pub(crate) fn class_of_name(name: &str) -> Option<Class> {
    let (mut leaf, mut wood) = (false, false);
    let mut word = String::new();
    let mut judge = |word: &mut String| {
        if !word.is_empty() {
            leaf |= LEAF_WORDS.iter().any(|k| word.starts_with(k));
            wood |= WOOD_WORDS.iter().any(|k| word.starts_with(k));
            word.clear();
        }
    };
    let mut prev: Option<char> = None;
    for ch in name.chars() {
        let boundary = match prev {
            None => false,
            Some(p) => {
                !ch.is_alphanumeric()
                    || (p.is_alphabetic() != ch.is_alphabetic())
                    || (p.is_lowercase() && ch.is_uppercase())
            }
        };
        if boundary || !ch.is_alphanumeric() {
            judge(&mut word);
        }
        if ch.is_alphanumeric() {
            word.extend(ch.to_lowercase());
        }
        prev = Some(ch);
    }
    judge(&mut word);
    match (leaf, wood) {
        (true, false) => Some(Class::Leaf),
        (false, true) => Some(Class::Wood),
        _ => None,
    }
}

/// The shape measures of one connected component, from its area-weighted moments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Shape {
    /// √(λ3/λ2): 0 for a flat sheet.
    pub flatness: f64,
    /// √(λ1/λ2): 1 for a round blob or a square card, large for a tube.
    pub elongation: f64,
    /// |Σ A n| / Σ A: 1 for a flat card, 0 for a closed surface or a full tube.
    pub coherence: f64,
    /// Boundary length / √area: 0 for a closed surface.
    pub opening: f64,
}

impl Shape {
    pub(crate) fn of(m: &Moments, boundary_length: f64) -> Option<Shape> {
        if m.area.is_nan() || m.area <= 0.0 {
            return None;
        }
        let (l, _) = sym_eigen(m.covariance());
        let l2 = l[1].max(0.0);
        if l2.is_nan() || l2 <= 0.0 {
            return None;
        }
        Some(Shape {
            flatness: (l[2].max(0.0) / l2).sqrt(),
            elongation: (l[0].max(0.0) / l2).sqrt(),
            coherence: m.vector_area.length() / m.area,
            opening: boundary_length / m.area.sqrt(),
        })
    }

    /// Leaf when a flat sheet (a card), a bent sheet (a frond) or a closed, round volume
    /// (a low-poly canopy); wood otherwise (tubes: trunks, branches, twigs).
    pub(crate) fn class(&self, options: &TreeOptions) -> Class {
        let sheet = self.flatness <= options.sheet_flatness;
        let frond = self.coherence >= options.sheet_coherence;
        let canopy =
            self.opening <= options.blob_opening && self.elongation <= options.blob_elongation;
        if sheet || frond || canopy {
            Class::Leaf
        } else {
            Class::Wood
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(class_of_name("leaf"), Some(Class::Leaf));
        assert_eq!(class_of_name("OakLeaves_02"), Some(Class::Leaf));
        assert_eq!(class_of_name("M_Foliage"), Some(Class::Leaf));
        assert_eq!(class_of_name("pine-needles"), Some(Class::Leaf));
        assert_eq!(class_of_name("leafcards"), Some(Class::Leaf));
        assert_eq!(class_of_name("bark"), Some(Class::Wood));
        assert_eq!(class_of_name("branches"), Some(Class::Wood));
        assert_eq!(class_of_name("TreeTrunk"), Some(Class::Wood));
        assert_eq!(class_of_name("BARK.001"), Some(Class::Wood));
        assert_eq!(class_of_name("ParticleSystem"), None);
        assert_eq!(class_of_name("color_main"), None);
        assert_eq!(class_of_name("material_0"), None);
        assert_eq!(class_of_name("leaf_and_branch"), None);
        assert_eq!(class_of_name(""), None);
    }
}

#[cfg(test)]
mod shape_tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_tilted_card_is_flat() {
        let o = DVec3::new(3.0, 10.0, -2.0);
        let u = DVec3::new(0.6, 0.8, 0.0);
        let v = DVec3::new(0.0, 0.0, 1.0);
        let p = [o, o + u, o + u + v, o + v];
        let mut m = Moments::default();
        m.add(p[0], p[1], p[2]);
        m.add(p[0], p[2], p[3]);
        let (l, _) = sym_eigen(m.covariance());
        let s = Shape::of(&m, 4.0).unwrap();
        assert!(s.flatness < 1e-6, "{s:?} {l:?} {:?}", m.covariance());
    }
}

#[cfg(test)]
mod tube_tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_stick_is_long() {
        let m =
            crate::mesh::primitives::box_at(DVec3::new(5.0, 1.0, 5.0), DVec3::new(5.1, 3.0, 5.1));
        let mut mo = Moments::default();
        let o = m.positions[0];
        for t in 0..m.triangle_count() {
            let [a, b, c] = m.triangle(t);
            mo.add(a - o, b - o, c - o);
        }
        let (l, v) = sym_eigen(mo.covariance());
        let s = Shape::of(&mo, 0.0).unwrap();
        assert!(
            s.elongation > 5.0,
            "{s:?} {l:?} {v:?} {:?}",
            mo.covariance()
        );
    }
}
