//! [`World::step`] and the lifecycle rules of [`crate::lifecycle`] applied to the world.

use glam::DVec3;

use super::dispatch::mix;
use super::world::{PieceKind, PieceState, World};
use super::{Event, Release};
use crate::backend::{PhysicsBackend, Pose};
use crate::object::fracture_object;
use crate::pattern::{Pattern, SitePacking};
use crate::placement::Placement;

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepOutcome {
    /// Pieces that expired.
    pub expired: usize,
    /// Large pieces broken for the budget.
    pub broken: usize,
    /// Dynamic pieces after the step.
    pub dynamic: usize,
    /// Of those, asleep.
    pub sleeping: usize,
}

impl World {
    /// Advances the backend by `dt` seconds, then applies the lifecycle: expired pieces
    /// are removed, and the large-piece budget is enforced.
    pub fn step(&mut self, dt: f64, backend: &mut dyn PhysicsBackend) -> StepOutcome {
        backend.step(dt);
        if dt.is_finite() && dt > 0.0 {
            self.time += dt;
        }
        let mut out = StepOutcome::default();
        if self.options.lifecycle.enabled {
            let now = self.time;
            let up = self.up;
            let floor = self.lowest.map(|h| h - self.options.lifecycle.fall_limit);
            let expired: Vec<u32> = self
                .pieces
                .values()
                .filter(|p| p.state == PieceState::Dynamic)
                .filter(|p| {
                    p.expires_at.is_some_and(|t| t <= now)
                        || floor.is_some_and(|floor| {
                            backend
                                .pose(p.id)
                                .is_some_and(|pose| pose.apply(p.mass.centroid).dot(up) < floor)
                        })
                })
                .map(|p| p.id)
                .collect();
            for id in expired {
                self.remove_piece(id, backend);
                self.events.push(Event::Expired { id, time: now });
                out.expired += 1;
            }
            let (broken, removed) = self.enforce_budget(backend);
            out.broken = broken;
            out.expired += removed;
        }
        for p in self
            .pieces
            .values()
            .filter(|p| p.state == PieceState::Dynamic)
        {
            out.dynamic += 1;
            if backend.is_sleeping(p.id) {
                out.sleeping += 1;
            }
        }
        out
    }

    /// Removes the oldest small dynamic pieces (debris and small solids) over
    /// [`crate::lifecycle::LifecycleOptions::max_debris`], then breaks the oldest large
    /// dynamic pieces over the budget into small, short-lived ones, or removes them whole
    /// when their debris would pass `max_debris` or they cannot be cut (the budget holds
    /// whatever the geometry); returns how many broke and how many went.
    pub(super) fn enforce_budget(&mut self, backend: &mut dyn PhysicsBackend) -> (usize, usize) {
        let life = self.options.lifecycle;
        if !life.enabled {
            return (0, 0);
        }
        let mut smalls: Vec<(f64, u32)> = self
            .pieces
            .values()
            .filter(|p| {
                p.state == PieceState::Dynamic
                    && (p.kind == PieceKind::Debris
                        || (p.kind == PieceKind::Solid && !p.is_large(life.small_volume)))
            })
            .map(|p| (p.released_at.unwrap_or(0.0), p.id))
            .collect();
        let mut removed = 0;
        if smalls.len() > life.max_debris {
            smalls.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let now = self.time;
            for &(_, id) in &smalls[..smalls.len() - life.max_debris] {
                self.remove_piece(id, backend);
                self.events.push(Event::Expired { id, time: now });
                removed += 1;
            }
        }
        let mut small = smalls.len().min(life.max_debris);
        let mut large: Vec<(f64, u32)> = self
            .pieces
            .values()
            .filter(|p| p.is_large(life.small_volume))
            .map(|p| (p.released_at.unwrap_or(0.0), p.id))
            .collect();
        if large.len() <= life.max_large {
            return (0, removed);
        }
        large.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let excess = large.len() - life.max_large;
        let pattern_ok = self
            .break_pattern
            .as_ref()
            .is_some_and(|p| p.len() == life.break_cells);
        if !pattern_ok {
            self.break_pattern = Pattern::concrete(
                life.break_cells,
                self.options.seed ^ 0xb4ea_c0de,
                SitePacking::Uniform,
            )
            .ok();
        }
        let now = self.time;
        let mut broken = 0;
        for &(_, id) in &large[..excess] {
            let Some(p) = self.pieces.get(&id) else {
                continue;
            };
            if small + life.break_cells > life.max_debris {
                self.remove_piece(id, backend);
                self.events.push(Event::Expired { id, time: now });
                removed += 1;
                continue;
            }
            let pose = backend.pose(id).unwrap_or(Pose::IDENTITY);
            let velocity = backend.velocity(id).unwrap_or((DVec3::ZERO, DVec3::ZERO));
            let mesh = pose.mesh(&p.mesh);
            let centre = pose.apply(p.mass.centroid);
            let radius = p
                .mesh
                .positions
                .iter()
                .map(|&q| pose.apply(q).distance(centre))
                .fold(0.0, f64::max)
                .max(1e-3);
            let seed = mix(self.options.seed, u64::MAX - id as u64, id);
            let placement = Placement::random(seed, centre, radius);
            let set = self.break_pattern.as_ref().and_then(|pattern| {
                fracture_object(
                    &mut self.fracturer,
                    &p.source,
                    &mesh,
                    pattern,
                    &placement,
                    &self.options.object,
                )
                .ok()
            });
            // A pattern cell can give more than one connected piece.
            let set = set.filter(|s| small + s.set.fragments.len() <= life.max_debris);
            let parent = self.remove_piece(id, backend);
            let (Some(set), Some(parent)) = (set, parent) else {
                self.events.push(Event::Expired { id, time: now });
                removed += 1;
                continue;
            };
            broken += 1;
            small += set.set.fragments.len();
            let mut ids = Vec::with_capacity(set.set.fragments.len());
            for f in set.set.fragments {
                let nid = self.allocate();
                let bounds = f.bounds;
                let mass = f.mass.with_density(parent.density);
                self.pieces.insert(
                    nid,
                    super::world::Piece {
                        id: nid,
                        source: parent.source.clone(),
                        terrain: parent.terrain,
                        material: parent.material,
                        density: parent.density,
                        mesh: std::sync::Arc::new(f.mesh),
                        cross_section: mass.volume.max(0.0).powf(2.0 / 3.0),
                        mass,
                        bounds,
                        cell: Some(f.cell),
                        kind: PieceKind::Debris,
                        state: PieceState::Dynamic,
                        released: Some(parent.released.unwrap_or(Release::Blast)),
                        released_at: Some(now),
                        expires_at: Some(now + life.ttl),
                        base: parent.base,
                    },
                );
                self.add_body(nid, velocity, backend);
                ids.push(nid);
            }
            self.events.push(Event::Broken {
                id,
                pieces: ids,
                time: now,
            });
        }
        (broken, removed)
    }
}
