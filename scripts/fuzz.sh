#!/usr/bin/env bash
# Fuzzing of every reader of untrusted input with cargo-fuzz / libFuzzer (issue #18); the
# targets, settings and the numbers of the last long runs are in docs/fuzzing.md.
#
#   scripts/fuzz.sh build             build every target (the first build compiles burn: 10+ min)
#   scripts/fuzz.sh smoke [SECONDS]   each target for SECONDS (default 5), one after another
#   scripts/fuzz.sh all SECONDS       each target for SECONDS, one after another (the long runs)
#   scripts/fuzz.sh TARGET SECONDS    one target
#   scripts/fuzz.sh repro TARGET FILE run one input (a crash artifact) through TARGET
#   scripts/fuzz.sh list              the targets
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). Builds go to
# $CARGO_TARGET_DIR (default /work/target-fuzz, outside the main workspace's target dir), the
# corpus to fuzz/corpus/TARGET (seeded from fuzz/seeds/ and the test files on first use), crash
# inputs to fuzz/artifacts/TARGET/ and logs to runs/fuzz/; FUZZ_NO_BUILD=1 skips the build.
# One fuzzing process at a time, under `nice`, so the machine stays usable. Exit status: 0 when
# no target found anything.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FUZZ="$ROOT/fuzz"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/work/target-fuzz}"
BIN="$CARGO_TARGET_DIR/x86_64-unknown-linux-gnu/release"
LOGS="$ROOT/runs/fuzz"
# -O: optimised like a release build; -a: debug assertions and overflow checks on, so an
# arithmetic overflow is a finding too; -s none: no AddressSanitizer (safe Rust: panics, aborts,
# OOM and timeouts are what we look for, and ASan slows burn's build and every run several-fold).
BUILD_FLAGS=(-O -a -s none --features model)
TARGETS=(npy bvh name_map output_dir caption config_toml safetensors pytorch tokenizer_text tokenizer_json)

# Largest input per target: above the largest seed, small enough that a run is not dominated
# by a few huge inputs.
max_len() {
    case "$1" in
        bvh | pytorch) echo 131072 ;;
        npy | safetensors | tokenizer_json) echo 65536 ;;
        *) echo 16384 ;;
    esac
}

# Test files that seed each target besides fuzz/seeds/TARGET (small ones only; see max_len).
seed_files() {
    local t="$1"
    case "$t" in
        npy) find "$ROOT/testdata" "$ROOT/models" -name '*.npy' -size -64k ;;
        bvh) find "$ROOT/testdata" -name '*.bvh' -size -128k ;;
        config_toml) find "$ROOT/configs" "$ROOT/models" -name '*.toml' ;;
        safetensors) find "$ROOT/testdata" -name '*.safetensors' -size -64k ;;
        pytorch) find "$ROOT/testdata" \( -name '*.pt' -o -name '*.pth' \) -size -128k ;;
        tokenizer_json) find "$ROOT/models" -name 'tokenizer.json' ;;
        tokenizer_text | caption) find "$ROOT/testdata" -name 'captions.json' ;;
    esac
}

corpus() {
    local t="$1" dir="$FUZZ/corpus/$1"
    if [ ! -d "$dir" ] || [ -z "$(ls -A "$dir")" ]; then
        mkdir -p "$dir"
        [ -d "$FUZZ/seeds/$t" ] && cp "$FUZZ/seeds/$t"/* "$dir"/
        seed_files "$t" | while read -r f; do cp "$f" "$dir/$(basename "$f")"; done
    fi
    echo "$dir"
}

build() {
    [ -n "${FUZZ_NO_BUILD:-}" ] && return 0
    (cd "$FUZZ" && nice -n 10 cargo +nightly fuzz build "${BUILD_FLAGS[@]}")
}

# run TARGET SECONDS: one libFuzzer run; a finding leaves its input in fuzz/artifacts/TARGET/.
run() {
    local t="$1" secs="$2" dir log
    dir="$(corpus "$t")"
    mkdir -p "$LOGS" "$FUZZ/artifacts/$t"
    log="$LOGS/$t-$(date +%Y%m%d-%H%M%S).log"
    echo "fuzz $t for ${secs}s (log $log)"
    # -rss_limit_mb / -malloc_limit_mb: a huge allocation is a finding; -timeout: an input taking
    # over 10 s is one too.
    if nice -n 10 "$BIN/$t" "$dir" -max_total_time="$secs" \
        -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 -max_len="$(max_len "$t")" \
        -print_final_stats=1 -artifact_prefix="$FUZZ/artifacts/$t/" \
        >"$log" 2>&1; then
        grep -E '^(Done|stat::number_of_executed_units|stat::peak_rss_mb)' "$log" | tr '\n' ' '
        grep -E '#[0-9]+[[:space:]]+DONE' "$log" | tail -1
        return 0
    fi
    echo "FINDING in $t:"
    grep -E 'panicked|ERROR: libFuzzer|SUMMARY|Test unit written|stack overflow|out-of-memory' "$log" | head -8
    return 1
}

run_each() {
    local secs="$1" failed=0
    for t in "${TARGETS[@]}"; do run "$t" "$secs" || failed=1; done
    return "$failed"
}

case "${1:-}" in
    build) build ;;
    list) printf '%s\n' "${TARGETS[@]}" ;;
    smoke) build && run_each "${2:-5}" ;;
    all) build && run_each "${2:?usage: scripts/fuzz.sh all SECONDS}" ;;
    repro)
        t="${2:?usage: scripts/fuzz.sh repro TARGET FILE}"
        build && RUST_BACKTRACE=1 "$BIN/$t" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 "${3:?}"
        ;;
    "" | -h | --help) sed -n '2,17p' "$0" ;;
    *)
        t="$1"
        if ! printf '%s\n' "${TARGETS[@]}" | grep -qx "$t"; then
            echo "unknown target $t; targets: ${TARGETS[*]}" >&2
            exit 2
        fi
        build && run "$t" "${2:?usage: scripts/fuzz.sh TARGET SECONDS}"
        ;;
esac
