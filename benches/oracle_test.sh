#!/usr/bin/env bash
# Fractures a few closed meshes with 64 cells and checks every cell's volume against
# manifold3d's exact booleans (benches/manifold_compare.py --check). Needs benches/.venv
# (benches/setup.sh). Prints "N passed, M failed"; exits 1 on any mismatch.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
py="$here/.venv/bin/python"
[[ -x "$py" ]] || { echo "oracle_test.sh: run benches/setup.sh first" >&2; exit 1; }

target="${CARGO_TARGET_DIR:-$root/target}"
cargo build --quiet --release -p shardfall-cli --manifest-path "$root/Cargo.toml"
cli="$target/release/shardfall"

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# An off-centre box, always available.
cat >"$work/box.obj" <<'OBJ'
v 1 2 3
v 3 2 3
v 1 3 3
v 3 3 3
v 1 2 5
v 3 2 5
v 1 3 5
v 3 3 5
f 1 3 4
f 1 4 2
f 5 6 8
f 5 8 7
f 1 2 6
f 1 6 5
f 3 7 8
f 3 8 4
f 1 5 7
f 1 7 3
f 2 4 8
f 2 8 6
OBJ
meshes=("$work/box.obj")

data="${SHARDFALL_DATA:-$root/../shared/data}"
if [[ -d "$data/meshes" ]]; then
    for name in building.ply stanford-bunny-closed.obj icosphere_s5.ply; do
        if [[ -f "$data/meshes/$name" ]]; then
            meshes+=("$data/meshes/$name")
        else
            echo "skipping $name: not in $data/meshes"
        fi
    done
else
    echo "skipping the shared meshes: shared data not found (set SHARDFALL_DATA or place shared/ beside the clone)"
fi

passed=0
failed=0
seed=1
for mesh in "${meshes[@]}"; do
    name="$(basename "$mesh")"
    # Impact a tenth of the extent off the bounds centre; radius a quarter of the diagonal.
    read -r at radius < <("$py" - "$mesh" <<'PY'
import sys
import numpy as np
import trimesh
m = trimesh.load(sys.argv[1], process=False, force="mesh")
lo, hi = m.vertices.min(axis=0), m.vertices.max(axis=0)
at = (lo + hi) * 0.5 + 0.1 * (hi - lo) * np.array([1.0, -0.5, 0.3])
print(",".join(repr(float(c)) for c in at), repr(0.25 * float(np.linalg.norm(hi - lo))))
PY
)
    pattern="$work/pattern-$seed.json"
    "$cli" pattern --material concrete --cells 64 --seed "$seed" --out "$pattern" >/dev/null
    if "$cli" fracture "$mesh" --pattern "$pattern" --at "$at" --radius "$radius" --seed "$seed" \
        --out "$work/out.glb" --report "$work/report.json" &&
        "$py" "$here/manifold_compare.py" "$mesh" "$pattern" "$work/report.json" --check "$work/out.glb"; then
        echo "PASS $name"
        passed=$((passed + 1))
    else
        echo "FAIL $name"
        failed=$((failed + 1))
    fi
    seed=$((seed + 1))
done

echo "$passed passed, $failed failed"
[[ "$failed" -eq 0 ]]
