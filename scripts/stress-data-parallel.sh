#!/usr/bin/env bash
# The data-parallel suites on a loaded machine (issue #39): runs
# semboost-collective/tests/ranks.rs and semboost-cli/tests/data_parallel_cli.rs N times in a
# row (default 20) while one busy loop per core competes for the CPU, and fails on the first
# failing run. Usage: scripts/stress-data-parallel.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-20}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semboost-target}"
cargo test --workspace --test ranks --test data_parallel_cli --no-run -q
load=()
for _ in $(seq "$(nproc)"); do
  (while :; do :; done) &
  load+=("$!")
done
trap 'kill "${load[@]}" 2>/dev/null || true' EXIT
for i in $(seq "$runs"); do
  start=$SECONDS
  if ! cargo test -q --workspace --test ranks --test data_parallel_cli >"/tmp/stress-dp-$i.log" 2>&1; then
    echo "run $i of $runs failed (log: /tmp/stress-dp-$i.log)" >&2
    exit 1
  fi
  echo "run $i of $runs passed in $((SECONDS - start)) s"
done
