//! [`World::blast`]: the overlap query and what happens to each object and piece hit.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;

use super::scenario::{BlastFailure, BlastReport, BlastTimings};
use super::world::{body, leaf_mass, lowest, Piece, PieceKind, PieceState, World};
use super::{Blast, BlastError, Bvh, Event, Release, WorldOptions};
use crate::backend::{PhysicsBackend, Pose};
use crate::clip::Fracturer;
use crate::fragment::{FragmentSet, MassProperties};
use crate::graph::{contact_bonds, rests_on_base};
use crate::math::rng::Rng;
use crate::mesh::Mesh;
use crate::object::fracture_object;
use crate::pattern::{Material, PatternLibrary};
use crate::placement::Placement;
use crate::scene::{TerrainInfo, TerrainType};
use crate::tree::grain_axis_near;

/// One piece about to be made.
pub(super) struct NewPiece {
    pub mesh: Mesh,
    pub mass: MassProperties,
    pub cell: Option<u32>,
    pub kind: PieceKind,
    pub terrain: TerrainType,
}

/// Pieces made together (one fracture, one tree): where they came from and their bonds.
pub(super) struct Group {
    pub source: String,
    pub info: TerrainInfo,
    pub base: f64,
    pub pieces: Vec<NewPiece>,
    /// Bonds between pieces of the group, by index.
    pub bonds: Vec<(usize, usize, f64)>,
    /// Bonds to existing static pieces: (index, piece id, area).
    pub external: Vec<(usize, u32, f64)>,
    /// `Some`: the group replaces a dynamic piece and moves with this velocity.
    pub moving: Option<(DVec3, DVec3)>,
    /// Leaves are released whatever their distance.
    pub release_all: bool,
}

impl Group {
    /// A group from a fresh fracture of a standing object: no external bonds, not moving.
    fn standing(
        source: String,
        info: TerrainInfo,
        base: f64,
        pieces: Vec<NewPiece>,
        bonds: Vec<(usize, usize, f64)>,
    ) -> Group {
        Group {
            source,
            info,
            base,
            pieces,
            bonds,
            external: Vec::new(),
            moving: None,
            release_all: false,
        }
    }
}

/// A seed for one blast and one target, from the world's seed.
pub(super) fn mix(seed: u64, blast: u64, target: u32) -> u64 {
    let mut r =
        Rng::new(seed ^ blast.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (u64::from(target) << 32));
    r.next_u64()
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn library(options: &WorldOptions, material: Material) -> &PatternLibrary {
    options
        .patterns
        .as_ref()
        .filter(|l| !l.patterns(material).is_empty())
        .unwrap_or_else(|| PatternLibrary::builtin(material))
}

/// How one target is cut: the pattern family, the seed of its pick and rotation, and
/// for wood the grain axis.
struct CutSpec {
    material: Material,
    seed: u64,
    grain: Option<DVec3>,
}

/// Cuts `mesh` by a pattern of the spec's material placed at the blast.
fn cut(
    fracturer: &mut Fracturer,
    options: &WorldOptions,
    name: &str,
    mesh: &Mesh,
    spec: CutSpec,
    blast: &Blast,
) -> Result<FragmentSet, String> {
    let CutSpec {
        material,
        seed,
        grain,
    } = spec;
    let pattern = library(options, material)
        .pick(material, seed)
        .ok_or_else(|| format!("no {} pattern", material.name()))?;
    let placement = match grain {
        Some(axis) => Placement::with_grain(seed, blast.at, blast.radius, axis),
        None => Placement::random(seed, blast.at, blast.radius),
    };
    fracture_object(fracturer, name, mesh, pattern, &placement, &options.object)
        .map(|f| f.set)
        .map_err(|e| {
            let mut s = e.to_string();
            let mut src = std::error::Error::source(&e);
            while let Some(inner) = src {
                s.push_str(": ");
                s.push_str(&inner.to_string());
                src = inner.source();
            }
            s
        })
}

/// The pieces of a fragment set, for a density.
fn fragments(
    set: FragmentSet,
    density: f64,
    terrain: TerrainType,
) -> (Vec<NewPiece>, Vec<(usize, usize, f64)>) {
    let bonds = set
        .bonds
        .iter()
        .map(|b| (b.a as usize, b.b as usize, b.area))
        .collect();
    let pieces = set
        .fragments
        .into_iter()
        .map(|f| NewPiece {
            mass: f.mass.with_density(density),
            mesh: f.mesh,
            cell: Some(f.cell),
            kind: PieceKind::Solid,
            terrain,
        })
        .collect();
    (pieces, bonds)
}

fn box_overlap_area(a: (DVec3, DVec3), b: (DVec3, DVec3), pad: f64) -> Option<f64> {
    let lo = a.0.max(b.0) - DVec3::splat(pad);
    let hi = a.1.min(b.1) + DVec3::splat(pad);
    let e = hi - lo;
    if e.x < 0.0 || e.y < 0.0 || e.z < 0.0 {
        return None;
    }
    // The smallest face of the overlap box: the contact patch of two parts that interpenetrate.
    let faces = [e.x * e.y, e.y * e.z, e.z * e.x];
    Some(faces.into_iter().fold(f64::INFINITY, f64::min).max(1e-6))
}

fn bounds_of(mesh: &Mesh) -> (DVec3, DVec3) {
    mesh.bounds().unwrap_or((DVec3::ZERO, DVec3::ZERO))
}

fn posed_bounds(p: &Piece, pose: Pose) -> (DVec3, DVec3) {
    if pose == Pose::IDENTITY {
        return p.bounds;
    }
    let (lo, hi) = p.bounds;
    let mut a = DVec3::INFINITY;
    let mut b = DVec3::NEG_INFINITY;
    for i in 0..8 {
        let c = DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let w = pose.apply(c);
        a = a.min(w);
        b = b.max(w);
    }
    (a, b)
}

impl World {
    /// Sets off a blast: craters the ground it meets, fractures the objects and pieces it
    /// meets, releases pieces whose centre is inside the radius with an impulse, then
    /// releases pieces that lost support, then applies the large-piece budget.
    ///
    /// An object that cannot be fractured (a typed [`crate::object::ObjectError`]) stays
    /// intact and is listed in [`BlastReport::failed`]; the blast goes on.
    ///
    /// # Errors
    /// [`BlastError::InvalidBlast`] for a NaN centre, a radius outside
    /// `(0, MAX_RADIUS]` or a power outside `[0, MAX_POWER]`; [`BlastError::Ground`]
    /// when the crater options are invalid.
    pub fn blast(
        &mut self,
        blast: &Blast,
        backend: &mut dyn PhysicsBackend,
    ) -> Result<BlastReport, BlastError> {
        blast.validate()?;
        self.options.crater.validate()?;
        let start = Instant::now();
        let index = self.blasts;
        self.blasts += 1;
        let mut report = BlastReport {
            time: self.time,
            at: blast.at.to_array(),
            radius: blast.radius,
            power: blast.power,
            ..BlastReport::default()
        };
        let mut timings = BlastTimings::default();

        // Overlap: intact objects (built once) and pieces (current bounds).
        let t = Instant::now();
        let objects: Vec<u32> = self
            .object_bvh
            .query_sphere(blast.at, blast.radius)
            .into_iter()
            .filter(|&id| {
                let o = &self.objects[id as usize];
                o.intact || o.tile.is_some()
            })
            .collect();
        let items: Vec<_> = self
            .pieces
            .values()
            .map(|p| {
                let pose = match p.state {
                    PieceState::Static => Pose::IDENTITY,
                    PieceState::Dynamic => backend.pose(p.id).unwrap_or(Pose::IDENTITY),
                };
                let (lo, hi) = posed_bounds(p, pose);
                (p.id, lo, hi)
            })
            .collect();
        let pieces_hit = Bvh::build(items).query_sphere(blast.at, blast.radius);
        timings.query = ms(t);
        report.objects_hit = objects.len() + pieces_hit.len();

        // Ground: one crater over every tile.
        let mut cratered = false;
        if objects
            .iter()
            .any(|&id| self.objects[id as usize].tile.is_some())
        {
            let t = Instant::now();
            if let Some(ground) = &mut self.ground {
                let outcome = ground.crater(blast.at, blast.radius, &self.options.crater)?;
                for tile in outcome.tiles.iter().filter(|t| t.vertices_moved > 0) {
                    if let Some(o) = self.objects.iter().find(|o| o.tile == Some(tile.tile)) {
                        report.cratered += 1;
                        cratered = true;
                        let mesh = ground.tiles()[tile.tile].mesh.clone();
                        backend.remove(o.id);
                        backend.add_ground(o.id, &mesh, Pose::IDENTITY);
                        self.events.push(Event::Cratered {
                            id: o.id,
                            source: o.object.name.clone(),
                            time: self.time,
                        });
                    }
                }
            }
            timings.crater = ms(t);
        }

        // One pattern pick and rotation per blast: the same cells cut every object it
        // meets, so neighbouring buildings break along one set of cracks.
        let seed = mix(self.options.seed, index, u32::MAX);
        let mut groups: Vec<(u32, Group)> = Vec::new();
        for &id in &objects {
            let o = &self.objects[id as usize];
            let Some(info) = o.object.info else { continue };
            if !o.intact || o.tile.is_some() {
                continue;
            }
            let name = o.object.name.clone();
            let base = o.base;
            let result = match info.terrain {
                TerrainType::Ground => continue,
                TerrainType::Building | TerrainType::TreeWood => {
                    let t = Instant::now();
                    let mesh = self.object_mesh(o);
                    let grain = (info.terrain == TerrainType::TreeWood)
                        .then(|| grain_axis_near(&mesh, blast.at, blast.radius));
                    let r = cut(
                        &mut self.fracturer,
                        &self.options,
                        &name,
                        &mesh,
                        CutSpec {
                            material: info.material,
                            seed,
                            grain,
                        },
                        blast,
                    );
                    timings.fracture += ms(t);
                    r.map(|set| {
                        let (pieces, bonds) = fragments(set, info.density, info.terrain);
                        Group::standing(name.clone(), info, base, pieces, bonds)
                    })
                }
                TerrainType::TreeLeaf => {
                    let mesh = self.object_mesh(o);
                    let (mass, _) = leaf_mass(&mesh, info.density);
                    Ok(Group {
                        source: name.clone(),
                        info,
                        base,
                        pieces: vec![NewPiece {
                            mesh,
                            mass,
                            cell: None,
                            kind: PieceKind::Leaf,
                            terrain: TerrainType::TreeLeaf,
                        }],
                        bonds: Vec::new(),
                        external: Vec::new(),
                        moving: None,
                        release_all: true,
                    })
                }
                TerrainType::LodTree => {
                    self.tree_group(id, info, blast, seed, &mut report, &mut timings)
                }
            };
            match result {
                Ok(group) => {
                    self.objects[id as usize].intact = false;
                    backend.remove(id);
                    if info.terrain != TerrainType::TreeLeaf {
                        report.fractured += 1;
                    }
                    groups.push((id, group));
                }
                Err(error) => report.failed.push(BlastFailure {
                    object: name,
                    error,
                }),
            }
        }

        // Pieces hit: leaves are pushed or released, the rest is fractured again.
        let mut replaced = Vec::new();
        for &pid in &pieces_hit {
            let Some(p) = self.pieces.get(&pid) else {
                continue;
            };
            if p.kind == PieceKind::Leaf {
                if p.state == PieceState::Static {
                    report.leaves_released += 1;
                    self.release(pid, Release::Blast, blast, backend);
                } else {
                    let (mass, area) = (p.mass.centroid, p.cross_section);
                    let pose = backend.pose(pid).unwrap_or(Pose::IDENTITY);
                    let c = pose.apply(mass);
                    let j = self.options.impulse.impulse(blast, c, area, self.up);
                    backend.apply_impulse(pid, j, c);
                }
                continue;
            }
            let t = Instant::now();
            let (mesh, moving) = match p.state {
                PieceState::Static => ((*p.mesh).clone(), None),
                PieceState::Dynamic => {
                    let pose = backend.pose(pid).unwrap_or(Pose::IDENTITY);
                    let v = backend.velocity(pid).unwrap_or((DVec3::ZERO, DVec3::ZERO));
                    (pose.mesh(&p.mesh), Some(v))
                }
            };
            let info = TerrainInfo {
                terrain: p.terrain,
                material: p.material,
                density: p.density,
            };
            let grain = (p.material == Material::Wood)
                .then(|| grain_axis_near(&mesh, blast.at, blast.radius));
            let source = p.source.clone();
            let base = p.base;
            let kind = p.kind;
            let result = cut(
                &mut self.fracturer,
                &self.options,
                &source,
                &mesh,
                CutSpec {
                    material: p.material,
                    seed,
                    grain,
                },
                blast,
            );
            timings.fracture += ms(t);
            let set = match result {
                Ok(set) => set,
                Err(error) => {
                    report.failed.push(BlastFailure {
                        object: format!("{source} (piece {pid})"),
                        error,
                    });
                    continue;
                }
            };
            if set.fragments.len() == 1 && set.fragments[0].uncut {
                // The pattern did not cut it: it stays as it is (pushed if dynamic).
                if moving.is_some() {
                    self.push(pid, blast, backend);
                }
                continue;
            }
            let (mut pieces, bonds) = fragments(set, info.density, info.terrain);
            for np in &mut pieces {
                if kind == PieceKind::Debris {
                    np.kind = PieceKind::Debris;
                }
            }
            // Bonds to the old piece's neighbours, found by touching faces.
            let mut external = Vec::new();
            if moving.is_none() {
                let neighbours: Vec<u32> = self.graph.neighbors(pid).map(|(n, _)| n).collect();
                let theirs: Vec<(u32, Arc<Mesh>)> = neighbours
                    .iter()
                    .filter_map(|n| self.pieces.get(n).map(|q| (*n, q.mesh.clone())))
                    .collect();
                let mine: Vec<&Mesh> = pieces.iter().map(|np| &np.mesh).collect();
                let others: Vec<&Mesh> = theirs.iter().map(|(_, m)| m.as_ref()).collect();
                for (i, j, area) in contact_bonds(&mine, &others, self.options.contact_tolerance) {
                    external.push((i, theirs[j].0, area));
                }
            }
            self.remove_piece(pid, backend);
            replaced.push(pid);
            report.fractured += 1;
            groups.push((
                pid,
                Group {
                    source,
                    info,
                    base,
                    pieces,
                    bonds,
                    external,
                    moving,
                    release_all: false,
                },
            ));
        }

        // Response: new pieces inside the radius fly, the rest stands in the support graph.
        let t = Instant::now();
        for (id, group) in groups {
            let counts = self.spawn(id, group, blast, backend);
            report.fragments += counts.cut;
            report.released_by_blast += counts.released;
            report.leaves_released += counts.leaves;
        }
        timings.response = ms(t);

        // Support: every piece that no longer reaches an anchor falls.
        let t = Instant::now();
        for pid in self.graph.release_unsupported() {
            report.released_by_support += 1;
            self.make_dynamic(
                pid,
                Release::Support,
                (DVec3::ZERO, DVec3::ZERO),
                backend,
                true,
            );
            self.events.push(Event::Released {
                id: pid,
                cause: Release::Support,
                time: self.time,
            });
        }
        timings.support = ms(t);
        if cratered {
            self.lift_out_of_ground(blast, backend);
        }

        let t = Instant::now();
        self.enforce_budget(backend);
        timings.lifecycle = ms(t);
        timings.total = ms(start);
        report.timings_ms = timings;
        Ok(report)
    }

    /// A lod_tree hit by a blast: keep one LOD, split it (cached), cut the wood the blast
    /// meets along its grain, keep the other wood standing, release every leaf.
    fn tree_group(
        &mut self,
        id: u32,
        info: TerrainInfo,
        blast: &Blast,
        seed: u64,
        report: &mut BlastReport,
        timings: &mut BlastTimings,
    ) -> Result<Group, String> {
        let t = Instant::now();
        let o = &self.objects[id as usize];
        let name = o.object.name.clone();
        let base = o.base;
        let lookup = self
            .trees
            .split(&o.object, &self.options.tree)
            .map_err(|e| e.to_string())?;
        if lookup.hit {
            report.tree_cache_hits += 1;
        }
        let split = lookup.split.placed(lookup.to_world);
        timings.tree += ms(t);

        let mut pieces = Vec::new();
        let mut bonds = Vec::new();
        // Per wood part: the range of its pieces in `pieces`.
        let mut ranges = Vec::new();
        for (k, part) in split.wood.iter().enumerate() {
            let (lo, hi) = bounds_of(&part.mesh);
            let hit = blast.at.clamp(lo, hi).distance(blast.at) <= blast.radius;
            let first = pieces.len();
            let mut cut_ok = false;
            if hit {
                let t = Instant::now();
                let axis = grain_axis_near(&part.mesh, blast.at, blast.radius);
                let r = cut(
                    &mut self.fracturer,
                    &self.options,
                    &format!("{name}/wood_{k}"),
                    &part.mesh,
                    CutSpec {
                        material: info.material,
                        seed,
                        grain: Some(axis),
                    },
                    blast,
                );
                timings.fracture += ms(t);
                match r {
                    Ok(set) => {
                        let (ps, bs) = fragments(set, info.density, TerrainType::TreeWood);
                        bonds.extend(bs.into_iter().map(|(a, b, w)| (a + first, b + first, w)));
                        pieces.extend(ps);
                        cut_ok = true;
                    }
                    Err(error) => report.failed.push(BlastFailure {
                        object: format!("{name}/wood_{k}"),
                        error,
                    }),
                }
            }
            if !cut_ok {
                let mass = MassProperties::of_mesh(&part.mesh, info.density);
                pieces.push(NewPiece {
                    mesh: part.mesh.clone(),
                    mass: if mass.volume > 0.0 {
                        mass
                    } else {
                        leaf_mass(&part.mesh, info.density).0
                    },
                    cell: None,
                    kind: PieceKind::Solid,
                    terrain: TerrainType::TreeWood,
                });
            }
            ranges.push(first..pieces.len());
        }
        // Wood parts interpenetrate rather than share faces: pieces of different parts
        // whose bounds overlap are bonded (area: the smallest face of the overlap box).
        let pad = self.options.contact_tolerance.max(1e-4);
        for a in 0..ranges.len() {
            for b in a + 1..ranges.len() {
                for i in ranges[a].clone() {
                    for j in ranges[b].clone() {
                        let bi = bounds_of(&pieces[i].mesh);
                        let bj = bounds_of(&pieces[j].mesh);
                        if let Some(area) = box_overlap_area(bi, bj, pad) {
                            bonds.push((i, j, area));
                        }
                    }
                }
            }
        }
        let leaf_info = TerrainType::TreeLeaf.default_density();
        for cluster in &split.leaves {
            let (mass, _) = leaf_mass(&cluster.mesh, leaf_info);
            pieces.push(NewPiece {
                mesh: cluster.mesh.clone(),
                mass,
                cell: None,
                kind: PieceKind::Leaf,
                terrain: TerrainType::TreeLeaf,
            });
        }
        Ok(Group::standing(name, info, base, pieces, bonds))
    }

    /// Adds a group's pieces: dynamic (inside the radius, leaves, or a moving parent) with
    /// their impulse, or static in the support graph with their bonds and anchors.
    /// Announces them as replacing `replaced` before any of them is released.
    fn spawn(
        &mut self,
        replaced: u32,
        group: Group,
        blast: &Blast,
        backend: &mut dyn PhysicsBackend,
    ) -> SpawnCounts {
        let mut counts = SpawnCounts::default();
        let mut ids = Vec::with_capacity(group.pieces.len());
        let mut dynamic = Vec::with_capacity(group.pieces.len());
        let tol = self.options.anchor_tolerance;
        for np in group.pieces {
            let id = self.allocate();
            let bounds = bounds_of(&np.mesh);
            let cross_section = match np.kind {
                PieceKind::Leaf => leaf_mass(&np.mesh, 1.0).1,
                _ => np.mass.volume.max(0.0).powf(2.0 / 3.0),
            };
            let inside = np.mass.centroid.distance(blast.at) < blast.radius;
            let is_leaf = np.kind == PieceKind::Leaf;
            let fly = group.moving.is_some() || group.release_all || is_leaf || inside;
            if np.cell.is_some() {
                counts.cut += 1;
            }
            let anchored = !fly
                && (rests_on_base(&np.mesh, group.base, self.up, tol)
                    || (np.cell.is_none()
                        && lowest(bounds.0, bounds.1, self.up) <= group.base + tol)
                    || self.rests_on_ground(&np.mesh, tol));
            let piece = Piece {
                id,
                source: group.source.clone(),
                terrain: np.terrain,
                material: if is_leaf {
                    Material::Wood
                } else {
                    group.info.material
                },
                density: if is_leaf {
                    TerrainType::TreeLeaf.default_density()
                } else {
                    group.info.density
                },
                mesh: Arc::new(np.mesh),
                mass: np.mass,
                bounds,
                cell: np.cell,
                kind: np.kind,
                state: PieceState::Static,
                released: None,
                released_at: None,
                expires_at: None,
                base: group.base,
                cross_section,
            };
            self.pieces.insert(id, piece);
            if fly {
                dynamic.push(id);
            } else {
                let p = &self.pieces[&id];
                backend.add_static(id, &p.mesh, Pose::IDENTITY);
                let _ = self.graph.add_piece(id, anchored);
            }
            ids.push(id);
        }
        for &(a, b, area) in &group.bonds {
            let (a, b) = (ids[a], ids[b]);
            if self.graph.contains(a) && self.graph.contains(b) && area > 0.0 {
                let _ = self.graph.add_bond(a, b, area);
            }
        }
        for &(a, other, area) in &group.external {
            let a = ids[a];
            if self.graph.contains(a) && self.graph.contains(other) && area > 0.0 {
                let _ = self.graph.add_bond(a, other, area);
            }
        }
        self.events.push(Event::Fractured {
            id: replaced,
            source: group.source.clone(),
            pieces: ids,
            time: self.time,
        });
        for id in dynamic {
            let velocity = group.moving.unwrap_or((DVec3::ZERO, DVec3::ZERO));
            let leaf = self.pieces[&id].kind == PieceKind::Leaf;
            if group.moving.is_none() {
                if leaf {
                    counts.leaves += 1;
                } else {
                    counts.released += 1;
                }
            }
            self.make_dynamic(id, Release::Blast, velocity, backend, false);
            self.push(id, blast, backend);
            if group.moving.is_none() {
                self.events.push(Event::Released {
                    id,
                    cause: Release::Blast,
                    time: self.time,
                });
            }
        }
        counts
    }

    /// Lifts every dynamic piece that the crater's lip raised ground into (rubble lying
    /// where the ground now bulges, pieces just cut from it) until none of its vertices is
    /// below the ground: the rising ground carries them, instead of a physics engine
    /// finding them deep inside a solid. Returns how many moved.
    fn lift_out_of_ground(&self, blast: &Blast, backend: &mut dyn PhysicsBackend) -> usize {
        /// Clearance left under a lifted piece, metres.
        const CLEARANCE: f64 = 0.005;
        let Some(ground) = &self.ground else {
            return 0;
        };
        let up = self.up;
        let reach = self.options.crater.profile.lip_radius(blast.radius);
        let horizontal = |v: DVec3| v - up * v.dot(up);
        let mut lifted = 0;
        for p in self.pieces.values() {
            if p.state != PieceState::Dynamic {
                continue;
            }
            let Some(pose) = backend.pose(p.id) else {
                continue;
            };
            let (lo, hi) = posed_bounds(p, pose);
            if horizontal(blast.at.clamp(lo, hi) - blast.at).length() > reach {
                continue;
            }
            let depth = p
                .mesh
                .positions
                .iter()
                .filter_map(|v| {
                    let w = pose.apply(*v);
                    ground.height_at(w).map(|h| h - w.dot(up))
                })
                .fold(0.0, f64::max);
            if depth > 0.0 {
                let moved = Pose {
                    rotation: pose.rotation,
                    translation: pose.translation + up * (depth + CLEARANCE),
                };
                backend.set_pose(p.id, moved);
                lifted += 1;
            }
        }
        lifted
    }

    /// True when the lowest vertex of `mesh` lies within `tol` of the ground under it.
    fn rests_on_ground(&self, mesh: &Mesh, tol: f64) -> bool {
        let Some(ground) = &self.ground else {
            return false;
        };
        let Some(low) = mesh
            .positions
            .iter()
            .copied()
            .min_by(|a, b| a.dot(self.up).total_cmp(&b.dot(self.up)))
        else {
            return false;
        };
        ground
            .height_at(low)
            .is_some_and(|h| low.dot(self.up) <= h + tol)
    }

    /// Makes a static piece dynamic because of `cause`, pushed by the blast.
    fn release(
        &mut self,
        id: u32,
        cause: Release,
        blast: &Blast,
        backend: &mut dyn PhysicsBackend,
    ) {
        let _ = self.graph.remove_piece(id);
        self.make_dynamic(id, cause, (DVec3::ZERO, DVec3::ZERO), backend, true);
        self.push(id, blast, backend);
        self.events.push(Event::Released {
            id,
            cause,
            time: self.time,
        });
    }

    /// The blast's impulse on a dynamic piece.
    fn push(&self, id: u32, blast: &Blast, backend: &mut dyn PhysicsBackend) {
        let Some(p) = self.pieces.get(&id) else {
            return;
        };
        let pose = backend.pose(id).unwrap_or(Pose::IDENTITY);
        let c = pose.apply(p.mass.centroid);
        let j = self
            .options
            .impulse
            .impulse(blast, c, p.cross_section, self.up);
        if j != DVec3::ZERO {
            // Off the centre of mass towards the blast, so pieces tumble.
            let size = p.mass.volume.max(0.0).cbrt();
            let towards = (blast.at - c).normalize_or_zero();
            backend.apply_impulse(id, j, c + towards * (0.25 * size));
        }
    }

    /// Removes a piece everywhere (graph, backend, map).
    pub(super) fn remove_piece(
        &mut self,
        id: u32,
        backend: &mut dyn PhysicsBackend,
    ) -> Option<Piece> {
        if self.graph.contains(id) {
            let _ = self.graph.remove_piece(id);
        }
        backend.remove(id);
        self.pieces.remove(&id)
    }

    /// Re-adds a dynamic piece to a backend (used after breaking).
    pub(super) fn add_body(&self, id: u32, v: (DVec3, DVec3), backend: &mut dyn PhysicsBackend) {
        if let Some(p) = self.pieces.get(&id) {
            backend.add_dynamic(body(p, v.0, v.1));
        }
    }
}

/// What [`World::spawn`] made.
#[derive(Default)]
pub(super) struct SpawnCounts {
    cut: usize,
    released: usize,
    leaves: usize,
}
