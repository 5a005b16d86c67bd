#!/usr/bin/env bash
# Browser test of `semboost serve` (issue #20): headless Chromium loads the page from a server
# started here on 127.0.0.1, submits a prompt through the page (?autostart=1), waits for the
# result, checks that the 3D view drew a non-blank picture that changes between two frames, and
# that the page's download links return files that parse. Server and browser are stopped by pid.
#
# Usage: scripts/browser-test.sh [PATH/TO/semboost] [--readme-shot docs/serve.png]
# Needs chromium, curl and python3 (installed with apt-get when missing).
set -euo pipefail
cd "$(dirname "$0")/.."

bin="${CARGO_TARGET_DIR:-target}/debug/semboost"
shot=""
while [ $# -gt 0 ]; do
  case "$1" in
    --readme-shot) shot="$2"; shift 2 ;;
    *) bin="$1"; shift ;;
  esac
done
if [ ! -x "$bin" ]; then
  echo "browser-test: $bin is not built (run cargo test --workspace first, or pass the binary)" >&2
  exit 1
fi

missing=""
command -v chromium >/dev/null 2>&1 || missing="$missing chromium"
command -v curl >/dev/null 2>&1 || missing="$missing curl"
command -v python3 >/dev/null 2>&1 || missing="$missing python3"
if [ -n "$missing" ]; then
  echo "browser-test: installing$missing"
  sudo=""
  if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -q
  # shellcheck disable=SC2086
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $missing
fi

work="$(mktemp -d)"
server=""
browser=""
cleanup() {
  if [ -n "$browser" ]; then kill "$browser" 2>/dev/null || true; fi
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

# --port 0: the server picks a free port and prints its URL.
"$bin" serve --host 127.0.0.1 --port 0 >"$work/server.out" 2>"$work/server.err" &
server=$!
url=""
for _ in $(seq 1 600); do
  url="$(grep -o 'http://127\.0\.0\.1:[0-9]*/' "$work/server.out" | head -n 1 || true)"
  if [ -n "$url" ]; then break; fi
  if ! kill -0 "$server" 2>/dev/null; then
    echo "browser-test: the server exited:" >&2; cat "$work/server.err" >&2; exit 1
  fi
  sleep 0.1
done
if [ -z "$url" ]; then echo "browser-test: the server printed no URL" >&2; exit 1; fi
echo "browser-test: server $server at $url"

# Runs headless chromium in the background (its pid in $browser) and waits, at most 90 s.
chrome() {
  chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run \
    --user-data-dir="$work/profile" --virtual-time-budget=30000 "$@" 2>>"$work/chromium.err" &
  browser=$!
  # The watchdog kills its own sleep when stopped, and keeps no copy of our stdout open.
  ( exec >/dev/null 2>&1; sleep 90 & nap=$!; trap 'kill $nap; exit 0' TERM; wait $nap; kill "$browser" ) &
  local watchdog=$!
  local rc=0
  wait "$browser" || rc=$?
  kill "$watchdog" 2>/dev/null || true
  browser=""
  return "$rc"
}

query="prompt=a+person+walks+forward&seconds=4&steps=10&seed=1&autostart=1"
# 1. The page submits the prompt, follows the job and lists the downloads (paused at frame 0:
# a playing view would draw every frame of the virtual time budget).
chrome --dump-dom "$url?$query&frame=0" >"$work/dom.html"
if ! grep -q 'data-state="done"' "$work/dom.html"; then
  echo "browser-test: the page did not finish; its DOM:" >&2; head -c 3000 "$work/dom.html" >&2; exit 1
fi
# 2. Two frames of the 3D view alone (embed=1), same seed, so only the frame differs.
chrome --window-size=480,360 --screenshot="$work/a.png" "$url?$query&embed=1&frame=5"
chrome --window-size=480,360 --screenshot="$work/b.png" "$url?$query&embed=1&frame=70"
python3 scripts/png_check.py "$work/a.png" "$work/b.png"

# 3. The download links the page offered.
link() {
  grep -o "href=\"[^\"]*\" class=\"download\" data-format=\"$1\"" "$work/dom.html" | head -n 1 | cut -d'"' -f2
}
for format in npy bvh gif; do
  href="$(link "$format")"
  if [ -z "$href" ]; then echo "browser-test: no $format link on the page" >&2; exit 1; fi
  curl -sf "${url%/}$href" -o "$work/file.$format"
done
head -c 6 "$work/file.npy" | od -An -c | grep -q '223   N   U   M   P   Y' \
  || { echo "browser-test: joints.npy lacks the \\x93NUMPY magic" >&2; exit 1; }
head -n 1 "$work/file.bvh" | grep -q '^HIERARCHY' \
  || { echo "browser-test: motion.bvh does not start with HIERARCHY" >&2; exit 1; }
head -c 6 "$work/file.gif" | grep -q 'GIF89a' \
  || { echo "browser-test: motion.gif is not a GIF" >&2; exit 1; }
echo "browser-test: downloads parse (npy $(stat -c %s "$work/file.npy") B, bvh $(stat -c %s "$work/file.bvh") B, gif $(stat -c %s "$work/file.gif") B)"

# 4. Waypoints from the path editor (issue #40): the page sends them as the request's
# trajectory and the job finishes.
chrome --dump-dom "$url?prompt=a+person+walks&seconds=3&steps=6&waypoints=0,0;1,0.5;1.5,1.5&autostart=1&frame=0" >"$work/path.html"
if ! grep -q 'data-state="done"' "$work/path.html" || grep -q 'class="status error"' "$work/path.html"; then
  echo "browser-test: the page with waypoints did not finish; its DOM:" >&2; head -c 3000 "$work/path.html" >&2; exit 1
fi
echo "browser-test: waypoints followed"

# Optional: the README's picture of the whole page.
if [ -n "$shot" ]; then
  chrome --window-size=1100,760 --screenshot="$work/page.png" \
    "$url?prompt=a+person+walks+forward+and+waves&seconds=5&samples=2&seed=2&autostart=1&frame=40"
  cp "$work/page.png" "$shot"
  echo "browser-test: wrote $shot"
fi
echo "browser-test: ok"
