#!/usr/bin/env bash
# Load benchmark of `semboost serve` (issue #20; a benchmark, not a test): N concurrent clients
# (default 20) each ask the shipped model for one 6 s motion (default 50 steps), long-poll the
# job and download its joints .npy. Prints p50/p95/max latency, throughput, failures and the
# server's peak RSS (VmHWM). Server stopped by pid. Results: docs/performance.md, Session 7.
#
# Usage: scripts/serve-load.sh [PATH/TO/semboost] [CLIENTS] [STEPS]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-${CARGO_TARGET_DIR:-target}/debug/semboost}"
clients="${2:-20}"
steps="${3:-50}"

work="$(mktemp -d)"
server=""
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

"$bin" serve --port 0 >"$work/server.out" 2>"$work/server.err" &
server=$!
url=""
for _ in $(seq 1 600); do
  url="$(grep -o 'http://127\.0\.0\.1:[0-9]*' "$work/server.out" | head -n 1 || true)"
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || { echo "serve-load: no URL" >&2; cat "$work/server.err" >&2; exit 1; }
rss_idle="$(awk '/VmRSS/ {print $2}' "/proc/$server/status")"

# One client: submit, long-poll until finished, download the joints; prints its latency (s)
# or FAIL with the reason.
client() {
  local k="$1" start id status state version=0
  start="$(date +%s.%N)"
  status="$(curl -s -w '\n%{http_code}' -X POST "$url/api/generate" \
    -d "{\"text\": \"a person walks forward and waves, client $k\", \"seconds\": 6, \"steps\": $steps, \"seed\": $k}")"
  if [ "$(tail -n 1 <<<"$status")" != 202 ]; then echo "FAIL submit $(head -n 1 <<<"$status")"; return; fi
  id="$(head -n 1 <<<"$status" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
  while :; do
    status="$(curl -sf "$url/api/jobs/$id?wait=30&since=$version")" || { echo "FAIL poll"; return; }
    read -r state version < <(python3 -c 'import json,sys; j=json.load(sys.stdin); print(j["state"], j["version"])' <<<"$status")
    [ "$state" = done ] && break
    [ "$state" = failed ] && { echo "FAIL job $status"; return; }
  done
  curl -sf "$url/api/jobs/$id/0/joints.npy" -o "$work/$k.npy" || { echo "FAIL download"; return; }
  head -c 6 "$work/$k.npy" | grep -q NUMPY || { echo "FAIL npy"; return; }
  python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.3f}')" "$start" "$(date +%s.%N)"
}

t0="$(date +%s.%N)"
for k in $(seq 1 "$clients"); do client "$k" >"$work/client.$k" & done
# VmHWM, read once every client is done, is the peak resident memory over the whole run.
wait
t1="$(date +%s.%N)"
hwm="$(awk '/VmHWM/ {print $2}' "/proc/$server/status")"
cat "$work"/client.* >"$work/all"
python3 - "$work/all" "$t0" "$t1" "$clients" "$rss_idle" "$hwm" <<'PY'
import statistics, sys
lines = open(sys.argv[1]).read().split("\n")
lat = sorted(float(l) for l in lines if l and not l.startswith("FAIL"))
fails = [l for l in lines if l.startswith("FAIL")]
wall, n = float(sys.argv[3]) - float(sys.argv[2]), int(sys.argv[4])
p = lambda q: lat[min(len(lat) - 1, round(q * (len(lat) - 1)))] if lat else float("nan")
print(f"clients {n}, answered {len(lat)}, failed {len(fails)}")
print(f"latency s: p50 {p(0.5):.2f}, p95 {p(0.95):.2f}, min {lat[0] if lat else 0:.2f}, max {lat[-1] if lat else 0:.2f}")
print(f"wall {wall:.2f} s, throughput {len(lat) / wall:.3f} motions/s ({wall / max(1, len(lat)):.2f} s per motion)")
print(f"server RSS: {int(sys.argv[5]) / 1024:.0f} MB idle after loading, peak {int(sys.argv[6]) / 1024:.0f} MB")
for f in fails[:5]: print(f)
sys.exit(1 if fails else 0)
PY
