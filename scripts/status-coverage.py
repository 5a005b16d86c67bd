#!/usr/bin/env python3
"""What the enhanced captions of a dataset name (issue #37, "data that carries what enhanced
captions describe"): for every clip, the enhanced part of its first enhanced line ("During the
process, the person moves to the east, then the north, ..., the person looks ..., his left
forearm ...") is split into its three statuses and tabulated:

- travel: legs per clip, the compass direction of each leg position, whether it ends in place;
- head: held ("keeps looking X all the time") or changing, and every direction word;
- left forearm: held or changing, and every direction word.

    python3 scripts/status-coverage.py DATASET_DIR [--sources-only] [--json OUT.json]

DATASET_DIR is the output of `semboost enhance --dataset` (its `texts/*.txt`). Plain Python.
"""
import argparse
import collections
import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from enhanced_caption import COMPASS, labels, legs, statuses  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", type=pathlib.Path)
    parser.add_argument("--sources-only", action="store_true",
                        help="skip the rotated copies (ID_rot90/180/270)")
    parser.add_argument("--json", type=pathlib.Path)
    args = parser.parse_args()
    files = sorted((args.dataset / "texts").glob("*.txt"))
    if args.sources_only:
        files = [f for f in files if "_rot" not in f.stem]
    clips = 0
    leg_counts = collections.Counter()
    first_leg = collections.Counter()
    leg_dirs = collections.Counter()
    ends_in_place = 0
    head_held = head_changing = 0
    head_words = collections.Counter()
    arm_held = arm_changing = 0
    arm_words = collections.Counter()
    for path in files:
        enhanced = [s for s in map(statuses, path.read_text().splitlines()) if s]
        if not enhanced:
            continue
        clips += 1
        travel, head, arm = enhanced[0]
        found, in_place = legs(travel)
        leg_counts[min(len(found), 4)] += 1
        if found:
            first_leg[found[0]] += 1
        leg_dirs.update(found)
        ends_in_place += in_place
        if "all the time" in head:
            head_held += 1
        elif head:
            head_changing += 1
        head_words.update(set(labels(head)))
        if "all the time" in arm:
            arm_held += 1
        elif arm:
            arm_changing += 1
        arm_words.update(set(labels(arm)))
    report = {
        "dataset": str(args.dataset),
        "clips": clips,
        "travel_legs_per_clip": {("4+" if k == 4 else str(k)): v for k, v in sorted(leg_counts.items())},
        "first_leg_direction": {d: first_leg.get(d, 0) for d in COMPASS},
        "any_leg_direction": {d: leg_dirs.get(d, 0) for d in COMPASS},
        "ends_in_place": ends_in_place,
        "head": {"held": head_held, "changing": head_changing,
                 "clips_naming": dict(head_words.most_common())},
        "left_forearm": {"held": arm_held, "changing": arm_changing,
                         "clips_naming": dict(arm_words.most_common())},
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")


if __name__ == "__main__":
    main()
