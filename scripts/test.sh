#!/usr/bin/env bash
# The whole test suite, as CI runs it: formatting, lints, tests, docs, and the
# manifold3d oracle when Python is available. Run from anywhere: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

step() { printf '\n==> %s\n' "$*"; }

# A whole-suite run gains nothing from incremental caches (about a gigabyte).
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"
df -h . | tail -n 1 | awk '{print "disk free at start: " $4 " of " $2}'

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings
# The core without its default `parallel` feature (the sequential cut alone).
cargo clippy -p shardfall --no-default-features --features io --lib -- -D warnings

step "cargo test"
# Property tests draw from a fixed seed here, so a CI run is reproducible; run
# `cargo test` on its own (or set another PROPTEST_RNG_SEED) to explore new cases.
PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-20261214}" cargo test --workspace

step "cargo doc"
RUSTDOCFLAGS=-Dwarnings cargo doc --no-deps --workspace

step "manifold3d oracle"
if ! command -v python3 >/dev/null; then
    echo "skipping the manifold3d oracle: python3 not found"
elif ! bash benches/setup.sh; then
    echo "skipping the manifold3d oracle: benches/setup.sh could not install benches/requirements.txt"
else
    bash benches/oracle_test.sh
fi

step "fuzzing (bounded: FUZZ_SECONDS per target)"
FUZZ_SECONDS="${FUZZ_SECONDS:-15}" bash scripts/fuzz.sh

df -h . | tail -n 1 | awk '{print "disk free at the end: " $4 " of " $2}'
