#!/usr/bin/env bash
# Exported BVHs through Debian's Blender, headless (issue #17): a check to run and quote, not part
# of `cargo test`. Needs `apt-get install -y blender` (Debian 12: Blender 3.4) and python3 + numpy.
#
#   scripts/check-blender.sh [WORK_DIR]           export and import checks (default runs/check-blender)
#   scripts/check-blender.sh --make-fixture       rewrite testdata/bvh/blender_root_offset.bvh
#
# Export: each case's joints (scripts/bvh_cases.py, testdata/bvh/generated_walk.npy) →
# `semboost bvh export --joints` → Blender's `bpy.ops.import_anim.bvh` (default axes, scale 1) →
# bone heads read back from the armature (scripts/blender_bvh.py) → largest joint error.
# Import: the fixture written by Blender's own exporter (non-zero root OFFSET) → `semboost bvh
# import` vs Blender's reading of the same file, and vs the joints it was made from.
# Set SEMBOOST=path/to/semboost to skip the build.
set -euo pipefail
cd "$(dirname "$0")/.."

command -v blender >/dev/null || { echo "needs Blender: apt-get install -y blender" >&2; exit 2; }
if [ -z "${SEMBOOST:-}" ]; then
    cargo build -q -p semboost-cli
    SEMBOOST="${CARGO_TARGET_DIR:-target}/debug/semboost"
fi

FIXTURE=testdata/bvh/blender_root_offset.bvh
FIXTURE_SOURCE=testdata/bvh/blender_root_offset_source.npy
# Root OFFSET (cm) written into the file Blender re-exports; channels stay world positions.
ROOT_OFFSET="0 93 0"

blender_run() { # MODE IN OUT
    blender -b --factory-startup --python-exit-code 1 --python scripts/blender_bvh.py -- "$1" "$2" "$3" >"$3.log" 2>&1 \
        || { cat "$3.log" >&2; exit 1; }
}

if [ "${1:-}" = "--make-fixture" ]; then
    WORK=$(mktemp -d)
    python3 scripts/bvh_cases.py "$WORK"
    "$SEMBOOST" bvh export --joints "$WORK/turn_180.npy" --out "$WORK/turn_180.bvh" >/dev/null
    # Our files have root OFFSET 0 0 0; give it a rest height (the position channels are world).
    awk -v off="$ROOT_OFFSET" '!done && /OFFSET/ { sub(/OFFSET.*/, "OFFSET " off); done = 1 } 1' \
        "$WORK/turn_180.bvh" >"$WORK/turn_180_offset.bvh"
    mkdir -p testdata/bvh
    blender_run export "$WORK/turn_180_offset.bvh" "$FIXTURE"
    rm -f "$FIXTURE.log"
    cp "$WORK/turn_180.npy" "$FIXTURE_SOURCE"
    echo "wrote $FIXTURE ($(blender -b --version 2>/dev/null | head -1), bpy.ops.export_anim.bvh defaults)"
    echo "root: $(grep -m1 OFFSET "$FIXTURE")"
    rm -rf "$WORK"
    exit 0
fi

WORK=${1:-runs/check-blender}
CASES="$WORK/cases"
rm -rf "$CASES"
mkdir -p "$CASES"
python3 scripts/bvh_cases.py "$CASES"
cp testdata/bvh/generated_walk.npy "$CASES/generated_walk.npy"
echo "$(blender -b --version 2>/dev/null | head -1), import_anim.bvh defaults (axis_forward -Z, axis_up Y, scale 1)"
echo "export: semboost bvh export --joints CASE.npy → Blender → bone heads vs CASE.npy"
for girdles in rigid per-bone; do
    echo "--girdles $girdles"
    for npy in "$CASES"/golden_*.npy "$CASES"/turn_180.npy "$CASES"/random_smooth.npy "$CASES"/generated_walk.npy; do
        name=$(basename "$npy" .npy)
        bvh="$WORK/$name.$girdles.bvh"
        "$SEMBOOST" bvh export --joints "$npy" --girdles "$girdles" --out "$bvh" >/dev/null
        # semboost's own reader of the same file, for comparison.
        "$SEMBOOST" bvh import "$bvh" --out "$WORK/$name.$girdles.semboost.npy" >/dev/null
        blender_run read "$bvh" "$WORK/$name.$girdles.blender.json"
        python3 scripts/bvh_compare.py "$name" "$WORK/$name.$girdles.blender.json" "$npy"
        python3 scripts/bvh_compare.py "  Blender vs semboost reader" \
            "$WORK/$name.$girdles.blender.json" "$WORK/$name.$girdles.semboost.npy"
    done
done
echo "import: $FIXTURE (Blender's exporter, root $(grep -m1 OFFSET "$FIXTURE" | xargs))"
"$SEMBOOST" bvh import "$FIXTURE" --out "$WORK/fixture.semboost.npy" >/dev/null
blender_run read "$FIXTURE" "$WORK/fixture.blender.json"
python3 scripts/bvh_compare.py "semboost import vs Blender" "$WORK/fixture.blender.json" "$WORK/fixture.semboost.npy"
python3 scripts/bvh_compare.py "Blender vs source joints" "$WORK/fixture.blender.json" "$FIXTURE_SOURCE"
