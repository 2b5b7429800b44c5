#!/usr/bin/env python3
"""Same-run crater benchmark: shardfall against the Python a user would write.

For each case (the same as crates/shardfall/benches/crater.rs: file, centre, radius,
vertex budget, optional horizontal crop box), times, as medians of --runs runs (fewer,
but at least 3, for a baseline whose runs pass --max-seconds), excluding file I/O:

  trimesh   faces within the lip radius (1.2 r) cut out, `trimesh.remesh.subdivide_to_size`
            to an edge of r/8 (the target shardfall refines to), put back beside the other
            faces (leaving T-junctions along the cut, which shardfall does not), then the
            paper's bowl and clamped lip applied with numpy to every vertex.
  paper     the paper's global medial subdivision: every triangle of each mesh split 1→4
            (`trimesh.remesh.subdivide`) while fewer than radius × 10 vertices lie within
            the radius and the next pass stays within the vertex budget, then the same
            numpy displacement. Only meshes whose bounds meet the lip disc are subdivided
            (a user would not refine tiles the crater misses). When the budget stops it
            first, the crater is not resolved: see `paper_in_radius`.
  shardfall the `crater_timing` example (release): `prepare` (validation and spatial grid),
            `crater` (refinement, displacement, normals) and `total` = both (per run, then
            the median), medians of --shardfall-runs runs.

Every row also gives the vertices after the crater and the vertices within the radius
(trimesh's subdivide_to_size does not merge the vertices it makes, so its counts include
copies along subdivided edges).

Usage: benches/.venv/bin/python benches/crater_compare.py [--runs N] [--max-seconds S] [--shardfall-runs N]
       [--data DIR] [--timing PATH-TO-crater_timing] [--out RESULTS.json] [--only CASE,...]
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

# name, file, centre, radius, vertex budget, crop box (x0, z0, x1, z1) or None
# (crates/shardfall/benches/crater.rs CASES).
CASES = [
    ("dem_stride32", "jacksboro_dem_coarse_stride32.glb", (15000.0, 0.0, 15000.0), 8.0, 65534, None),
    ("dem_stride8", "jacksboro_dem_coarse_stride8.glb", (15000.0, 0.0, 15000.0), 8.0, 65534, None),
    ("dem_tile64", "jacksboro_dem_tile64.glb", (13590.0, 0.0, 12200.0), 8.0, 65534, None),
    ("dem_full_275k", "jacksboro_dem_full_275k.glb", (15000.0, 0.0, 15000.0), 8.0, 1000000, None),
    ("mars_58_tiles", "mars_landform_q0_fullres.glb", (74.85, 55.0, -19.4), 8.0, 65534, None),
    # 256 x 250 samples of the full DEM: 64,000 vertices, the 65k-vertex tile of the issue.
    ("dem_crop_64k", "jacksboro_dem_full_275k.glb", (15000.0, 0.0, 15000.0), 8.0, 65534,
     (5400.0, 3200.0, 24500.0, 26300.0)),
]


def crop(v, f, box):
    """Faces whose corners all lie in the horizontal box, unused vertices dropped (order kept)."""
    x0, z0, x1, z1 = box
    ok = (v[:, 0] >= x0) & (v[:, 0] <= x1) & (v[:, 2] >= z0) & (v[:, 2] <= z1)
    f = f[ok[f].all(axis=1)]
    used = np.zeros(len(v), dtype=bool)
    used[f.ravel()] = True
    remap = np.cumsum(used) - 1
    return v[used], remap[f]


def meshes_of(path, box=None):
    """Every mesh node in world coordinates (y up), as (vertices, faces) float64/int64."""
    scene = trimesh.load(str(path), force="scene", process=False)
    out = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry[name]
        v = trimesh.transformations.transform_points(np.asarray(g.vertices, dtype=np.float64), transform)
        f = np.asarray(g.faces, dtype=np.int64)
        if box is not None:
            v, f = crop(v, f, box)
        out.append((v, f))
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
    """Subdivide the faces near the crater to r/8, displace; returns (vertices in radius,
    vertices after)."""
    inside = 0
    after = 0
    outer = 1.2 * r
    for v, f in meshes:
        tri = v[f]
        lo = tri[:, :, [0, 2]].min(axis=1)
        hi = tri[:, :, [0, 2]].max(axis=1)
        near = (lo[:, 0] <= centre[0] + outer) & (hi[:, 0] >= centre[0] - outer) & (
            lo[:, 1] <= centre[2] + outer) & (hi[:, 1] >= centre[2] - outer)
        if not near.any():
            after += len(v)
            continue
        sv, sf = trimesh.remesh.subdivide_to_size(v, f[near], max_edge=r / 8.0, max_iter=64)
        nv = np.vstack([v, sv])
        nf = np.vstack([f[~near], sf + len(v)])
        nv, k = displace(nv, centre, r)
        inside += k
        after += len(nv)
        _ = nf
    return inside, after


def paper_crater(meshes, centre, r, budget):
    """Global medial subdivision while too few vertices in the radius, then displace;
    returns (vertices in radius, vertices after)."""
    inside = 0
    after = 0
    required = int(np.ceil(r * 10))
    outer = 1.2 * r
    for v, f in meshes:
        lo, hi = v.min(axis=0), v.max(axis=0)
        if (lo[0] > centre[0] + outer or hi[0] < centre[0] - outer
                or lo[2] > centre[2] + outer or hi[2] < centre[2] - outer):
            after += len(v)
            continue

        def count(vv):
            return int((np.hypot(vv[:, 0] - centre[0], vv[:, 2] - centre[2]) <= r).sum())
        k = count(v)
        # A medial pass adds one vertex per edge (about 1.5 per face).
        while k < required and len(v) + int(1.5 * len(f)) <= budget:
            v, f = trimesh.remesh.subdivide(v, f)
            k = count(v)
        v, k = displace(v, centre, r)
        inside += k
        after += len(v)
    return inside, after


def timed(fn, runs, max_seconds):
    """Median ms of `runs` runs; stops early (after at least 3) once max_seconds are spent."""
    times = []
    result = None
    start = time.perf_counter()
    for i in range(runs):
        t = time.perf_counter()
        result = fn()
        times.append((time.perf_counter() - t) * 1e3)
        if i >= 2 and time.perf_counter() - start > max_seconds:
            break
    return statistics.median(times), len(times), result


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--max-seconds", type=float, default=60.0)
    ap.add_argument("--shardfall-runs", type=int, default=51,
                    help="runs of crater_timing (cheap; more runs steady the median on a noisy machine)")
    ap.add_argument("--only", default=None, help="comma-separated case names")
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
    only = set(a.only.split(",")) if a.only else None
    for name, file, centre, r, budget, box in CASES:
        if only is not None and name not in only:
            continue
        path = Path(a.data) / "terrain" / file
        if not path.exists():
            print(f"skipping {name}: {path} not found", file=sys.stderr)
            continue
        meshes = meshes_of(path, box)
        t_trimesh, n_trimesh, (in_trimesh, after_trimesh) = timed(
            lambda: trimesh_crater(meshes, centre, r), a.runs, a.max_seconds)
        t_paper, n_paper, (in_paper, after_paper) = timed(
            lambda: paper_crater(meshes, centre, r, budget), a.runs, a.max_seconds)
        cmd = [timing, str(path), ",".join(map(str, centre)), str(r), str(a.shardfall_runs), str(budget)]
        if box is not None:
            cmd.append(",".join(map(str, box)))
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        ours = json.loads(out.stdout.strip().splitlines()[-1])
        row = {
            "case": name, "vertices": ours["vertices"], "radius": r, "budget": budget,
            "required_in_radius": int(np.ceil(r * 10)),
            "trimesh_ms": t_trimesh, "trimesh_runs": n_trimesh, "trimesh_in_radius": in_trimesh,
            "trimesh_vertices_after": after_trimesh,
            "paper_ms": t_paper, "paper_runs": n_paper, "paper_in_radius": in_paper,
            "paper_vertices_after": after_paper,
            "shardfall_total_ms": ours["total_ms"], "shardfall_prepare_ms": ours["prepare_ms"],
            "shardfall_crater_ms": ours["crater_ms"], "shardfall_vertices_added": ours["vertices_added"],
            "shardfall_vertices_after": ours["vertices_after"], "shardfall_in_radius": ours["in_radius"],
            "shardfall_budget_reached": ours["budget_reached"], "shardfall_runs": ours["runs"],
        }
        row["ratio_trimesh_vs_total"] = t_trimesh / ours["total_ms"]
        row["ratio_paper_vs_total"] = t_paper / ours["total_ms"]
        row["ratio_trimesh_vs_crater"] = t_trimesh / ours["crater_ms"]
        row["ratio_paper_vs_crater"] = t_paper / ours["crater_ms"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    print()
    print("| case | vertices before | after: shardfall / trimesh / paper | in radius: shardfall / trimesh / paper "
          "| shardfall prepare ms | crater ms | total ms | trimesh ms | paper ms | trimesh / total | trimesh / crater "
          "| paper / total | paper / crater |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for w in rows:
        print(f"| {w['case']} | {w['vertices']} | {w['shardfall_vertices_after']} / {w['trimesh_vertices_after']} / "
              f"{w['paper_vertices_after']} | {w['shardfall_in_radius']} / {w['trimesh_in_radius']} / {w['paper_in_radius']} | "
              f"{w['shardfall_prepare_ms']:.3f} | {w['shardfall_crater_ms']:.3f} | {w['shardfall_total_ms']:.3f} | "
              f"{w['trimesh_ms']:.2f} | {w['paper_ms']:.2f} | {w['ratio_trimesh_vs_total']:.1f}× | "
              f"{w['ratio_trimesh_vs_crater']:.1f}× | {w['ratio_paper_vs_total']:.1f}× | {w['ratio_paper_vs_crater']:.1f}× |")
    if a.out:
        Path(a.out).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
