#!/usr/bin/env bash
# Runs every cargo-fuzz target for a bounded time (FUZZ_SECONDS each, default 20).
#   bash scripts/fuzz.sh                 # all targets
#   FUZZ_SECONDS=600 bash scripts/fuzz.sh obj ply   # longer, some targets
# Needs a nightly toolchain (libFuzzer and sanitizers); installs cargo-fuzz into .tools/.
# A crash is saved by libFuzzer under fuzz/artifacts/<target>/; copy it into
# assets/tests/fuzz/<target>/ to make it a regression test (fuzz_regressions.rs).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

CARGO_FUZZ_VERSION=0.13.2
SECONDS_EACH="${FUZZ_SECONDS:-20}"
# A fixed seed, so a run explores the same inputs in the same order (how far it
# gets still depends on the machine's speed); FUZZ_SEED=0 lets libFuzzer pick.
SEED="${FUZZ_SEED:-20261215}"

if ! rustup run nightly rustc --version >/dev/null 2>&1; then
    echo "skipping fuzzing: no nightly toolchain (rustup toolchain install nightly)"
    exit 0
fi
if [ ! -x .tools/bin/cargo-fuzz ]; then
    echo "installing cargo-fuzz $CARGO_FUZZ_VERSION into .tools/"
    cargo install --quiet --locked --root .tools cargo-fuzz --version "$CARGO_FUZZ_VERSION"
fi
export PATH="$PWD/.tools/bin:$PATH"

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(gltf obj ply stl cityjson pattern_json fracture_soup repair_fracture scenario_json classes_json blast_soup)
fi

cd fuzz
cargo +nightly fuzz build -O
for t in "${targets[@]}"; do
    corpus="$(mktemp -d)"
    echo "==> fuzz $t for ${SECONDS_EACH}s"
    log="$corpus.log"
    status=0
    cargo +nightly fuzz run -O "$t" "$corpus" "seeds/$t" -- \
        -max_total_time="$SECONDS_EACH" -seed="$SEED" -max_len=65536 -rss_limit_mb=2048 -print_final_stats=1 \
        >"$log" 2>&1 || status=$?
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb|SUMMARY|panicked|ERROR|Test unit written" "$log" || true
    if [ "$status" -ne 0 ]; then
        tail -n 40 "$log"
    fi
    rm -rf "$corpus" "$log"
    if [ "$status" -ne 0 ]; then
        echo "fuzz target $t failed (exit $status); the input is in fuzz/artifacts/$t/"
        exit 1
    fi
done
