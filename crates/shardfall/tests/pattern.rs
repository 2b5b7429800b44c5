//! Pattern invariants: what the exact cutter and every program relying on a seed need.
//!
//! - Determinism: the same arguments give the same JSON bytes (pinned by a digest), and
//!   `from_json(to_json(p))` is `p` bit for bit.
//! - Contract: a plane with `neighbor = j` is the perpendicular bisector of the two sites
//!   (wood: of their `x, y`, normal `z` exactly 0), and cell `j` stores the bit-identical
//!   plane with the normal exactly negated. Split planes are exactly `±Z`.
//! - Tiling: the cells cover space without overlap or gap (volumes inside a box add up;
//!   sampled points lie in exactly one cell, the nearest site's for concrete).
//! - Errors: every malformed file is refused with a typed error naming the place.
//!
//! Index: determinism · validity (concrete, wood, property test) · contract · tiling ·
//! packing · files and their errors · library.

use glam::DVec3;
use proptest::prelude::*;
use sha2::{Digest, Sha256};
use shardfall::math::rng::Rng;
use shardfall::pattern::{
    Material, Pattern, PatternError, PatternLibrary, PatternPlane, SitePacking, MAX_CELLS,
};

const CENTERED: SitePacking = SitePacking::Centered { strength: 2.0 };

fn concrete(n: usize, seed: u64) -> Pattern {
    Pattern::concrete(n, seed, SitePacking::Uniform).unwrap()
}

fn bits(v: DVec3) -> [u64; 3] {
    v.to_array().map(f64::to_bits)
}

/// Every number of two patterns compared by its bits (`PartialEq` would let `-0.0`
/// equal `0.0`).
fn assert_bit_identical(a: &Pattern, b: &Pattern) {
    assert_eq!(a.material, b.material);
    assert_eq!(a.seed, b.seed);
    assert_eq!(a.grain.map(bits), b.grain.map(bits));
    assert_eq!(a.cells.len(), b.cells.len());
    for (ca, cb) in a.cells.iter().zip(&b.cells) {
        assert_eq!(bits(ca.site), bits(cb.site));
        assert_eq!(ca.planes.len(), cb.planes.len());
        for (pa, pb) in ca.planes.iter().zip(&cb.planes) {
            assert_eq!(bits(pa.point), bits(pb.point));
            assert_eq!(bits(pa.normal), bits(pb.normal));
            assert_eq!(pa.neighbor, pb.neighbor);
        }
    }
}

fn mirror(p: &Pattern, i: usize, j: usize) -> &PatternPlane {
    p.cells[j]
        .planes
        .iter()
        .find(|q| q.neighbor == i as i32)
        .unwrap_or_else(|| panic!("cell {j} has no plane towards {i}"))
}

/// The contract, checked exactly against how the generators compute it.
fn assert_contract(p: &Pattern) {
    let wood = p.grain.is_some();
    for (i, cell) in p.cells.iter().enumerate() {
        for plane in cell.planes.iter().filter(|q| q.neighbor >= 0) {
            let j = plane.neighbor as usize;
            let m = mirror(p, i, j);
            assert_eq!(bits(plane.point), bits(m.point), "point of {i}|{j}");
            assert_eq!(bits(-plane.normal), bits(m.normal), "normal of {i}|{j}");
            // The pair is computed once, from the lower index.
            let (lo, hi) = (i.min(j), i.max(j));
            let (sl, sh) = (p.cells[lo].site, p.cells[hi].site);
            let (mut d, mut mid) = (sh - sl, (sl + sh) * 0.5);
            if wood {
                d.z = 0.0;
                mid.z = 0.0;
            }
            let n = if i == lo {
                d.normalize()
            } else {
                -d.normalize()
            };
            assert_eq!(bits(plane.normal), bits(n), "bisector normal of {i}|{j}");
            assert_eq!(bits(plane.point), bits(mid), "bisector point of {i}|{j}");
        }
    }
}

/// Cells containing `x` (strictly, by more than `band`), or `None` if `x` is within
/// `band` of a plane deciding it.
fn cells_containing(p: &Pattern, x: DVec3, band: f64) -> Option<Vec<usize>> {
    let mut found = Vec::new();
    for (c, cell) in p.cells.iter().enumerate() {
        let mut near = false;
        let mut out = false;
        for q in &cell.planes {
            let s = q.normal.dot(x - q.point);
            if s > band {
                out = true;
                break;
            }
            near |= s >= -band;
        }
        if out {
            continue;
        }
        if near {
            return None;
        }
        found.push(c);
    }
    Some(found)
}

fn sample_points(seed: u64, n: usize, half: f64) -> Vec<DVec3> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            DVec3::new(
                rng.range(-half, half),
                rng.range(-half, half),
                rng.range(-half, half),
            )
        })
        .collect()
}

// ---- determinism ----------------------------------------------------------------------

#[test]
fn same_seed_same_bytes() {
    for packing in [SitePacking::Uniform, CENTERED] {
        let a = Pattern::concrete(64, 7, packing).unwrap().to_json();
        let b = Pattern::concrete(64, 7, packing).unwrap().to_json();
        assert_eq!(a, b);
    }
    assert_eq!(
        Pattern::wood(16, 7).unwrap().to_json(),
        Pattern::wood(16, 7).unwrap().to_json()
    );
}

/// Pins the bytes: a change here changes every saved fracture, so it must be deliberate.
#[test]
fn pinned_digests() {
    let digest = |s: String| format!("{:x}", Sha256::digest(s.as_bytes()));
    let got = [
        digest(concrete(64, 7).to_json()),
        digest(Pattern::concrete(32, 9, CENTERED).unwrap().to_json()),
        digest(Pattern::wood(16, 7).unwrap().to_json()),
    ];
    let want = [
        "9c9b93feb2e66272cc0c258aaaed69516b0ab3774d5a427661707b10eb201660",
        "d4ce33c3eb7898e9b69521eeb04b378be3789c548c489e0a85e4eeaf0468b219",
        "ae474b6ff3fb3355232e36a11fddcc12a1b7eaf806454d597b00eee75b4a11d9",
    ];
    assert_eq!(got, want);
}

#[test]
fn different_seeds_differ() {
    assert_ne!(concrete(32, 1).to_json(), concrete(32, 2).to_json());
    assert_ne!(
        Pattern::wood(12, 1).unwrap().to_json(),
        Pattern::wood(12, 2).unwrap().to_json()
    );
    assert_ne!(
        concrete(32, 0).cells[0].site,
        concrete(32, u64::MAX).cells[0].site
    );
}

#[test]
fn json_round_trip_is_bit_identical() {
    for p in [
        concrete(1, 3),
        concrete(64, 3),
        Pattern::concrete(64, 5, CENTERED).unwrap(),
        Pattern::wood(48, 3).unwrap(),
    ] {
        let text = p.to_json();
        let q = Pattern::from_json(&text).unwrap();
        assert_bit_identical(&p, &q);
        assert_eq!(q.to_json(), text);
    }
}

// ---- validity ---------------------------------------------------------------------------

#[test]
fn concrete_patterns_validate() {
    for n in [1, 2, 16, 64, 256] {
        for packing in [SitePacking::Uniform, CENTERED] {
            let p = Pattern::concrete(n, 11, packing).unwrap();
            let r = p
                .validate()
                .unwrap_or_else(|e| panic!("{n} cells {packing:?}: {e}"));
            assert_eq!(r.cells, n);
            assert!(r.min_cell_volume > 0.0);
            assert!((r.box_volume - 64.0).abs() <= 64e-9);
            assert!(r.bounded_cells < n, "outer cells are unbounded");
            assert!(r.samples_skipped < r.samples / 100);
            assert_eq!(p.grain, None);
            assert_eq!(p.material, Material::Concrete);
        }
    }
}

#[test]
fn small_concrete_shapes() {
    let one = concrete(1, 5);
    assert!(one.cells[0].planes.is_empty());
    let two = concrete(2, 5);
    assert_eq!(two.cells[0].planes.len(), 1);
    assert_eq!(two.cells[1].planes.len(), 1);
    // With many sites, some inner cells are closed.
    assert!(concrete(256, 5).validate().unwrap().bounded_cells > 50);
}

#[test]
fn wood_patterns_validate() {
    for n in [3, 16, 48] {
        let p = Pattern::wood(n, 13).unwrap();
        let r = p.validate().unwrap_or_else(|e| panic!("wood {n}: {e}"));
        assert_eq!(p.len(), 3 * n.div_ceil(3));
        assert_eq!(r.cells, p.len());
        assert_eq!(r.split_planes, 4 * p.len() / 3);
        // Only middle pieces of inner columns are closed.
        assert!(r.bounded_cells <= p.len() / 3);
        assert_eq!(p.grain, Some(DVec3::Z));
        assert_eq!(p.material, Material::Wood);
    }
}

#[test]
fn generator_limits() {
    for n in [0, MAX_CELLS + 1] {
        assert!(matches!(
            Pattern::concrete(n, 1, SitePacking::Uniform),
            Err(PatternError::CellCount { .. })
        ));
        assert!(matches!(
            Pattern::wood(n, 1),
            Err(PatternError::CellCount { .. })
        ));
    }
    for strength in [-0.5, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            Pattern::concrete(8, 1, SitePacking::Centered { strength }),
            Err(PatternError::Packing { .. })
        ));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn any_seed_validates(seed in any::<u64>(), n in 1usize..40, strength in 0.0f64..3.0) {
        let p = Pattern::concrete(n, seed, SitePacking::Uniform).unwrap();
        prop_assert!(p.validate().is_ok(), "{:?}", p.validate());
        let p = Pattern::concrete(n, seed, SitePacking::Centered { strength }).unwrap();
        prop_assert!(p.validate().is_ok(), "{:?}", p.validate());
        let p = Pattern::wood(n, seed).unwrap();
        prop_assert!(p.validate().is_ok(), "{:?}", p.validate());
    }
}

// ---- contract ---------------------------------------------------------------------------

#[test]
fn neighbors_symmetric_and_bisectors_exact() {
    for p in [
        concrete(2, 1),
        concrete(64, 1),
        Pattern::concrete(256, 1, CENTERED).unwrap(),
        Pattern::wood(3, 1).unwrap(),
        Pattern::wood(48, 1).unwrap(),
    ] {
        assert_contract(&p);
    }
}

#[test]
fn wood_planes_are_exact() {
    let p = Pattern::wood(48, 21).unwrap();
    for (c, cell) in p.cells.iter().enumerate() {
        let (column, level) = (c / 3, c % 3);
        let splits: Vec<_> = cell.planes.iter().filter(|q| q.neighbor < 0).collect();
        assert_eq!(splits.len(), if level == 1 { 2 } else { 1 });
        for q in &cell.planes {
            if q.neighbor >= 0 {
                assert_eq!(q.normal.z, 0.0, "side normal z of cell {c}");
                assert_eq!(q.point.z, 0.0);
                // Same level of the neighbouring column.
                assert_eq!(q.neighbor as usize % 3, level);
                assert_ne!(q.neighbor as usize / 3, column);
            } else {
                assert!(q.normal == DVec3::Z || q.normal == -DVec3::Z);
                assert_eq!(q.normal.x, 0.0);
                assert_eq!(q.normal.y, 0.0);
            }
        }
        // Pieces of a column share its x, y; sites ordered bottom to top.
        let base = &p.cells[3 * column];
        assert_eq!(cell.site.x.to_bits(), base.site.x.to_bits());
        assert_eq!(cell.site.y.to_bits(), base.site.y.to_bits());
    }
    for column in 0..p.len() / 3 {
        let [bottom, middle, top] = [0, 1, 2].map(|l| &p.cells[3 * column + l]);
        let split = |c: &shardfall::pattern::Cell, n: DVec3| {
            *c.planes
                .iter()
                .find(|q| q.neighbor < 0 && q.normal == n)
                .unwrap()
        };
        let (b_up, m_down) = (split(bottom, DVec3::Z), split(middle, -DVec3::Z));
        let (m_up, t_down) = (split(middle, DVec3::Z), split(top, -DVec3::Z));
        for (a, b) in [(b_up, m_down), (m_up, t_down)] {
            assert_eq!(bits(a.point), bits(b.point));
            assert_eq!(bits(-a.normal), bits(b.normal));
        }
        let (h1, h2) = (b_up.point.z, m_up.point.z);
        assert!(
            -0.9 < h1 && h1 < h2 && h2 < 0.9 && h2 - h1 >= 0.2,
            "{h1} {h2}"
        );
        assert!(bottom.site.z < h1 && h1 < middle.site.z && middle.site.z < h2 && h2 < top.site.z);
    }
}

// ---- tiling -----------------------------------------------------------------------------

#[test]
fn box_volume_is_tiled() {
    for p in [
        concrete(64, 2),
        Pattern::concrete(256, 2, CENTERED).unwrap(),
        Pattern::wood(48, 2).unwrap(),
    ] {
        let r = p.validate().unwrap();
        assert!((r.box_volume - 64.0).abs() <= 64e-9, "{}", r.box_volume);
    }
}

#[test]
fn sampled_points_lie_in_the_nearest_sites_cell() {
    for p in [
        concrete(64, 4),
        Pattern::concrete(256, 4, CENTERED).unwrap(),
    ] {
        for x in sample_points(99, 4000, 3.0) {
            let Some(found) = cells_containing(&p, x, 1e-9) else {
                continue;
            };
            assert_eq!(found.len(), 1, "{x} lies in {found:?}");
            let nearest = (0..p.len())
                .min_by(|&a, &b| {
                    (p.cells[a].site - x)
                        .length()
                        .total_cmp(&(p.cells[b].site - x).length())
                })
                .unwrap();
            assert_eq!(found[0], nearest, "{x}");
        }
    }
}

#[test]
fn wood_points_lie_in_the_nearest_column_at_their_height() {
    let p = Pattern::wood(30, 8).unwrap();
    for x in sample_points(98, 4000, 3.0) {
        let Some(found) = cells_containing(&p, x, 1e-9) else {
            continue;
        };
        assert_eq!(found.len(), 1, "{x} lies in {found:?}");
        let xy = |v: DVec3| DVec3::new(v.x, v.y, 0.0);
        let column = (0..p.len() / 3)
            .min_by(|&a, &b| {
                (xy(p.cells[3 * a].site) - xy(x))
                    .length()
                    .total_cmp(&(xy(p.cells[3 * b].site) - xy(x)).length())
            })
            .unwrap();
        assert_eq!(found[0] / 3, column, "{x}");
    }
}

// ---- packing ----------------------------------------------------------------------------

#[test]
fn centered_packing_packs() {
    let mean_radius =
        |p: &Pattern| p.cells.iter().map(|c| c.site.length()).sum::<f64>() / p.len() as f64;
    let uniform = mean_radius(&concrete(256, 6));
    let centered = mean_radius(&Pattern::concrete(256, 6, CENTERED).unwrap());
    // Uniform in the ball: 3/4; strength 2 gives radius u^1: 1/2.
    assert!((uniform - 0.75).abs() < 0.05, "{uniform}");
    assert!((centered - 0.5).abs() < 0.05, "{centered}");
    for p in [
        concrete(256, 6),
        Pattern::concrete(256, 6, CENTERED).unwrap(),
    ] {
        assert!(p.cells.iter().all(|c| c.site.length() <= 1.0));
    }
}

// ---- files and their errors -------------------------------------------------------------

#[test]
fn file_layout() {
    let text = concrete(4, 7).to_json();
    assert!(text.starts_with(
        "{\"format\": \"shardfall-pattern\", \"version\": 1, \"material\": \"concrete\", \"seed\": 7, \"cells\": ["
    ));
    assert!(!text.contains("grain"));
    let wood = Pattern::wood(3, 7).unwrap().to_json();
    assert!(
        wood.contains("\"material\": \"wood\", \"seed\": 7, \"grain\": [0.0, 0.0, 1.0], \"cells\"")
    );
}

#[test]
fn save_and_load() {
    let dir = std::env::temp_dir().join(format!("shardfall-pattern-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("p.json");
    let p = Pattern::wood(9, 1).unwrap();
    p.save(&path).unwrap();
    assert_bit_identical(&p, &Pattern::load(&path).unwrap());
    let missing = Pattern::load(dir.join("missing.json"));
    assert!(matches!(missing, Err(PatternError::Io { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `concrete(4, 7)` as JSON with `edit` applied to the text.
fn edited(edit: impl Fn(String) -> String) -> Result<Pattern, PatternError> {
    Pattern::from_json(&edit(concrete(4, 7).to_json()))
}

/// The first occurrence of `key` followed by its array value, e.g. `"site": [..]`.
fn replace_first_array(text: &str, key: &str, with: &str) -> String {
    let start = text.find(&format!("\"{key}\": [")).unwrap() + key.len() + 4;
    let end = start + text[start..].find(']').unwrap() + 1;
    format!("{}{}{}", &text[..start], with, &text[end..])
}

#[test]
fn malformed_files_are_refused() {
    let err = |r: Result<Pattern, PatternError>| r.unwrap_err();
    assert!(matches!(
        err(Pattern::from_json("{\"format\": ")),
        PatternError::Json { .. }
    ));
    assert!(matches!(
        err(Pattern::from_json("[]")),
        PatternError::Format { .. }
    ));
    assert!(matches!(
        err(edited(|t| t.replace("shardfall-pattern", "shardfall-mesh"))),
        PatternError::Format { .. }
    ));
    assert_eq!(
        err(edited(|t| t.replace("\"version\": 1", "\"version\": 2"))),
        PatternError::Version { found: 2 }
    );
    assert!(matches!(
        err(edited(|t| t.replace("\"version\": 1", "\"version\": \"1\""))),
        PatternError::Format { .. }
    ));
    assert_eq!(
        err(edited(|t| t.replace("\"concrete\"", "\"glass\""))),
        PatternError::UnknownMaterial("glass".into())
    );
    assert!(matches!(
        err(edited(|t| t.replace("\"seed\": 7", "\"seed\": -7"))),
        PatternError::Format { .. }
    ));
    match err(edited(|t| replace_first_array(&t, "site", "[0.1, 0.2]"))) {
        PatternError::Format { message } => assert!(message.contains("cell 0"), "{message}"),
        other => panic!("{other:?}"),
    }
    match err(edited(|t| {
        replace_first_array(&t, "point", "[0.1, 0.2, 0.3, 0.4]")
    })) {
        PatternError::Format { message } => {
            assert!(message.contains("cell 0 plane 0"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        err(edited(|t| replace_first_array(
            &t,
            "normal",
            "[null, 0.0, 1.0]"
        ))),
        PatternError::NonFinite {
            cell: 0,
            plane: Some(0)
        }
    );
    assert_eq!(
        err(edited(|t| replace_first_array(
            &t,
            "site",
            "[1e999, 0.0, 1.0]"
        ))),
        PatternError::NonFinite {
            cell: 0,
            plane: None
        }
    );
    assert!(matches!(
        err(edited(|t| replace_first_array(
            &t,
            "site",
            "[\"x\", 0.0, 1.0]"
        ))),
        PatternError::Format { .. }
    ));
    let neighbor =
        |n: &str| edited(|t| t.replacen("\"neighbor\": 1", &format!("\"neighbor\": {n}"), 1));
    for n in ["4", "-2", "0", "99999999999"] {
        assert!(
            matches!(
                err(neighbor(n)),
                PatternError::NeighborOutOfRange { cell: 0, .. }
            ),
            "{n}"
        );
    }
    assert!(matches!(err(neighbor("1.5")), PatternError::Format { .. }));
    assert!(matches!(
        err(edited(|t| t.replacen("\"neighbor\"", "\"neighbour\"", 1))),
        PatternError::Format { .. }
    ));
    assert_eq!(
        err(Pattern::from_json(
            "{\"format\": \"shardfall-pattern\", \"version\": 1, \"material\": \"concrete\", \
             \"seed\": 0, \"cells\": []}"
        )),
        PatternError::CellCount {
            requested: 0,
            max: MAX_CELLS + 2
        }
    );
    assert!(matches!(
        err(edited(|t| t.replace(
            "\"seed\": 7,",
            "\"seed\": 7, \"grain\": [0.0, 0.0, 1.0],"
        ))),
        PatternError::Grain { .. }
    ));
}

/// Breaks `concrete(8, 3)` with `edit` and returns the validation error.
fn broken(edit: impl Fn(&mut Pattern)) -> PatternError {
    let mut p = concrete(8, 3);
    edit(&mut p);
    let e = p.validate().unwrap_err();
    // Files go through the same checks.
    assert_eq!(Pattern::from_json(&p.to_json()).unwrap_err(), e);
    e
}

/// The index of the plane of cell `i` towards `j`.
fn plane_towards(p: &Pattern, i: usize, j: usize) -> usize {
    p.cells[i]
        .planes
        .iter()
        .position(|q| q.neighbor == j as i32)
        .unwrap()
}

#[test]
fn broken_patterns_are_refused() {
    let p = concrete(8, 3);
    let j = p.cells[0].planes[0].neighbor as usize;
    let k = plane_towards(&p, j, 0);

    // One side nudged: not bit-identical any more.
    let e = broken(|p| p.cells[0].planes[0].point.x += 1e-15);
    assert_eq!(
        e,
        PatternError::Asymmetric {
            cell: 0,
            plane: 0,
            neighbor: j
        }
    );
    // Both sides moved together: symmetric, but not the bisector.
    let e = broken(|p| {
        let n = p.cells[0].planes[0].normal;
        p.cells[0].planes[0].point += n * 1e-6;
        p.cells[j].planes[k].point = p.cells[0].planes[0].point;
    });
    assert_eq!(e, PatternError::NotBisector { cell: 0, plane: 0 });
    let e = broken(|p| {
        p.cells[0].planes[0].normal *= 1.001;
        p.cells[j].planes[k].normal = -p.cells[0].planes[0].normal;
    });
    assert!(
        matches!(
            e,
            PatternError::ZeroNormal {
                cell: 0,
                plane: 0,
                ..
            }
        ),
        "{e:?}"
    );
    let e = broken(|p| p.cells[0].planes[0].normal = DVec3::NAN);
    assert_eq!(
        e,
        PatternError::NonFinite {
            cell: 0,
            plane: Some(0)
        }
    );
    let e = broken(|p| {
        let q = p.cells[0].planes[0];
        p.cells[0].planes.push(q);
    });
    assert!(
        matches!(e, PatternError::DuplicateNeighbor { cell: 0, neighbor, .. } if neighbor == j)
    );
    // A missing face (on both sides) lets the two cells overlap.
    let e = broken(|p| {
        p.cells[0].planes.remove(0);
        p.cells[j].planes.remove(k);
    });
    assert!(matches!(e, PatternError::Overlap { .. }), "{e:?}");
    // An extra split plane through the cell (not through its site) leaves a gap.
    let e = broken(|p| {
        let s = p.cells[0].site;
        p.cells[0].planes.push(PatternPlane {
            point: s + DVec3::X * 0.01,
            normal: DVec3::X,
            neighbor: -1,
        });
    });
    assert!(matches!(e, PatternError::Gap { .. }), "{e:?}");
    let e = broken(|p| {
        let s = p.cells[0].site;
        p.cells[0].planes.push(PatternPlane {
            point: s,
            normal: DVec3::X,
            neighbor: -1,
        });
    });
    let last = p.cells[0].planes.len();
    assert_eq!(
        e,
        PatternError::SiteOutside {
            cell: 0,
            plane: last
        }
    );
    let e = broken(|p| p.grain = Some(DVec3::Z));
    assert!(matches!(e, PatternError::Grain { .. }));
}

#[test]
fn cells_outside_the_frame_are_refused() {
    // Two sites far out: the second cell starts at x = 7.5, outside the box [-2, 2]³.
    let (a, b) = (DVec3::new(5.0, 0.0, 0.0), DVec3::new(10.0, 0.0, 0.0));
    let mid = (a + b) * 0.5;
    let n = (b - a).normalize();
    let p = Pattern {
        material: Material::Concrete,
        seed: 0,
        grain: None,
        cells: vec![
            shardfall::pattern::Cell {
                site: a,
                planes: vec![PatternPlane {
                    point: mid,
                    normal: n,
                    neighbor: 1,
                }],
            },
            shardfall::pattern::Cell {
                site: b,
                planes: vec![PatternPlane {
                    point: mid,
                    normal: -n,
                    neighbor: 0,
                }],
            },
        ],
    };
    assert_eq!(
        p.validate().unwrap_err(),
        PatternError::EmptyCell { cell: 1 }
    );
}

// ---- library ----------------------------------------------------------------------------

#[test]
fn library_generates_picks_and_round_trips() {
    let mut lib = PatternLibrary::generate(Material::Concrete, 3, 16, 5).unwrap();
    for p in PatternLibrary::generate(Material::Wood, 2, 9, 5)
        .unwrap()
        .iter()
    {
        lib.add(p.clone());
    }
    assert_eq!(lib.len(), 5);
    assert_eq!(lib.patterns(Material::Concrete).len(), 3);
    assert_eq!(lib.patterns(Material::Wood).len(), 2);
    let seeds: Vec<u64> = lib
        .patterns(Material::Concrete)
        .iter()
        .map(|p| p.seed)
        .collect();
    assert!(seeds[0] != seeds[1] && seeds[1] != seeds[2]);
    // A longer library starts with the shorter one.
    let longer = PatternLibrary::generate(Material::Concrete, 4, 16, 5).unwrap();
    assert_eq!(
        &longer.patterns(Material::Concrete)[..3],
        lib.patterns(Material::Concrete)
    );

    let picked = lib.pick(Material::Wood, 77).unwrap();
    assert_eq!(picked.material, Material::Wood);
    assert_eq!(lib.pick(Material::Wood, 77).unwrap(), picked);
    let hits: std::collections::HashSet<u64> = (0..64)
        .map(|s| lib.pick(Material::Concrete, s).unwrap().seed)
        .collect();
    assert_eq!(hits.len(), 3, "every pattern gets picked");
    assert!(PatternLibrary::new().pick(Material::Concrete, 1).is_none());

    let text = lib.to_json();
    assert!(text.starts_with(
        "{\"format\": \"shardfall-pattern-library\", \"version\": 1, \"patterns\": ["
    ));
    let back = PatternLibrary::from_json(&text).unwrap();
    assert_eq!(back.to_json(), text);
    for (a, b) in lib.iter().zip(back.iter()) {
        assert_bit_identical(a, b);
    }
    let bad = text.replacen("\"neighbor\": ", "\"neighbor\": 9", 1);
    assert!(matches!(
        PatternLibrary::from_json(&bad),
        Err(PatternError::Library { index: 0, .. })
    ));
    assert!(matches!(
        PatternLibrary::from_json(&text.replace(
            "\"version\": 1, \"patterns\"",
            "\"version\": 3, \"patterns\""
        )),
        Err(PatternError::Version { found: 3 })
    ));
}

#[test]
fn builtin_libraries() {
    for m in [Material::Concrete, Material::Wood] {
        let lib = PatternLibrary::builtin(m);
        assert_eq!(lib.patterns(m).len(), 4);
        assert_eq!(lib.len(), 4);
        for p in lib.iter() {
            p.validate().unwrap();
        }
        // Built once, shared afterwards.
        assert!(std::ptr::eq(lib, PatternLibrary::builtin(m)));
    }
}
