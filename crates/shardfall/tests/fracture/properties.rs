//! Property tests over random solids, patterns and placements: every invariant of
//! [`check_set`]; and the metamorphic one: moving the mesh and the placement together
//! (a rotation, a translation) moves the fragments with them and changes nothing else.
//! The metamorphic test puts the mesh on the cutter's grid first (see
//! [`snapped_to_grid`]), so that the moved copy is the same exact input.

use super::support::{
    cases, centre_and_diagonal, check_set, fracture, rotated, rotation_from, snapped_to_grid,
    with_surfaces,
};
use glam::DVec3;
use proptest::prelude::*;
use shardfall::mesh::primitives::{box_at, cuboid, icosphere, union_of_disjoint};
use shardfall::mesh::Mesh;
use shardfall::prelude::*;
use shardfall_testkit::fixtures;

/// The solids of the property tests (small `Debug`, so shrunk cases print readably).
#[derive(Clone, Debug)]
pub enum Solid {
    Cuboid(DVec3),
    BoxAt(DVec3, DVec3),
    Icosphere(u32, f64),
    /// Two boxes side by side along `x`, `gap` apart.
    TwoBoxes(DVec3, DVec3, f64),
    /// testkit's L-shaped prism (non-convex).
    LShape,
    /// testkit's torus (genus 1): tube radius (ring radius 1), segments.
    Torus(f64, u32, u32),
}

impl Solid {
    pub fn mesh(&self) -> Mesh {
        with_surfaces(match *self {
            Solid::Cuboid(h) => cuboid(h),
            Solid::BoxAt(lo, ext) => box_at(lo, lo + ext),
            Solid::Icosphere(level, r) => icosphere(level, r),
            Solid::TwoBoxes(a, b, gap) => {
                let first = box_at(-a, a);
                let x = a.x + gap + b.x;
                union_of_disjoint(&[
                    first,
                    box_at(DVec3::new(x, 0.0, 0.0) - b, DVec3::new(x, 0.0, 0.0) + b),
                ])
            }
            Solid::LShape => fixtures::l_shape(),
            Solid::Torus(r, n, m) => fixtures::torus(r, 1.0, n, m),
        })
    }
}

fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = DVec3> {
    (lo..hi, lo..hi, lo..hi).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

pub fn arb_solid() -> impl Strategy<Value = Solid> {
    prop_oneof![
        vec3(0.05, 2.0).prop_map(Solid::Cuboid),
        (vec3(-2.0, 2.0), vec3(0.05, 3.0)).prop_map(|(lo, e)| Solid::BoxAt(lo, e)),
        (1u32..=3, 0.1f64..3.0).prop_map(|(l, r)| Solid::Icosphere(l, r)),
        (vec3(0.1, 1.0), vec3(0.1, 1.0), 0.001f64..1.0)
            .prop_map(|(a, b, g)| Solid::TwoBoxes(a, b, g)),
        Just(Solid::LShape),
        (0.1f64..0.6, 6u32..14, 8u32..20).prop_map(|(r, n, m)| Solid::Torus(r, n, m)),
    ]
}

pub fn arb_packing() -> impl Strategy<Value = SitePacking> {
    prop_oneof![
        Just(SitePacking::Uniform),
        (0.0f64..3.0).prop_map(|strength| SitePacking::Centered { strength }),
    ]
}

/// A blast for `mesh`: centre anywhere in or near its bounds (`offset` in `[-1, 1]³`
/// of 0.75 diagonals), radius `10^log_radius` diagonals, rotation from `u`.
pub fn blast(mesh: &Mesh, offset: DVec3, log_radius: f64, u: [f64; 3]) -> Placement {
    let (c, diag) = centre_and_diagonal(mesh);
    Placement {
        scale: diag * 10f64.powf(log_radius),
        rotation: rotation_from(u),
        translation: c + offset * 0.75 * diag,
    }
}

/// `log10` of 0.05 and 5.
pub const LOG_RADIUS: std::ops::Range<f64> = -1.301..0.699;

fn unit3() -> impl Strategy<Value = [f64; 3]> {
    [0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(64), failure_persistence: None, ..ProptestConfig::default() })]

    /// Closed, outward fragments inside their cells that fill the mesh and conform.
    #[test]
    fn fragments_are_closed_inside_their_cells_and_fill_the_mesh(
        solid in arb_solid(),
        cells in 1usize..=80,
        seed in any::<u64>(),
        packing in arb_packing(),
        offset in vec3(-1.0, 1.0),
        log_radius in LOG_RADIUS,
        u in unit3(),
    ) {
        let mesh = solid.mesh();
        let pattern = Pattern::concrete(cells, seed, packing).unwrap();
        let placement = blast(&mesh, offset, log_radius, u);
        let set = fracture("property", &mesh, &pattern, &placement).map_err(TestCaseError::fail)?;
        check_set(&mesh, &pattern, &placement, &set).map_err(TestCaseError::fail)?;
    }
}

/// Compares a fracture with one of the same input moved by `motion` (applied to points).
fn same_up_to(
    a: &FragmentSet,
    b: &FragmentSet,
    motion: impl Fn(DVec3) -> DVec3,
    volume: f64,
    diag: f64,
) -> Result<(), String> {
    if a.fragments.len() != b.fragments.len() {
        return Err(format!(
            "{} fragments, then {}",
            a.fragments.len(),
            b.fragments.len()
        ));
    }
    for (i, (fa, fb)) in a.fragments.iter().zip(&b.fragments).enumerate() {
        if fa.cell != fb.cell || fa.mesh.triangle_count() != fb.mesh.triangle_count() {
            return Err(format!(
                "fragment {i}: cell {} with {} triangles, then cell {} with {}",
                fa.cell,
                fa.mesh.triangle_count(),
                fb.cell,
                fb.mesh.triangle_count()
            ));
        }
        if (fa.mass.volume - fb.mass.volume).abs() > 1e-9 * volume {
            return Err(format!(
                "fragment {i}: volume {}, then {}",
                fa.mass.volume, fb.mass.volume
            ));
        }
        let moved = motion(fa.mass.centroid);
        if (moved - fb.mass.centroid).length() > 1e-9 * diag {
            return Err(format!(
                "fragment {i}: centroid {moved} expected, got {}",
                fb.mass.centroid
            ));
        }
    }
    let pairs = |s: &FragmentSet| s.bonds.iter().map(|b| (b.a, b.b)).collect::<Vec<_>>();
    if pairs(a) != pairs(b) {
        return Err("the bonds differ".into());
    }
    for (ba, bb) in a.bonds.iter().zip(&b.bonds) {
        if (ba.area - bb.area).abs() > 1e-9 * diag * diag {
            return Err(format!(
                "bond ({}, {}): area {}, then {}",
                ba.a, ba.b, ba.area, bb.area
            ));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), failure_persistence: None, ..ProptestConfig::default() })]

    /// Rotating (about the origin) or translating mesh and placement together gives the
    /// same fragments, moved: same count, cells, bonds; volumes within 1e-9.
    #[test]
    fn moving_mesh_and_placement_together_changes_nothing(
        solid in arb_solid(),
        cells in 1usize..=64,
        seed in any::<u64>(),
        offset in vec3(-1.0, 1.0),
        log_radius in LOG_RADIUS,
        u in unit3(),
        turn in unit3(),
        shift in vec3(-100.0, 100.0),
    ) {
        let mesh = solid.mesh();
        let pattern = Pattern::concrete(cells, seed, SitePacking::Uniform).unwrap();
        let placement = blast(&mesh, offset, log_radius, u);
        let mesh = snapped_to_grid(&mesh, &placement);
        let volume = mesh.signed_volume();
        let (_, diag) = centre_and_diagonal(&mesh);
        let base = fracture("base", &mesh, &pattern, &placement).map_err(TestCaseError::fail)?;

        let r = rotation_from(turn);
        let turned = Placement {
            rotation: (r * placement.rotation).normalize(),
            translation: r * placement.translation,
            ..placement
        };
        let set = fracture("rotated", &rotated(&mesh, r), &pattern, &turned).map_err(TestCaseError::fail)?;
        same_up_to(&base, &set, |p| r * p, volume, diag)
            .map_err(|e| TestCaseError::fail(format!("rotated by {r}: {e}")))?;

        let moved = Placement { translation: placement.translation + shift, ..placement };
        let set = fracture("translated", &mesh.clone().translated(shift), &pattern, &moved)
            .map_err(TestCaseError::fail)?;
        same_up_to(&base, &set, |p| p + shift, volume, diag)
            .map_err(|e| TestCaseError::fail(format!("translated by {shift}: {e}")))?;
    }
}
