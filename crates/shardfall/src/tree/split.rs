//! The wood/leaf split of one tree: classify, group into components, merge twigs into
//! wood parts, cluster leaves, and cut the meshes apart along triangle boundaries only.

use glam::DVec3;

use super::classify::{class_of_info, class_of_name, Class, Shape};
use super::cluster::cluster;
use super::grain::{grain_axis, Moments};
use super::{select_lod, TreeError, TreeOptions};
use crate::math::union_find::{find, singletons, union};
use crate::mesh::Mesh;
use crate::scene::{SceneObject, ScenePart};

/// A piece of wood (a trunk, a branch, with the twigs merged into it), to be fractured
/// with a wood pattern along its grain.
#[derive(Clone, Debug, PartialEq)]
pub struct WoodPart {
    /// The part's triangles, in the coordinates of the input parts (for a cached split,
    /// of the source frame: see [`TreeLookup::to_world`](super::TreeLookup::to_world)).
    pub mesh: Mesh,
    /// Unit grain axis: the principal axis of the part's surface by area-weighted PCA
    /// ([`grain_axis`]).
    pub axis: DVec3,
    /// `"<part name>#<k>"`: the name of the input part it came from and its rank among
    /// that part's wood parts (largest first). For a cache hit this is the name in the
    /// first instance split; [`part`](Self::part) indexes this instance's own part.
    pub name: String,
    /// Index of the input part (in the kept level of detail) it came from.
    pub part: usize,
}

/// Leaves released together: whole leaf components (cards, fronds, canopy volumes) that
/// lie near one another, never cut.
#[derive(Clone, Debug, PartialEq)]
pub struct LeafCluster {
    /// The cluster's triangles, in the coordinates of the input parts (or of the source
    /// frame, for a cached split).
    pub mesh: Mesh,
    /// Number of triangles (`mesh.triangle_count()`).
    pub triangles: usize,
    /// Number of leaf components in the cluster.
    pub components: usize,
}

/// How many triangles each rule decided (they add up to the kept level's triangles).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Classified {
    /// By their part's [`TerrainInfo`](crate::scene::TerrainInfo) (`TreeWood`, `TreeLeaf`).
    pub by_info: usize,
    /// By their material's name, else their part's name.
    pub by_name: usize,
    /// By the shape of their connected component.
    pub by_shape: usize,
}

/// A tree split into wood parts and leaf clusters. Every triangle of the kept level of
/// detail is in exactly one wood part or one leaf cluster, unchanged (nothing is lost,
/// nothing is cut).
#[derive(Clone, Debug, PartialEq)]
pub struct TreeSplit {
    /// Index of the kept level of detail ([`select_lod`]).
    pub lod: usize,
    /// Wood parts, largest area first.
    pub wood: Vec<WoodPart>,
    /// Leaf clusters, in order of their first leaf component.
    pub leaves: Vec<LeafCluster>,
    /// Triangles in all wood parts.
    pub wood_triangles: usize,
    /// Triangles in all leaf clusters.
    pub leaf_triangles: usize,
    /// Which rule decided how many triangles.
    pub classified: Classified,
}

impl TreeSplit {
    /// Triangles of the split: `wood_triangles + leaf_triangles`, which equals the
    /// triangles of the kept level of detail.
    #[must_use]
    pub fn triangles(&self) -> usize {
        self.wood_triangles + self.leaf_triangles
    }
}

/// The mesh's vertices welded by exact position (`-0.0` = `0.0`): each vertex's welded
/// id and the number of distinct positions. [`Topology::new`](crate::mesh::Topology::new)
/// does the same; this table mixes all 64 bits of each coordinate before probing, which
/// keeps probe sequences short on leaf-card buffers where that one's slots collide.
fn weld(positions: &[DVec3]) -> (Vec<u32>, usize) {
    fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    let n = positions.len();
    let bits = (2 * n).max(16).next_power_of_two().trailing_zeros();
    let mask = (1usize << bits) - 1;
    let mut table = vec![u32::MAX; 1 << bits];
    let mut keys: Vec<[u64; 3]> = Vec::with_capacity(n);
    let mut ids = Vec::with_capacity(n);
    for p in positions {
        let k = [
            (p.x + 0.0).to_bits(),
            (p.y + 0.0).to_bits(),
            (p.z + 0.0).to_bits(),
        ];
        let mut i = (mix(k[0] ^ mix(k[1] ^ mix(k[2]))) as usize) & mask;
        let id = loop {
            match table[i] {
                u32::MAX => {
                    let id = keys.len() as u32;
                    table[i] = id;
                    keys.push(k);
                    break id;
                }
                id if keys[id as usize] == k => break id,
                _ => i = (i + 1) & mask,
            }
        };
        ids.push(id);
    }
    (ids, keys.len())
}

/// True when the welded triangle has three distinct corners (only those have edges).
fn is_proper([a, b, c]: [u32; 3]) -> bool {
    a != b && b != c && a != c
}

/// The welded edges of the proper triangles, bucketed by their lower vertex: bucket `v`
/// is `start[v]..start[v + 1]` of `hi`/`side` (side = triangle × 3 + corner; the edge
/// runs from that corner to the next).
struct Edges {
    start: Vec<u32>,
    hi: Vec<u32>,
    side: Vec<u32>,
}

impl Edges {
    fn new(tris: &[[u32; 3]], vertices: usize) -> Edges {
        let mut start = vec![0u32; vertices + 1];
        for &t in tris.iter().filter(|&&t| is_proper(t)) {
            for k in 0..3 {
                start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
            }
        }
        for v in 0..vertices {
            start[v + 1] += start[v];
        }
        let total = start[vertices] as usize;
        let mut next = start.clone();
        let (mut hi, mut side) = (vec![0u32; total], vec![0u32; total]);
        for (i, &t) in tris.iter().enumerate() {
            if !is_proper(t) {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let slot = &mut next[a.min(b) as usize];
                hi[*slot as usize] = a.max(b);
                side[*slot as usize] = (i * 3 + k) as u32;
                *slot += 1;
            }
        }
        Edges { start, hi, side }
    }

    /// Calls `f(side, other)` for every pair of triangle sides on the same welded edge
    /// (`other` comes earlier in the bucket).
    fn for_each_pair(&self, mut f: impl FnMut(u32, u32)) {
        for v in 0..self.start.len() - 1 {
            let (s, e) = (self.start[v] as usize, self.start[v + 1] as usize);
            for i in s..e {
                for j in s..i {
                    if self.hi[i] == self.hi[j] {
                        f(self.side[i], self.side[j]);
                    }
                }
            }
        }
    }

    /// Every side that no other triangle shares (an open border).
    fn boundary_sides(&self) -> Vec<u32> {
        let mut out = Vec::new();
        for v in 0..self.start.len() - 1 {
            let (s, e) = (self.start[v] as usize, self.start[v + 1] as usize);
            for i in s..e {
                if !(s..e).any(|j| j != i && self.hi[j] == self.hi[i]) {
                    out.push(self.side[i]);
                }
            }
        }
        out
    }
}

/// Connected components of the triangles, where only triangles of the same class
/// (`classes` distinct values in `class`) connect: proper triangles through shared welded
/// edges (non-manifold edges connect too), and triangles with a repeated welded corner
/// (no edges of their own) through a shared welded vertex, so slivers stay with the
/// surface they sit on. Returns the count and each triangle's component, numbered by
/// lowest triangle. Touching at a single vertex does not connect two surfaces: the
/// canopy balls of a low-poly tree are separate leaves.
fn components(
    tris: &[[u32; 3]],
    edges: &Edges,
    class: &[u8],
    classes: usize,
    vertices: usize,
) -> (usize, Vec<u32>) {
    let n = tris.len();
    let mut parent = singletons(n);
    edges.for_each_pair(|s, o| {
        let (a, b) = (s / 3, o / 3);
        if class[a as usize] == class[b as usize] {
            union(&mut parent, a, b);
        }
    });
    if tris.iter().any(|&t| !is_proper(t)) {
        let mut at_vertex = vec![u32::MAX; vertices * classes];
        let improper = |proper_pass: bool| {
            tris.iter()
                .enumerate()
                .filter(move |(_, &t)| is_proper(t) == proper_pass)
        };
        for (t, tri) in improper(true) {
            for &v in tri {
                at_vertex[v as usize * classes + class[t] as usize] = t as u32;
            }
        }
        for (t, tri) in improper(false) {
            for &v in tri {
                let slot = v as usize * classes + class[t] as usize;
                match at_vertex[slot] {
                    u32::MAX => at_vertex[slot] = t as u32,
                    other => {
                        union(&mut parent, t as u32, other);
                    }
                }
            }
        }
    }
    let mut ids = vec![u32::MAX; n];
    let mut count = 0u32;
    for t in 0..n {
        let root = find(&mut parent, t as u32) as usize;
        if ids[root] == u32::MAX {
            ids[root] = count;
            count += 1;
        }
        ids[t] = ids[root];
    }
    (count as usize, ids)
}

/// One final component: its class and where it lies.
struct Comp {
    part: usize,
    class: Class,
    area: f64,
    /// Area-weighted centroid (vertex mean without area), input coordinates.
    centre: DVec3,
    lo: DVec3,
    hi: DVec3,
}

/// What a part's triangles became: the part's components (global ids from `base`).
struct PartComps {
    base: usize,
    comp_of_triangle: Vec<u32>,
}

/// Splits the most detailed level of `object` into wood parts and leaf clusters, in the
/// coordinates of its parts. This is the uncached split; [`TreeCache`](super::TreeCache)
/// remembers it per source mesh. See the [module docs](super) for the rules.
///
/// # Errors
/// [`TreeError::NoLods`], [`TreeError::NoTriangles`], [`TreeError::InvalidMesh`] (NaN
/// positions, indices out of range, ...), [`TreeError::InvalidOption`].
pub fn split_tree(object: &SceneObject, options: &TreeOptions) -> Result<TreeSplit, TreeError> {
    options.validate()?;
    if object.lods.is_empty() {
        return Err(TreeError::NoLods);
    }
    let lod = select_lod(object);
    split_parts(&object.lods[lod].parts, lod, options)
}

/// [`split_tree`] of the parts of level `lod`, options already checked.
pub(crate) fn split_parts(
    parts: &[ScenePart],
    lod: usize,
    options: &TreeOptions,
) -> Result<TreeSplit, TreeError> {
    if parts.iter().all(|p| p.mesh.indices.is_empty()) {
        return Err(TreeError::NoTriangles { lod });
    }
    let mut classified = Classified::default();
    let mut comps: Vec<Comp> = Vec::new();
    let mut per_part: Vec<Option<PartComps>> = Vec::with_capacity(parts.len());
    for (pi, part) in parts.iter().enumerate() {
        let mesh = &part.mesh;
        if mesh.indices.is_empty() {
            per_part.push(None);
            continue;
        }
        mesh.validate().map_err(|source| TreeError::InvalidMesh {
            part: pi,
            name: part.name.clone(),
            source,
        })?;
        let (welded, nv) = weld(&mesh.positions);
        let tris: Vec<[u32; 3]> = mesh
            .indices
            .iter()
            .map(|t| t.map(|i| welded[i as usize]))
            .collect();
        let edges = Edges::new(&tris, nv);
        let origin = mesh.positions[0];

        // Info, then material name, then part name; 2 = undecided.
        let info = class_of_info(part.info.as_ref());
        let by_part_name = class_of_name(&part.name);
        let by_material: Vec<Option<Class>> =
            mesh.materials.iter().map(|m| class_of_name(m)).collect();
        let mut class: Vec<u8> = Vec::with_capacity(mesh.indices.len());
        for s in &mesh.surfaces {
            let c = if let Some(c) = info {
                classified.by_info += 1;
                c as u8
            } else if let Some(c) = by_material
                .get(s.0 as usize)
                .copied()
                .flatten()
                .or(by_part_name)
            {
                classified.by_name += 1;
                c as u8
            } else {
                2
            };
            class.push(c);
        }

        if class.contains(&2) {
            classify_by_shape(mesh, &tris, &edges, nv, origin, &mut class, options);
            classified.by_shape += class.iter().filter(|&&c| c >= 2).count();
            for c in &mut class {
                *c &= 1; // 2 → wood (0), 3 → leaf (1): see classify_by_shape.
            }
        }
        let (count, comp_of_triangle) = components(&tris, &edges, &class, 2, nv);

        let base = comps.len();
        // Area and centroid only: the full moments are needed for shapes and axes alone.
        let mut area = vec![0.0f64; count];
        let mut first = vec![DVec3::ZERO; count];
        let mut vertex_sum = vec![(DVec3::ZERO, 0usize); count];
        let mut bounds =
            vec![(DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)); count];
        let mut comp_class = vec![Class::Wood; count];
        for (t, tri) in mesh.indices.iter().enumerate() {
            let c = comp_of_triangle[t] as usize;
            let [a, b, d] = tri.map(|i| mesh.positions[i as usize]);
            let (lo, hi) = &mut bounds[c];
            *lo = lo.min(a).min(b).min(d);
            *hi = hi.max(a).max(b).max(d);
            let s = (a - origin) + (b - origin) + (d - origin);
            let twice = (b - a).cross(d - a).length();
            if twice > 0.0 {
                area[c] += 0.5 * twice;
                first[c] += s * (twice / 6.0);
            }
            vertex_sum[c].0 += s;
            vertex_sum[c].1 += 3;
            comp_class[c] = if class[t] == 1 {
                Class::Leaf
            } else {
                Class::Wood
            };
        }
        for c in 0..count {
            let centre = origin
                + if area[c] > 0.0 {
                    first[c] / area[c]
                } else {
                    vertex_sum[c].0 / vertex_sum[c].1.max(1) as f64
                };
            comps.push(Comp {
                part: pi,
                class: comp_class[c],
                area: area[c],
                centre,
                lo: bounds[c].0,
                hi: bounds[c].1,
            });
        }
        per_part.push(Some(PartComps {
            base,
            comp_of_triangle,
        }));
    }

    // Wood: the components of at least `min_wood_fraction` of the largest area are parts
    // (largest first); the smaller ones join the nearest of them.
    let wood_comps: Vec<usize> = (0..comps.len())
        .filter(|&c| comps[c].class == Class::Wood)
        .collect();
    let largest = wood_comps
        .iter()
        .map(|&c| comps[c].area)
        .fold(0.0, f64::max);
    let threshold = options.min_wood_fraction * largest;
    let mut kept: Vec<usize> = wood_comps
        .iter()
        .copied()
        .filter(|&c| comps[c].area >= threshold)
        .collect();
    kept.sort_by(|&a, &b| comps[b].area.total_cmp(&comps[a].area).then(a.cmp(&b)));
    let mut output_of_comp = vec![u32::MAX; comps.len()];
    for (g, &c) in kept.iter().enumerate() {
        output_of_comp[c] = g as u32;
    }
    for &c in &wood_comps {
        if output_of_comp[c] != u32::MAX {
            continue;
        }
        let p = comps[c].centre;
        let mut best = (f64::INFINITY, 0usize);
        for (g, &k) in kept.iter().enumerate() {
            let d = p.clamp(comps[k].lo, comps[k].hi).distance_squared(p);
            if d < best.0 {
                best = (d, g);
            }
        }
        output_of_comp[c] = best.1 as u32;
    }
    let wood_parts = kept.len();

    // Leaves: whole components, clustered by their centroids.
    let leaf_comps: Vec<usize> = (0..comps.len())
        .filter(|&c| comps[c].class == Class::Leaf)
        .collect();
    let centres: Vec<DVec3> = leaf_comps.iter().map(|&c| comps[c].centre).collect();
    let (clusters, cluster_of) =
        cluster(&centres, options.leaf_clusters, options.leaf_cluster_size);
    let mut components_in = vec![0usize; clusters];
    for (i, &c) in leaf_comps.iter().enumerate() {
        output_of_comp[c] = (wood_parts as u32) + cluster_of[i];
        components_in[cluster_of[i] as usize] += 1;
    }

    // Cut the parts apart along triangle boundaries.
    let mut outputs = vec![Mesh::default(); wood_parts + clusters];
    for (pi, part) in parts.iter().enumerate() {
        let Some(pc) = &per_part[pi] else { continue };
        let out_of_triangle: Vec<u32> = pc
            .comp_of_triangle
            .iter()
            .map(|&c| output_of_comp[pc.base + c as usize])
            .collect();
        extract_groups(&part.mesh, &out_of_triangle, &mut outputs);
    }

    let mut rank_in_part = vec![0usize; parts.len()];
    let mut outputs = outputs.into_iter();
    let wood: Vec<WoodPart> = kept
        .iter()
        .map(|&c| {
            let part = comps[c].part;
            let k = rank_in_part[part];
            rank_in_part[part] += 1;
            let mesh = outputs.next().unwrap_or_default();
            WoodPart {
                axis: grain_axis(&mesh),
                mesh,
                name: format!("{}#{k}", parts[part].name),
                part,
            }
        })
        .collect();
    let leaves: Vec<LeafCluster> = components_in
        .iter()
        .map(|&components| {
            let mesh = outputs.next().unwrap_or_default();
            LeafCluster {
                triangles: mesh.triangle_count(),
                mesh,
                components,
            }
        })
        .collect();
    Ok(TreeSplit {
        lod,
        wood_triangles: wood.iter().map(|w| w.mesh.triangle_count()).sum(),
        leaf_triangles: leaves.iter().map(|l| l.triangles).sum(),
        wood,
        leaves,
        classified,
    })
}

/// Decides the undecided triangles (class 2) by the shape of their components: they
/// become 2 (wood) or 3 (leaf), so the caller can count them before masking to 0/1.
fn classify_by_shape(
    mesh: &Mesh,
    tris: &[[u32; 3]],
    edges: &Edges,
    vertices: usize,
    origin: DVec3,
    class: &mut [u8],
    options: &TreeOptions,
) {
    let (count, comp) = components(tris, edges, class, 3, vertices);
    let mut moments = vec![Moments::default(); count];
    let mut boundary = vec![0.0f64; count];
    let mut undecided = vec![false; count];
    for (t, tri) in mesh.indices.iter().enumerate() {
        if class[t] != 2 {
            continue;
        }
        let c = comp[t] as usize;
        undecided[c] = true;
        let p = tri.map(|i| mesh.positions[i as usize] - origin);
        moments[c].add(p[0], p[1], p[2]);
    }
    for side in edges.boundary_sides() {
        let (t, k) = ((side / 3) as usize, (side % 3) as usize);
        if class[t] == 2 {
            let tri = mesh.indices[t];
            let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
            boundary[comp[t] as usize] += mesh.positions[a].distance(mesh.positions[b]);
        }
    }
    let decided: Vec<u8> = (0..count)
        .map(|c| {
            if !undecided[c] {
                return 0;
            }
            // A component without area has no shape and nothing to fracture: a leaf.
            match Shape::of(&moments[c], boundary[c]) {
                Some(shape) => match shape.class(options) {
                    Class::Wood => 2,
                    Class::Leaf => 3,
                },
                None => 3,
            }
        })
        .collect();
    for (t, c) in class.iter_mut().enumerate() {
        if *c == 2 {
            *c = decided[comp[t] as usize];
        }
    }
}

/// Appends every triangle `t` of `mesh` to `outputs[out_of_triangle[t]]`, with its
/// vertices (positions, normals, UVs) compacted, its surface and material names.
fn extract_groups(mesh: &Mesh, out_of_triangle: &[u32], outputs: &mut [Mesh]) {
    let n_out = outputs.len();
    let (start, order) = crate::math::buckets::by_key(out_of_triangle, n_out);
    let nv = mesh.positions.len();
    let mut stamp = vec![u32::MAX; nv];
    let mut remap = vec![0u32; nv];
    for o in 0..n_out {
        let range = &order[start[o]..start[o + 1]];
        if range.is_empty() {
            continue;
        }
        let mut sub = Mesh {
            positions: Vec::new(),
            normals: mesh.normals.as_ref().map(|_| Vec::new()),
            uvs: mesh.uvs.as_ref().map(|_| Vec::new()),
            indices: Vec::with_capacity(range.len()),
            surfaces: Vec::with_capacity(range.len()),
            materials: mesh.materials.clone(),
        };
        for &t in range {
            let tri = mesh.indices[t as usize].map(|v| {
                let vi = v as usize;
                if stamp[vi] != o as u32 {
                    stamp[vi] = o as u32;
                    remap[vi] = sub.positions.len() as u32;
                    sub.positions.push(mesh.positions[vi]);
                    if let (Some(out), Some(src)) = (sub.normals.as_mut(), mesh.normals.as_ref()) {
                        out.push(src[vi]);
                    }
                    if let (Some(out), Some(src)) = (sub.uvs.as_mut(), mesh.uvs.as_ref()) {
                        out.push(src[vi]);
                    }
                }
                remap[vi]
            });
            sub.indices.push(tri);
            sub.surfaces.push(mesh.surfaces[t as usize]);
        }
        let out = &mut outputs[o];
        if out.indices.is_empty() && out.positions.is_empty() {
            *out = sub;
        } else {
            out.append(&sub);
        }
    }
}
