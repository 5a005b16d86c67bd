#!/usr/bin/env bash
# Load benchmark of `semboost serve` (issue #20; a benchmark, not a test): N concurrent clients
# (default 20) each ask the shipped model for one 6 s motion (default 50 steps), long-poll the
# job and download its joints .npy. Prints p50/p95/max latency, throughput, failures and the
# server's peak RSS (VmHWM). Server stopped by pid. Results: docs/performance.md, "`semboost serve` under load".
#
# The client is bash + curl so that it is light next to the server it measures.
# Usage: scripts/serve-load.sh [PATH/TO/semboost] [CLIENTS] [STEPS] [ROUNDS]
# Several rounds against one server show whether its memory stays bounded (64 finished jobs are
# kept, older ones forgotten).
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-${CARGO_TARGET_DIR:-target}/debug/semboost}"
clients="${2:-20}"
steps="${3:-50}"
rounds="${4:-1}"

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

# One client: submit, long-poll until finished, download the joints; prints its latency (ms)
# or FAIL with the reason. JSON is read with bash's own regexes: a python3 per poll would cost
# the 2-core box more CPU than the server's answers do.
client() {
  local k="$1" start answer id state
  start="$(date +%s%N)"
  answer="$(curl -s -w '\n%{http_code}' -X POST "$url/api/generate" \
    -d "{\"text\": \"a person walks forward and waves, client $k\", \"seconds\": 6, \"steps\": $steps, \"seed\": $k}")"
  [[ "$answer" =~ \"id\":([0-9]+) && "${answer##*$'\n'}" == 202 ]] || { echo "FAIL submit $answer"; return; }
  id="${BASH_REMATCH[1]}"
  while :; do
    answer="$(curl -sf "$url/api/jobs/$id?wait=30&until=done")" || { echo "FAIL poll"; return; }
    [[ "$answer" =~ \"state\":\"([a-z]+)\" ]] && state="${BASH_REMATCH[1]}"
    [ "$state" = done ] && break
    [ "$state" = failed ] && { echo "FAIL job $answer"; return; }
  done
  curl -sf "$url/api/jobs/$id/0/joints.npy" -o "$work/$k.npy" || { echo "FAIL download"; return; }
  head -c 6 "$work/$k.npy" | grep -q NUMPY || { echo "FAIL npy"; return; }
  echo "$(( ($(date +%s%N) - start) / 1000000 ))"
}

# One burst of $clients concurrent clients; prints its summary and fails on any failed client.
burst() {
  local t0 t1 hwm rss pids=()
  t0="$(date +%s%N)"
  for k in $(seq 1 "$clients"); do
    client "$k" >"$work/client.$k" &
    pids+=($!)
  done
  # Only the clients: a bare `wait` would wait for the server too.
  wait "${pids[@]}"
  t1="$(date +%s%N)"
  # VmHWM: the server's peak resident memory so far; VmRSS: now.
  hwm="$(awk '/VmHWM/ {print $2}' "/proc/$server/status")"
  rss="$(awk '/VmRSS/ {print $2}' "/proc/$server/status")"
  cat "$work"/client.* >"$work/all"
  python3 - "$work/all" "$t0" "$t1" "$clients" "$rss" "$hwm" <<'PY'
import sys
lines = open(sys.argv[1]).read().split("\n")
lat = sorted(int(l) / 1000 for l in lines if l and not l.startswith("FAIL"))
fails = [l for l in lines if l.startswith("FAIL")]
wall, n = (int(sys.argv[3]) - int(sys.argv[2])) / 1e9, int(sys.argv[4])
p = lambda q: lat[min(len(lat) - 1, round(q * (len(lat) - 1)))] if lat else float("nan")
print(f"clients {n}, answered {len(lat)}, failed {len(fails)}; "
      f"latency s: p50 {p(0.5):.2f}, p95 {p(0.95):.2f}, min {lat[0] if lat else 0:.2f}, max {lat[-1] if lat else 0:.2f}; "
      f"wall {wall:.2f} s, {len(lat) / wall:.3f} motions/s ({wall / max(1, len(lat)):.2f} s per motion); "
      f"server RSS now {int(sys.argv[5]) / 1024:.0f} MB, peak {int(sys.argv[6]) / 1024:.0f} MB")
for f in fails[:5]: print(f)
sys.exit(1 if fails else 0)
PY
}

echo "serve-load: $clients clients x $rounds round(s), $steps steps, 6 s motions; server RSS after loading $((rss_idle / 1024)) MB"
for r in $(seq 1 "$rounds"); do
  printf 'round %s: ' "$r"
  burst
done
