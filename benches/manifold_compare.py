#!/usr/bin/env python3
"""Exact-boolean oracle and benchmark baseline for shardfall, using manifold3d.

For every cell of a placed pattern, computes the volume of mesh ∩ cell with
manifold3d (a big box trimmed by the cell's half-spaces, then intersected with the
mesh), in a local frame around the mesh so large coordinates keep their precision.

Modes:

  manifold_compare.py MESH PATTERN.json REPORT.json
      Per-cell volumes and the total time. The placement is read from REPORT.json
      (written by `shardfall fracture --report`).

  manifold_compare.py MESH PATTERN.json REPORT.json --check OUT.glb
      Also compares shardfall's per-cell volumes (the sum of fragment volumes per
      `extras.shardfall.cell` of OUT.glb) with manifold's; a difference above
      --tolerance (default 1e-6) of the input volume in any cell exits 1.

  manifold_compare.py --bench [--cli PATH] [--data DIR] [--out RESULTS.json]
      Times shardfall (the CLI's `timings_ms.fracture`, the cut with the pattern's complex
      built; `prepare` is reported beside it) and manifold3d on the
      benchmark cases (see BENCH_MESHES and BENCH_CELLS, or --case NAME=PATH for
      others), median of --runs runs,
      and writes the results as JSON. When the `fracture_timing` example is built
      beside the CLI, the same cut in a warm process (median of 20 calls, complex
      cached; the median of --runs such processes) is timed too: manifold3d runs warm
      in this process, so that is the like-for-like figure; and once more with
      `--prepared` (the mesh validated and analysed once, outside the timing, by
      `PreparedMesh`: what an engine blasting a loaded object pays per blast), and that
      with `--parallel` (`FractureOptions::parallel`: rayon's threads, as manifold3d
      uses every core; the calling thread is one of the pool's). Each run times those
      modes and then manifold3d back to back; `ratio_*` in the JSON are the medians of
      the runs' own ratios (manifold3d / shardfall), so a slow spell of the machine
      meets both sides of a ratio.

Cell planes: a plane with `neighbor = j >= 0` is taken as the perpendicular bisector
of sites i and j (across the grain for wood: z dropped), which is what shardfall's
cutter uses; split planes (`neighbor = -1`) are used as stored.
"""

import argparse
import json
import os
import shutil
import statistics
import struct
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import manifold3d as m3
import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

# The benchmark cases; the criterion bench (crates/shardfall/benches/fracture.rs) uses
# the same meshes, cell counts, seed and placement rule.
BENCH_MESHES = [
    ("icosphere_20k", "meshes/icosphere_s5.ply"),
    ("icosphere_80k", "meshes/icosphere_s6.ply"),
    ("icosphere_320k", "meshes/icosphere_s7.ply"),
    ("bunny", "meshes/stanford-bunny-closed.obj"),
    ("building", "meshes/building.ply"),
]
BENCH_CELLS = [16, 64, 256]
BENCH_SEED = 7


def load_mesh(path):
    """Vertices (float64, welded by exact value) and triangles of a closed mesh file."""
    loaded = trimesh.load(str(path), process=False)
    if isinstance(loaded, trimesh.Scene):
        # Every mesh node with its world transform, read without copying the meshes
        # (trimesh's own flattening copies their materials, which needs Pillow for
        # textured files; the oracle needs the geometry only).
        parts, offset = [], 0
        for node in loaded.graph.nodes_geometry:
            transform, name = loaded.graph[node]
            geometry = loaded.geometry[name]
            if not isinstance(geometry, trimesh.Trimesh):
                continue
            v = trimesh.transformations.transform_points(geometry.vertices, transform)
            parts.append((v, np.asarray(geometry.faces, dtype=np.int64) + offset))
            offset += len(v)
        if not parts:
            raise SystemExit(f"{path}: no triangle mesh found")
        verts = np.concatenate([v for v, _ in parts])
        faces = np.concatenate([f for _, f in parts])
    else:
        verts, faces = loaded.vertices, loaded.faces
    verts = np.ascontiguousarray(verts, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    # Weld by exact position (files split vertices at UV and normal seams).
    welded, inverse = np.unique(verts + 0.0, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    return welded, faces


def to_manifold(verts, faces, origin):
    local = np.ascontiguousarray(verts - origin, dtype=np.float64)
    mesh = m3.Mesh64(vert_properties=local, tri_verts=np.ascontiguousarray(faces, dtype=np.uint64))
    solid = m3.Manifold(mesh)
    status = solid.status()
    if str(status) not in ("Error.NoError", "NoError"):
        raise SystemExit(f"manifold3d rejects the mesh: {status}")
    return solid


def quat_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def cell_planes(pattern):
    """Per cell, a list of (point, outward unit normal) in the pattern frame."""
    wood = pattern.get("grain") is not None
    cells = pattern["cells"]
    sites = [np.array(c["site"], dtype=np.float64) for c in cells]
    out = []
    for i, cell in enumerate(cells):
        planes = []
        for plane in cell["planes"]:
            j = plane["neighbor"]
            if j >= 0:
                d = sites[j] - sites[i]
                if wood:
                    d[2] = 0.0
                point = (sites[i] + sites[j]) * 0.5
                normal = d / np.linalg.norm(d)
            else:
                point = np.array(plane["point"], dtype=np.float64)
                normal = np.array(plane["normal"], dtype=np.float64)
            planes.append((point, normal))
        out.append(planes)
    return out


def cell_volumes(verts, faces, pattern, placement):
    """Volume of mesh ∩ cell for every cell, and the seconds spent (build + booleans)."""
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    origin = (lo + hi) * 0.5
    planes = cell_planes(pattern)
    rot = quat_matrix(placement["rotation"])
    scale = float(placement["scale"])
    translation = np.array(placement["translation"], dtype=np.float64)

    start = time.perf_counter()
    solid = to_manifold(verts, faces, origin)
    half = (hi - lo) * 0.5 * 1.1 + 1e-6 * max(1.0, float(np.max(hi - lo)))
    box = m3.Manifold.cube(tuple(2 * half), True)
    volumes = []
    for cell in planes:
        piece = box
        for point, normal in cell:
            nw = rot @ normal
            pw = translation + scale * (rot @ point) - origin
            # Keep n·(w − p) ≤ 0, i.e. (−n)·w ≥ −n·p.
            piece = piece.trim_by_plane(tuple(-nw), float(-nw @ pw))
            if piece.is_empty():
                break
        if piece.is_empty():
            volumes.append(0.0)
            continue
        volumes.append((solid ^ piece).volume())
    elapsed = time.perf_counter() - start
    return volumes, solid.volume(), elapsed


def glb_extras(path):
    """The `extras` of every node of a .glb file (the JSON chunk only)."""
    data = Path(path).read_bytes()
    magic, _version, _length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        raise SystemExit(f"{path} is not a .glb file")
    chunk_len, chunk_type = struct.unpack_from("<II", data, 12)
    if chunk_type != 0x4E4F534A:
        raise SystemExit(f"{path}: first chunk is not JSON")
    doc = json.loads(data[20 : 20 + chunk_len])
    return [node.get("extras") or {} for node in doc.get("nodes", [])]


def shardfall_cell_volumes(glb, cells):
    per_cell = [0.0] * cells
    for extras in glb_extras(glb):
        info = extras.get("shardfall")
        if info is None:
            continue
        per_cell[int(info["cell"])] += float(info["volume"])
    return per_cell


def compare(args):
    pattern = json.loads(Path(args.pattern).read_text())
    report = json.loads(Path(args.report).read_text())
    verts, faces = load_mesh(args.mesh)
    volumes, input_volume, seconds = cell_volumes(verts, faces, pattern, report["placement"])
    print(f"{args.mesh}: {len(faces)} triangles, volume {input_volume:.12g}")
    print(f"manifold3d: {len(volumes)} cells in {seconds * 1e3:.1f} ms")
    if args.check is None:
        for i, v in enumerate(volumes):
            if v > 0.0:
                print(f"  cell {i}: {v:.12g}")
        return 0
    ours = shardfall_cell_volumes(args.check, len(volumes))
    tol = args.tolerance * abs(input_volume)
    worst, failed = 0.0, []
    for i, (a, b) in enumerate(zip(ours, volumes)):
        diff = abs(a - b)
        worst = max(worst, diff)
        if diff > tol:
            failed.append((i, a, b))
    for i, a, b in failed[:20]:
        print(f"  MISMATCH cell {i}: shardfall {a:.12g}, manifold3d {b:.12g}")
    total = abs(sum(ours) - input_volume) / abs(input_volume)
    print(
        f"check {args.check}: max cell difference {worst / abs(input_volume):.2e} of the input volume "
        f"(tolerance {args.tolerance:.0e}); shardfall total off by {total:.2e}"
    )
    if failed:
        print(f"FAILED: {len(failed)} of {len(volumes)} cells differ")
        return 1
    print("ok")
    return 0


def run(cmd):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{proc.stderr}")
    return proc.stdout


def find_cli(given):
    if given:
        return given
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for profile in ("release", "debug"):
        exe = target / profile / "shardfall"
        if exe.exists():
            return str(exe)
    exe = shutil.which("shardfall")
    if exe:
        return exe
    raise SystemExit("shardfall binary not found: build it (cargo build --release -p shardfall-cli) or pass --cli")


def find_timing(cli):
    """The `fracture_timing` example beside the CLI binary (built by
    `cargo build --release --example fracture_timing -p shardfall`), if present."""
    exe = Path(cli).parent / "examples" / "fracture_timing"
    return str(exe) if exe.exists() else None


def bench(args):
    cli = find_cli(args.cli)
    data = Path(args.data) if args.data else Path(os.environ.get("SHARDFALL_DATA", ROOT.parent / "shared" / "data"))
    if not data.is_dir():
        print("skipping: shared data not found (set SHARDFALL_DATA or place shared/ beside the clone)")
        return 0
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cases = [tuple(c.split("=", 1)) for c in args.case] if args.case else BENCH_MESHES
        for name, rel in cases:
            if args.only and not any(o in name for o in args.only):
                continue
            path = data / rel
            if not path.exists():
                print(f"skipping {name}: {path} not found")
                continue
            verts, faces = load_mesh(path)
            lo, hi = verts.min(axis=0), verts.max(axis=0)
            centre = (lo + hi) * 0.5
            # Blast radius: half of the half-diagonal, as in the criterion bench.
            radius = 0.25 * float(np.linalg.norm(hi - lo))
            at = ",".join(repr(float(c)) for c in centre)
            for cells in args.cells or BENCH_CELLS:
                pattern_path = tmp / f"p{cells}.json"
                run([cli, "pattern", "--material", "concrete", "--cells", str(cells), "--seed", str(BENCH_SEED), "--out", pattern_path])
                ours = []
                prep = []
                for _ in range(args.runs):
                    report_path = tmp / "r.json"
                    run([cli, "fracture", path, "--pattern", pattern_path, "--at", at, "--radius", repr(radius),
                         "--seed", str(BENCH_SEED), "--out", tmp / "o.glb", "--report", report_path])
                    report = json.loads(report_path.read_text())
                    ours.append(report["timings_ms"]["fracture"])
                    prep.append(report["timings_ms"].get("prepare", 0.0))
                timing = find_timing(cli)
                # The same cut in a warm process (complex cached, buffers grown), as a
                # program that fractures more than once runs it, one process per mode and
                # run; manifold3d is timed warm too. Each run times every mode and then
                # manifold3d, back to back, so that both meet the same machine: the
                # ratios are the medians of the runs' own ratios (this host's speed swings
                # by 2x within minutes), the times the medians of the runs.
                modes = {
                    "warm": [],
                    # The mesh prepared once (`PreparedMesh`), then cut the same way.
                    "--prepared": ["--prepared"],
                    # The same on rayon's threads (`FractureOptions::parallel`):
                    # manifold3d uses every core too.
                    "--parallel": ["--prepared", "--parallel"],
                }
                medians = {mode: [] for mode in modes}
                pattern = json.loads(pattern_path.read_text())
                theirs = []
                cpu = []
                for _ in range(args.runs):
                    for mode, flags in (modes.items() if timing else []):
                        out = run([timing, path, str(cells), *flags])
                        found = re.search(r"median ([0-9.]+) ms", out)
                        medians[mode].append(float(found.group(1)) if found else None)
                    c0 = time.process_time()
                    _, _, seconds = cell_volumes(verts, faces, pattern, report["placement"])
                    cpu.append((time.process_time() - c0) / seconds)
                    theirs.append(seconds * 1e3)

                def pick(mode):
                    times = [t for t in medians[mode] if t is not None]
                    return statistics.median(times) if times else None

                def ratio(mode):
                    per_run = [m / t for m, t in zip(theirs, medians[mode]) if t]
                    return statistics.median(per_run) if per_run else None

                warm = pick("warm")
                warm_prepared = pick("--prepared")
                warm_parallel = pick("--parallel")
                row = {
                    "mesh": name,
                    "file": rel,
                    "triangles": int(len(faces)),
                    "cells": cells,
                    "fragments": len(report["fragments"]),
                    "shardfall_ms": statistics.median(ours),
                    "shardfall_prepare_ms": statistics.median(prep),
                    "shardfall_warm_ms": warm,
                    "shardfall_warm_prepared_ms": warm_prepared,
                    "shardfall_warm_prepared_parallel_ms": warm_parallel,
                    "manifold3d_ms": statistics.median(theirs),
                    # CPU seconds per wall second: the cores manifold3d kept busy.
                    "manifold3d_cores": statistics.median(cpu),
                    # Medians of the runs' own ratios (manifold3d / shardfall, back to back).
                    "ratio_warm": ratio("warm"),
                    "ratio_prepared": ratio("--prepared"),
                    "ratio_parallel": ratio("--parallel"),
                    "runs": args.runs,
                }
                results.append(row)
                print(
                    f"{name:>15} {cells:>4} cells: shardfall {row['shardfall_ms']:9.1f} ms (+{row['shardfall_prepare_ms']:.1f} prepare; "
                    f"warm {warm if warm is not None else float('nan'):.2f} ms, "
                    f"prepared {warm_prepared if warm_prepared is not None else float('nan'):.2f} ms, "
                    f"parallel {warm_parallel if warm_parallel is not None else float('nan'):.2f} ms), "
                    f"manifold3d {row['manifold3d_ms']:9.1f} ms on {row['manifold3d_cores']:.1f} cores ({row['fragments']} fragments)",
                    flush=True,
                )
    doc = {
        "seed": BENCH_SEED,
        "radius_rule": "0.25 * |bounds max - bounds min|, at the bounds centre",
        "manifold3d": getattr(m3, "__version__", "3.5.5 (requirements.txt)"),
        "date": time.strftime("%Y-%m-%d"),
        "machine": {"cpus": os.cpu_count(), "platform": sys.platform},
        "results": results,
    }
    Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mesh", nargs="?", help="the input mesh (.ply, .obj, .stl, .glb)")
    p.add_argument("pattern", nargs="?", help="the pattern JSON")
    p.add_argument("report", nargs="?", help="REPORT.json of `shardfall fracture` (for the placement)")
    p.add_argument("--check", metavar="OUT.glb", help="compare with shardfall's fragments in OUT.glb")
    p.add_argument("--tolerance", type=float, default=1e-6, help="relative to the input volume (default 1e-6)")
    p.add_argument("--bench", action="store_true", help="time the benchmark cases")
    p.add_argument("--cli", help="path of the shardfall binary (default: target/release/shardfall)")
    p.add_argument("--data", help="shared data folder (default: $SHARDFALL_DATA or ../shared/data)")
    p.add_argument("--out", default="manifold_bench.json", help="bench results file")
    p.add_argument("--runs", type=int, default=3, help="runs per bench case (median)")
    p.add_argument("--only", action="append", help="bench only meshes whose name contains this (repeatable)")
    p.add_argument("--cells", type=int, action="append", help="bench only these cell counts (repeatable)")
    p.add_argument(
        "--case",
        action="append",
        metavar="NAME=PATH",
        help="bench this mesh (PATH relative to --data) instead of the built-in cases (repeatable)",
    )
    args = p.parse_args()
    if any("=" not in c for c in args.case or []):
        p.error("--case takes NAME=PATH, e.g. --case torus=meshes/torus_8700.stl")
    if args.bench:
        return bench(args)
    if not (args.mesh and args.pattern and args.report):
        p.error("MESH, PATTERN.json and REPORT.json are required (or use --bench)")
    return compare(args)


if __name__ == "__main__":
    sys.exit(main())
