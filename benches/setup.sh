#!/usr/bin/env bash
# Creates benches/.venv with the pinned oracle packages. Idempotent and quiet: a venv
# whose requirements are unchanged and whose packages import is left alone.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"

if [[ -f "$stamp" && "$(cat "$stamp")" == "$want" ]] &&
    "$venv/bin/python" -c 'import manifold3d, numpy, trimesh' 2>/dev/null; then
    exit 0
fi
command -v python3 >/dev/null || { echo "setup.sh: python3 not found" >&2; exit 1; }
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
"$venv/bin/python" -c 'import manifold3d, numpy, trimesh'
echo "$want" >"$stamp"
