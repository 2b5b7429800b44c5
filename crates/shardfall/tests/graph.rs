//! Support graph, contact areas and anchors: what `shardfall::graph` promises.
//!
//! The invariants guarded here:
//! - after every [`SupportGraph::release_unsupported`] every remaining piece has a path to
//!   an anchored piece, and the released pieces are exactly those that had none: the
//!   incremental release equals a full recomputation (checked against the graph's own
//!   [`SupportGraph::islands`] and against an independent union-find model) over random
//!   graphs and random sequences of additions, removals, re-fractures and anchor changes;
//! - the same operations give the same results (two runs, every output compared);
//! - [`contact_area`] is the area of coplanar, opposite-facing overlap between two closed
//!   meshes, and on the fragments of a real fracture it reproduces every `Bond.area`
//!   (1e-9 relative) and is zero for unbonded pairs;
//! - [`rests_on_base`] finds the fragments that kept part of the original bottom;
//! - bad ids and areas are typed errors that leave the graph unchanged, never panics.
//!
//! Index: `tower_*` (hand-built towers), `prop_*` (property tests; `PROPTEST_CASES=n`),
//! `contact_*`, `fracture_*` (a real fracture), `anchor_*`, `error_*`.

use std::collections::{BTreeMap, BTreeSet};

use glam::{DQuat, DVec3};
use proptest::prelude::*;
use shardfall::graph::{
    contact_area, contact_area_with, contact_bonds, rests_on_base, ContactOptions, GraphError,
    Island, SupportGraph,
};
use shardfall::mesh::primitives::{box_at, cuboid};
use shardfall::mesh::Mesh;
use shardfall::prelude::*;

// ---------------------------------------------------------------- towers

/// A single column: 0 on the ground, `i + 1` on `i`.
fn chain(n: u32) -> SupportGraph {
    let mut g = SupportGraph::new();
    for i in 0..n {
        g.add_piece(i, i == 0).unwrap();
        if i > 0 {
            g.add_bond(i - 1, i, 1.0).unwrap();
        }
    }
    assert!(g.release_unsupported().is_empty());
    g
}

/// A tower two pieces wide: piece `2 * row + col`, bonded left-right and up-down, the
/// bottom row anchored.
fn wide_tower(rows: u32) -> SupportGraph {
    let mut g = SupportGraph::new();
    for row in 0..rows {
        for col in 0..2 {
            let id = 2 * row + col;
            g.add_piece(id, row == 0).unwrap();
            if col == 1 {
                g.add_bond(id - 1, id, 0.5).unwrap();
            }
            if row > 0 {
                g.add_bond(id - 2, id, 0.5).unwrap();
            }
        }
    }
    assert!(g.release_unsupported().is_empty());
    g
}

#[test]
fn tower_chain_releases_exactly_the_pieces_above() {
    let mut g = chain(10);
    g.remove_piece(4).unwrap();
    assert_eq!(g.release_unsupported(), vec![5, 6, 7, 8, 9]);
    assert_eq!(g.pieces().collect::<Vec<_>>(), vec![0, 1, 2, 3]);
    assert_eq!(g.bond_count(), 3);
    // Nothing changed since: nothing more to release.
    assert!(g.release_unsupported().is_empty());
}

#[test]
fn tower_chain_cut_by_a_bond_and_by_the_anchor() {
    let mut g = chain(6);
    assert_eq!(g.remove_bond(2, 3).unwrap(), Some(1.0));
    assert_eq!(g.remove_bond(2, 3).unwrap(), None);
    assert_eq!(g.release_unsupported(), vec![3, 4, 5]);
    g.set_anchored(0, false).unwrap();
    assert_eq!(g.release_unsupported(), vec![0, 1, 2]);
    assert_eq!(g.piece_count(), 0);
    assert_eq!(g.bond_count(), 0);
}

#[test]
fn tower_two_wide_survives_losing_a_corner() {
    for corner in [0, 1, 8, 9] {
        let mut g = wide_tower(5);
        g.remove_piece(corner).unwrap();
        assert!(g.release_unsupported().is_empty(), "corner {corner}");
        assert_eq!(g.piece_count(), 9);
    }
    // Losing a whole row is another matter.
    let mut g = wide_tower(5);
    g.remove_piece(4).unwrap();
    g.remove_piece(5).unwrap();
    assert_eq!(g.release_unsupported(), vec![6, 7, 8, 9]);
}

#[test]
fn tower_new_pieces_fall_unless_bonded() {
    let mut g = chain(3);
    g.add_piece(10, false).unwrap();
    g.add_piece(11, false).unwrap();
    g.add_bond(2, 11, 0.1).unwrap();
    assert_eq!(g.release_unsupported(), vec![10]);
    g.add_piece(12, true).unwrap();
    assert!(g.release_unsupported().is_empty());
}

#[test]
fn tower_replace_piece_rebonds_fragments() {
    let mut g = chain(4);
    // Piece 1 re-fractured into 20 (touching 0), 21 (touching 2) and 22 (touching no one).
    g.replace_piece(
        1,
        &[(20, false), (21, false), (22, false)],
        &[(20, 21, 0.3)],
        &[(0, 20, 0.5), (21, 2, 0.5)],
    )
    .unwrap();
    assert_eq!(g.release_unsupported(), vec![22]);
    assert_eq!(g.pieces().collect::<Vec<_>>(), vec![0, 2, 3, 20, 21]);
    assert_eq!(g.bond_area(20, 21), Some(0.3));
    assert_eq!(g.bond_area(2, 21), Some(0.5));
    // The fragment that carries the rest goes: the top falls.
    g.remove_piece(21).unwrap();
    assert_eq!(g.release_unsupported(), vec![2, 3]);
}

#[test]
fn tower_bonds_sum_and_neighbors_list_them() {
    let mut g = chain(2);
    g.add_bond(1, 0, 0.25).unwrap();
    assert_eq!(g.bond_count(), 1);
    assert_eq!(g.bond_area(0, 1), Some(1.25));
    assert_eq!(g.neighbors(1).collect::<Vec<_>>(), vec![(0, 1.25)]);
    assert_eq!(g.neighbors(7).count(), 0);
    assert!(g.is_anchored(0) && !g.is_anchored(1) && !g.is_anchored(7));
}

#[test]
fn tower_islands_report_anchoring() {
    let mut g = chain(3);
    g.add_piece(9, false).unwrap();
    g.add_piece(5, false).unwrap();
    g.add_bond(5, 9, 1.0).unwrap();
    assert_eq!(
        g.islands(),
        vec![
            Island {
                pieces: vec![0, 1, 2],
                anchored: true
            },
            Island {
                pieces: vec![5, 9],
                anchored: false
            },
        ]
    );
}

// ---------------------------------------------------------------- property tests

/// One change to the graph; indices pick among the live pieces (modulo their count).
#[derive(Clone, Debug)]
enum Op {
    /// A new piece bonded to the picked pieces.
    Add {
        anchored: bool,
        to: Vec<usize>,
    },
    Remove(usize),
    /// Removes the `k`-th bond of the picked piece, if any.
    RemoveBond(usize, usize),
    AddBond(usize, usize),
    SetAnchored(usize, bool),
    /// Re-fractures the picked piece into `parts` pieces in a chain, each old neighbour
    /// re-bonded to the part its index picks (or to none).
    Replace {
        at: usize,
        parts: usize,
        anchored: bool,
        links: Vec<Option<usize>>,
    },
    Release,
}

fn arb_op() -> impl Strategy<Value = Op> {
    prop_oneof![
        2 => (any::<bool>(), prop::collection::vec(any::<usize>(), 0..3))
            .prop_map(|(anchored, to)| Op::Add { anchored, to }),
        4 => any::<usize>().prop_map(Op::Remove),
        2 => (any::<usize>(), any::<usize>()).prop_map(|(a, k)| Op::RemoveBond(a, k)),
        2 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Op::AddBond(a, b)),
        2 => (any::<usize>(), any::<bool>()).prop_map(|(a, v)| Op::SetAnchored(a, v)),
        1 => (
            any::<usize>(),
            1usize..4,
            prop::bool::weighted(0.2),
            prop::collection::vec(prop::option::weighted(0.8, any::<usize>()), 0..8)
        )
            .prop_map(|(at, parts, anchored, links)| Op::Replace { at, parts, anchored, links }),
        3 => Just(Op::Release),
    ]
}

/// A random starting graph: pieces `0..n` (some anchored) and random bonds.
#[derive(Clone, Debug)]
struct Start {
    anchored: Vec<bool>,
    bonds: Vec<(usize, usize, f64)>,
}

fn arb_start() -> impl Strategy<Value = Start> {
    (1usize..40).prop_flat_map(|n| {
        (
            prop::collection::vec(prop::bool::weighted(0.15), n),
            prop::collection::vec((0..n, 0..n, 0.0f64..2.0), 0..3 * n),
        )
            .prop_map(|(anchored, bonds)| Start { anchored, bonds })
    })
}

/// An independent model: anchors and bond pairs, and union-find for support.
#[derive(Default)]
struct Model {
    pieces: BTreeMap<u32, bool>,
    bonds: BTreeSet<(u32, u32)>,
}

impl Model {
    fn unsupported(&self) -> Vec<u32> {
        let ids: Vec<u32> = self.pieces.keys().copied().collect();
        let at = |id: u32| ids.binary_search(&id).unwrap();
        let mut parent: Vec<usize> = (0..ids.len()).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for &(a, b) in &self.bonds {
            let (ra, rb) = (find(&mut parent, at(a)), find(&mut parent, at(b)));
            parent[ra] = rb;
        }
        let mut held = vec![false; ids.len()];
        for (k, (_, &anchored)) in self.pieces.iter().enumerate() {
            if anchored {
                let r = find(&mut parent, k);
                held[r] = true;
            }
        }
        (0..ids.len())
            .filter(|&k| !held[find(&mut parent, k)])
            .map(|k| ids[k])
            .collect()
    }

    fn remove(&mut self, id: u32) {
        self.pieces.remove(&id);
        self.bonds.retain(|&(a, b)| a != id && b != id);
    }
}

fn pair(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// Everything observable about a graph: each piece, its flag, its bonds (area bits).
type Snapshot = Vec<(u32, bool, Vec<(u32, u64)>)>;

/// Bonds as `replace_piece` takes them.
type Bonds = Vec<(u32, u32, f64)>;

/// New pieces as `replace_piece` takes them.
type Parts = Vec<(u32, bool)>;

/// The [`Snapshot`] of a graph, for the determinism check.
fn snapshot(g: &SupportGraph) -> Snapshot {
    g.pieces()
        .map(|id| {
            let n = g.neighbors(id).map(|(m, a)| (m, a.to_bits())).collect();
            (id, g.is_anchored(id), n)
        })
        .collect()
}

/// Runs `ops` from `start`, checking every release against the model and the islands;
/// returns every release's output and the final snapshot.
fn run(start: &Start, ops: &[Op]) -> Result<(Vec<Vec<u32>>, Snapshot), TestCaseError> {
    let mut g = SupportGraph::new();
    let mut model = Model::default();
    for (id, &anchored) in start.anchored.iter().enumerate() {
        g.add_piece(id as u32, anchored).unwrap();
        model.pieces.insert(id as u32, anchored);
    }
    for &(a, b, area) in &start.bonds {
        let (a, b) = (a as u32, b as u32);
        if a == b {
            prop_assert_eq!(g.add_bond(a, b, area), Err(GraphError::SelfBond(a)));
        } else {
            g.add_bond(a, b, area).unwrap();
            model.bonds.insert(pair(a, b));
        }
    }
    let mut next_id = start.anchored.len() as u32;
    let mut releases = Vec::new();
    let all_ops = ops.iter().chain(std::iter::once(&Op::Release));
    for op in all_ops {
        let live: Vec<u32> = g.pieces().collect();
        prop_assert_eq!(&live, &model.pieces.keys().copied().collect::<Vec<_>>());
        let pick = |k: usize| live.get(k % live.len().max(1)).copied();
        match op {
            Op::Add { anchored, to } => {
                let id = next_id;
                next_id += 1;
                g.add_piece(id, *anchored).unwrap();
                model.pieces.insert(id, *anchored);
                for &k in to {
                    if let Some(b) = pick(k) {
                        g.add_bond(id, b, 0.5).unwrap();
                        model.bonds.insert(pair(id, b));
                    }
                }
            }
            Op::Remove(k) => {
                if let Some(id) = pick(*k) {
                    g.remove_piece(id).unwrap();
                    model.remove(id);
                }
            }
            Op::RemoveBond(k, j) => {
                if let Some(a) = pick(*k) {
                    let n: Vec<u32> = g.neighbors(a).map(|(m, _)| m).collect();
                    if !n.is_empty() {
                        let b = n[j % n.len()];
                        prop_assert!(g.remove_bond(a, b).unwrap().is_some());
                        model.bonds.remove(&pair(a, b));
                    }
                }
            }
            Op::AddBond(k, j) => {
                if let (Some(a), Some(b)) = (pick(*k), pick(*j)) {
                    if a != b {
                        g.add_bond(a, b, 0.25).unwrap();
                        model.bonds.insert(pair(a, b));
                    }
                }
            }
            Op::SetAnchored(k, v) => {
                if let Some(a) = pick(*k) {
                    g.set_anchored(a, *v).unwrap();
                    model.pieces.insert(a, *v);
                }
            }
            Op::Replace {
                at,
                parts,
                anchored,
                links,
            } => {
                if let Some(old) = pick(*at) {
                    let new: Vec<(u32, bool)> = (0..*parts as u32)
                        .map(|k| (next_id + k, *anchored && k == 0))
                        .collect();
                    next_id += *parts as u32;
                    let internal: Vec<(u32, u32, f64)> =
                        new.windows(2).map(|w| (w[0].0, w[1].0, 0.1)).collect();
                    let old_neighbours: Vec<u32> = g.neighbors(old).map(|(m, _)| m).collect();
                    let external: Vec<(u32, u32, f64)> = old_neighbours
                        .iter()
                        .zip(links.iter().chain(std::iter::repeat(&None)))
                        .filter_map(|(&m, l)| l.map(|l| (new[l % new.len()].0, m, 0.2)))
                        .collect();
                    g.replace_piece(old, &new, &internal, &external).unwrap();
                    model.remove(old);
                    for &(id, a) in &new {
                        model.pieces.insert(id, a);
                    }
                    for &(a, b, _) in internal.iter().chain(&external) {
                        model.bonds.insert(pair(a, b));
                    }
                }
            }
            Op::Release => {
                let expected = model.unsupported();
                let from_islands: Vec<u32> = {
                    let mut v: Vec<u32> = g
                        .islands()
                        .into_iter()
                        .filter(|i| !i.anchored)
                        .flat_map(|i| i.pieces)
                        .collect();
                    v.sort_unstable();
                    v
                };
                prop_assert_eq!(&from_islands, &expected);
                let released = g.release_unsupported();
                prop_assert_eq!(&released, &expected);
                for id in &released {
                    model.remove(*id);
                    prop_assert!(!g.contains(*id));
                }
                prop_assert!(g.islands().iter().all(|i| i.anchored));
                prop_assert_eq!(g.bond_count(), model.bonds.len());
                prop_assert_eq!(g.piece_count(), model.pieces.len());
                releases.push(released);
            }
        }
    }
    Ok((releases, snapshot(&g)))
}

proptest! {
    #[test]
    fn prop_incremental_release_equals_full_recomputation(
        start in arb_start(),
        ops in prop::collection::vec(arb_op(), 0..60),
    ) {
        let first = run(&start, &ops)?;
        let second = run(&start, &ops)?;
        prop_assert_eq!(first, second);
    }
}

// ---------------------------------------------------------------- contact areas

fn unit_cube_at(min: DVec3) -> Mesh {
    box_at(min, min + DVec3::ONE)
}

#[test]
fn contact_cubes_sharing_a_face() {
    let a = unit_cube_at(DVec3::ZERO);
    for offset in [DVec3::X, -DVec3::X, DVec3::Y, -DVec3::Z] {
        let b = unit_cube_at(offset);
        assert!((contact_area(&a, &b, 1e-9) - 1.0).abs() < 1e-12, "{offset}");
        assert!((contact_area(&b, &a, 1e-9) - 1.0).abs() < 1e-12, "{offset}");
    }
}

#[test]
fn contact_cubes_offset_by_half() {
    let a = unit_cube_at(DVec3::ZERO);
    let b = unit_cube_at(DVec3::new(1.0, 0.5, 0.0));
    assert!((contact_area(&a, &b, 1e-9) - 0.5).abs() < 1e-12);
    let c = unit_cube_at(DVec3::new(0.5, 1.0, 0.5));
    assert!((contact_area(&a, &c, 1e-9) - 0.25).abs() < 1e-12);
}

#[test]
fn contact_gap_beyond_tolerance_is_zero() {
    let a = unit_cube_at(DVec3::ZERO);
    let b = unit_cube_at(DVec3::new(1.0 + 1e-3, 0.0, 0.0));
    assert_eq!(contact_area(&a, &b, 1e-6), 0.0);
    // Within tolerance it counts.
    assert!((contact_area(&a, &b, 2e-3) - 1.0).abs() < 1e-9);
}

#[test]
fn contact_same_facing_coplanar_is_zero() {
    // The same cube twice: every face coplanar and overlapping, none facing the other.
    let a = unit_cube_at(DVec3::ZERO);
    assert_eq!(contact_area(&a, &a.clone(), 1e-6), 0.0);
    // Side by side: top faces coplanar and facing the same way, sides only touching.
    let b = unit_cube_at(DVec3::new(0.0, 0.0, 1.0));
    assert!((contact_area(&a, &b, 1e-9) - 1.0).abs() < 1e-12);
}

#[test]
fn contact_rotated_cubes() {
    let q = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.7);
    let turn = |m: Mesh| Mesh {
        positions: m
            .positions
            .iter()
            .map(|&p| q * p + DVec3::splat(3.0))
            .collect(),
        ..m
    };
    let a = turn(unit_cube_at(DVec3::ZERO));
    let b = turn(unit_cube_at(DVec3::new(1.0, 0.5, 0.25)));
    assert!((contact_area(&a, &b, 1e-9) - 0.375).abs() < 1e-12);
}

#[test]
fn contact_caps_only_ignores_exterior_faces() {
    let a = unit_cube_at(DVec3::ZERO);
    let b = unit_cube_at(DVec3::X);
    let caps = ContactOptions::new(1e-9).with_caps_only(true);
    assert_eq!(contact_area_with(&a, &b, &caps), 0.0);
    let mut a2 = a.clone();
    let mut b2 = b.clone();
    a2.surfaces.fill(SurfaceId::INTERIOR);
    b2.surfaces.fill(SurfaceId::INTERIOR);
    assert!((contact_area_with(&a2, &b2, &caps) - 1.0).abs() < 1e-12);
}

#[test]
fn contact_bonds_skips_far_and_same_meshes() {
    let cubes: Vec<Mesh> = (0..4)
        .map(|k| unit_cube_at(DVec3::new(f64::from(k) * 1.5, 0.0, 0.0)))
        .chain([unit_cube_at(DVec3::Y)])
        .collect();
    let refs: Vec<&Mesh> = cubes.iter().collect();
    let bonds = contact_bonds(&refs, &refs, 1e-9);
    let pairs: Vec<(usize, usize)> = bonds.iter().map(|&(i, j, _)| (i, j)).collect();
    assert_eq!(pairs, vec![(0, 4), (4, 0)]);
    assert!(bonds.iter().all(|b| (b.2 - 1.0).abs() < 1e-12));
}

// ---------------------------------------------------------------- a real fracture

fn fractured_box(cells: usize, seed: u64) -> FragmentSet {
    let mesh = cuboid(DVec3::new(0.6, 0.5, 0.4));
    let pattern = Pattern::concrete(cells, seed, SitePacking::Uniform).unwrap();
    let placement = Placement::random(seed, DVec3::new(0.1, 0.0, -0.2), 0.8);
    Fracturer::new()
        .fracture(&mesh, &pattern, &placement, &FractureOptions::default())
        .unwrap()
}

fn bounds_meet(a: (DVec3, DVec3), b: (DVec3, DVec3), grow: f64) -> bool {
    (a.0 - grow).cmple(b.1).all() && (b.0 - grow).cmple(a.1).all()
}

#[test]
fn fracture_contact_area_reproduces_bond_areas() {
    for (cells, seed) in [(16, 7), (32, 11), (8, 3)] {
        let set = fractured_box(cells, seed);
        assert!(set.bonds.len() > 4, "{cells} cells: too few bonds");
        let bonded: BTreeMap<(u32, u32), f64> =
            set.bonds.iter().map(|b| ((b.a, b.b), b.area)).collect();
        let tol = 1e-9;
        let n = set.fragments.len() as u32;
        let mut unbonded_checked = 0;
        for a in 0..n {
            for b in a + 1..n {
                let (fa, fb) = (&set.fragments[a as usize], &set.fragments[b as usize]);
                let area = contact_area(&fa.mesh, &fb.mesh, tol);
                match bonded.get(&(a, b)) {
                    Some(&want) => {
                        assert!(
                            (area - want).abs() <= 1e-9 * want,
                            "cells {cells} bond {a}-{b}: {area} vs {want}"
                        );
                        let caps = contact_area_with(
                            &fa.mesh,
                            &fb.mesh,
                            &ContactOptions::new(tol).with_caps_only(true),
                        );
                        assert!((caps - want).abs() <= 1e-9 * want);
                    }
                    None if bounds_meet(fa.bounds, fb.bounds, tol) => {
                        assert_eq!(area, 0.0, "cells {cells}: unbonded {a}-{b}");
                        unbonded_checked += 1;
                    }
                    None => {}
                }
            }
        }
        assert!(
            unbonded_checked > 0,
            "{cells} cells: no unbonded neighbours"
        );
    }
}

#[test]
fn fracture_contact_bonds_find_the_bond_list() {
    let set = fractured_box(24, 5);
    let meshes: Vec<&Mesh> = set.fragments.iter().map(|f| &f.mesh).collect();
    let found: Vec<(u32, u32)> = contact_bonds(&meshes, &meshes, 1e-9)
        .into_iter()
        .filter(|&(i, j, _)| i < j)
        .map(|(i, j, _)| (i as u32, j as u32))
        .collect();
    let want: Vec<(u32, u32)> = set.bonds.iter().map(|b| (b.a, b.b)).collect();
    assert_eq!(found, want);
}

#[test]
fn fracture_support_graph_from_bonds_and_anchors() {
    let set = fractured_box(32, 11);
    let base = set
        .fragments
        .iter()
        .map(|f| f.bounds.0.y)
        .fold(f64::INFINITY, f64::min);
    let mut g = SupportGraph::new();
    for (k, f) in set.fragments.iter().enumerate() {
        g.add_piece(k as u32, rests_on_base(&f.mesh, base, DVec3::Y, 1e-9))
            .unwrap();
    }
    for b in &set.bonds {
        g.add_bond(b.a, b.b, b.area).unwrap();
    }
    // The box is one solid resting on its bottom: everything is supported.
    assert!(g.release_unsupported().is_empty());
    // Take away every anchored piece: the rest falls.
    let anchors: Vec<u32> = g.pieces().filter(|&id| g.is_anchored(id)).collect();
    assert!(!anchors.is_empty());
    for id in &anchors {
        g.remove_piece(*id).unwrap();
    }
    assert_eq!(
        g.release_unsupported().len(),
        set.fragments.len() - anchors.len()
    );
}

// ---------------------------------------------------------------- anchors

#[test]
fn anchor_rests_on_base_only_at_the_bottom() {
    let set = fractured_box(16, 7);
    let mut resting = 0;
    for f in &set.fragments {
        let on = rests_on_base(&f.mesh, -0.5, DVec3::Y, 1e-9);
        if f.bounds.0.y > -0.5 + 1e-6 {
            assert!(!on);
        }
        resting += usize::from(on);
    }
    assert!(resting > 0);
    // Up can be any direction; a top face does not face down.
    let block = box_at(DVec3::ZERO, DVec3::ONE);
    assert!(rests_on_base(&block, -1.0, -DVec3::Y, 1e-9));
    assert!(rests_on_base(&block, 0.0, DVec3::Z * 3.0, 1e-9));
    assert!(!rests_on_base(&block, 1.0, DVec3::Y, 1e-9));
    assert!(!rests_on_base(&block, 0.0, DVec3::ZERO, 1e-9));
}

// ---------------------------------------------------------------- errors

#[test]
fn error_unknown_ids() {
    let mut g = chain(2);
    assert_eq!(g.add_bond(0, 5, 1.0), Err(GraphError::UnknownPiece(5)));
    assert_eq!(g.remove_piece(5), Err(GraphError::UnknownPiece(5)));
    assert_eq!(g.remove_bond(5, 0), Err(GraphError::UnknownPiece(5)));
    assert_eq!(g.set_anchored(5, true), Err(GraphError::UnknownPiece(5)));
    assert_eq!(
        g.replace_piece(5, &[], &[], &[]),
        Err(GraphError::UnknownPiece(5))
    );
    g.remove_piece(1).unwrap();
    assert_eq!(g.remove_piece(1), Err(GraphError::UnknownPiece(1)));
}

#[test]
fn error_bad_bonds_and_duplicates() {
    let mut g = chain(2);
    assert_eq!(g.add_bond(1, 1, 1.0), Err(GraphError::SelfBond(1)));
    for area in [-1.0, f64::NAN, f64::INFINITY] {
        let err = g.add_bond(0, 1, area).unwrap_err();
        assert!(
            matches!(err, GraphError::InvalidArea { a: 0, b: 1, .. }),
            "{err}"
        );
    }
    assert_eq!(g.add_piece(1, false), Err(GraphError::DuplicatePiece(1)));
    assert_eq!(g.bond_area(0, 1), Some(1.0));
}

#[test]
fn error_replace_piece_checks_everything_first() {
    let mut g = chain(3);
    let kept = snapshot(&g);
    let cases: Vec<(Parts, Bonds, Bonds, GraphError)> = vec![
        (
            vec![(2, false)],
            vec![],
            vec![],
            GraphError::DuplicatePiece(2),
        ),
        (
            vec![(1, false)],
            vec![],
            vec![],
            GraphError::DuplicatePiece(1),
        ),
        (
            vec![(7, false), (7, true)],
            vec![],
            vec![],
            GraphError::DuplicatePiece(7),
        ),
        (
            vec![(7, false)],
            vec![(7, 7, 1.0)],
            vec![],
            GraphError::SelfBond(7),
        ),
        (
            vec![(7, false)],
            vec![(7, 0, 1.0)],
            vec![],
            GraphError::MisplacedBond { a: 7, b: 0 },
        ),
        (
            vec![(7, false), (8, false)],
            vec![],
            vec![(7, 8, 1.0)],
            GraphError::MisplacedBond { a: 7, b: 8 },
        ),
        (
            vec![(7, false)],
            vec![],
            vec![(0, 2, 1.0)],
            GraphError::MisplacedBond { a: 0, b: 2 },
        ),
        (
            vec![(7, false)],
            vec![],
            vec![(7, 9, 1.0)],
            GraphError::UnknownPiece(9),
        ),
        (
            vec![(7, false)],
            vec![],
            vec![(7, 1, 1.0)],
            GraphError::UnknownPiece(1),
        ),
        (
            vec![(7, false)],
            vec![],
            vec![(7, 0, -0.5)],
            GraphError::InvalidArea {
                a: 7,
                b: 0,
                area: -0.5,
            },
        ),
    ];
    for (new, internal, external, err) in cases {
        assert_eq!(g.replace_piece(1, &new, &internal, &external), Err(err));
        assert_eq!(snapshot(&g), kept);
    }
    assert!(g.release_unsupported().is_empty());
}
