#!/usr/bin/env python3
"""Same-run crater benchmark: shardfall against the Python a user would write.

For each case (the same as crates/shardfall/benches/crater.rs: file, centre, radius,
vertex budget), times, as medians of --runs runs, excluding file I/O:

  trimesh   faces within the lip radius (1.2 r) cut out, `trimesh.remesh.subdivide_to_size`
            to an edge of r/8 (the target shardfall refines to), put back beside the other
            faces (leaving T-junctions along the cut, which shardfall does not), then the
            paper's bowl and clamped lip applied with numpy to every vertex.
  paper     the paper's global medial subdivision: every triangle of each mesh split 1→4
            (`trimesh.remesh.subdivide`) while fewer than radius × 10 vertices lie within
            the radius and the next pass stays within the vertex budget, then the same
            numpy displacement.
  shardfall the `crater_timing` example (release): `prepare` (validation and spatial grid),
            `crater` (refinement, displacement, normals) and `total` = both; the same
            median rule.

Usage: benches/.venv/bin/python benches/crater_compare.py [--runs N] [--data DIR]
       [--timing PATH-TO-crater_timing] [--out RESULTS.json]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# name, file, centre, radius, vertex budget (crates/shardfall/benches/crater.rs CASES).
CASES = [
    ("dem_stride32", "jacksboro_dem_coarse_stride32.glb", (15000.0, 0.0, 15000.0), 8.0, 65534),
    ("dem_stride8", "jacksboro_dem_coarse_stride8.glb", (15000.0, 0.0, 15000.0), 8.0, 65534),
    ("dem_tile64", "jacksboro_dem_tile64.glb", (13590.0, 0.0, 12200.0), 8.0, 65534),
    ("dem_full_275k", "jacksboro_dem_full_275k.glb", (15000.0, 0.0, 15000.0), 8.0, 1000000),
    ("mars_58_tiles", "mars_landform_q0_fullres.glb", (74.85, 55.0, -19.4), 8.0, 65534),
]


def meshes_of(path):
    """Every mesh node in world coordinates (y up), as (vertices, faces) float64/int64."""
    scene = trimesh.load(str(path), force="scene", process=False)
    out = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry[name]
        v = trimesh.transformations.transform_points(np.asarray(g.vertices, dtype=np.float64), transform)
        out.append((v, np.asarray(g.faces, dtype=np.int64)))
    return out


def displace(v, centre, r):
    """The paper's profile (bowl depth r, lip to 1.2 r of 0.15 r clamped at half), on y."""
    d = np.hypot(v[:, 0] - centre[0], v[:, 2] - centre[2])
    bowl = d <= r
    lip = (d > r) & (d < 1.2 * r)
    y = v[:, 1].copy()
    y[bowl] -= r * np.sin(np.pi / 2 * (1 - d[bowl] / r))
    y[lip] += np.minimum(0.15 * r * np.sin(np.pi * (d[lip] - r) / (0.2 * r)), 0.075 * r)
    v = v.copy()
    v[:, 1] = y
    return v, int(bowl.sum())


def trimesh_crater(meshes, centre, r):
    """Subdivide the faces near the crater to r/8, displace; returns vertices in radius."""
    inside = 0
    outer = 1.2 * r
    for v, f in meshes:
        tri = v[f]
        lo = tri[:, :, [0, 2]].min(axis=1)
        hi = tri[:, :, [0, 2]].max(axis=1)
        near = (lo[:, 0] <= centre[0] + outer) & (hi[:, 0] >= centre[0] - outer) & (
            lo[:, 1] <= centre[2] + outer) & (hi[:, 1] >= centre[2] - outer)
        if not near.any():
            continue
        sv, sf = trimesh.remesh.subdivide_to_size(v, f[near], max_edge=r / 8.0, max_iter=64)
        nv = np.vstack([v, sv])
        nf = np.vstack([f[~near], sf + len(v)])
        nv, k = displace(nv, centre, r)
        inside += k
        _ = nf
    return inside


def paper_crater(meshes, centre, r, budget):
    """Global medial subdivision while too few vertices in the radius, then displace."""
    inside = 0
    required = int(np.ceil(r * 10))
    for v, f in meshes:
        def count(vv):
            return int((np.hypot(vv[:, 0] - centre[0], vv[:, 2] - centre[2]) <= r).sum())
        k = count(v)
        # A medial pass adds one vertex per edge (about 1.5 per face).
        while k < required and len(v) + int(1.5 * len(f)) <= budget:
            v, f = trimesh.remesh.subdivide(v, f)
            k = count(v)
        v, k = displace(v, centre, r)
        inside += k
    return inside


def timed(fn, runs):
    times = []
    result = None
    for _ in range(runs):
        t = time.perf_counter()
        result = fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times), result


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--data", default=os.environ.get("SHARDFALL_DATA", str(ROOT.parent / "shared" / "data")))
    ap.add_argument("--timing", default=None, help="crater_timing binary (built if absent)")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    timing = a.timing
    if timing is None:
        target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "shardfall", "--example", "crater_timing"],
                       cwd=ROOT, check=True)
        timing = str(target / "release" / "examples" / "crater_timing")
    rows = []
    for name, file, centre, r, budget in CASES:
        path = Path(a.data) / "terrain" / file
        if not path.exists():
            print(f"skipping {name}: {path} not found", file=sys.stderr)
            continue
        meshes = meshes_of(path)
        t_trimesh, in_trimesh = timed(lambda: trimesh_crater(meshes, centre, r), a.runs)
        t_paper, in_paper = timed(lambda: paper_crater(meshes, centre, r, budget), a.runs)
        out = subprocess.run([timing, str(path), ",".join(map(str, centre)), str(r), str(a.runs), str(budget)],
                             capture_output=True, text=True, check=True)
        ours = json.loads(out.stdout.strip().splitlines()[-1])
        row = {
            "case": name, "vertices": ours["vertices"], "radius": r,
            "trimesh_ms": t_trimesh, "trimesh_in_radius": in_trimesh,
            "paper_ms": t_paper, "paper_in_radius": in_paper,
            "shardfall_total_ms": ours["total_ms"], "shardfall_prepare_ms": ours["prepare_ms"],
            "shardfall_crater_ms": ours["crater_ms"], "shardfall_vertices_added": ours["vertices_added"],
        }
        row["ratio_trimesh_vs_total"] = t_trimesh / ours["total_ms"]
        row["ratio_paper_vs_total"] = t_paper / ours["total_ms"]
        row["ratio_trimesh_vs_crater"] = t_trimesh / ours["crater_ms"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    print()
    print("| case | vertices | trimesh ms | paper ms | shardfall total ms (prepare + crater) | crater only ms | trimesh / total | paper / total | trimesh / crater |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for w in rows:
        print(f"| {w['case']} | {w['vertices']} | {w['trimesh_ms']:.2f} | {w['paper_ms']:.2f} | "
              f"{w['shardfall_total_ms']:.3f} ({w['shardfall_prepare_ms']:.3f} + {w['shardfall_crater_ms']:.3f}) | "
              f"{w['shardfall_crater_ms']:.3f} | {w['ratio_trimesh_vs_total']:.1f}× | {w['ratio_paper_vs_total']:.1f}× | "
              f"{w['ratio_trimesh_vs_crater']:.1f}× |")
    if a.out:
        Path(a.out).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
