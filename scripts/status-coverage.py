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
import re

COMPASS = ["north", "north east", "east", "south east", "south", "south west", "west", "north west"]
MARK = " During the process, "


def statuses(line):
    """(travel, head, forearm) text of an enhanced caption line, or None for an original one."""
    caption = line.split("#", 1)[0]
    if MARK not in caption:
        return None
    enhanced = caption.split(MARK, 1)[1].rstrip(".")
    head_at = enhanced.find("the person look")
    if head_at < 0:
        head_at = enhanced.find("the person keeps looking")
    arm_at = enhanced.find("left forearm")
    arm_at = enhanced.rfind(",", 0, arm_at) if arm_at >= 0 else -1
    travel = enhanced[:head_at].strip(" ,") if head_at >= 0 else enhanced
    head = enhanced[head_at:arm_at].strip(" ,") if head_at >= 0 and arm_at > head_at else ""
    arm = enhanced[arm_at:].strip(" ,") if arm_at >= 0 else ""
    return travel, head, arm


def legs(travel):
    """Compass directions of the travel legs, in order, and whether the clip ends in place."""
    parts = re.split(r", (?:then|finally) ", travel)
    found = []
    for part in parts:
        match = re.search(r"(?:moves to )?the (north east|north west|south east|south west|north|south|east|west)$", part)
        if match:
            found.append(match.group(1))
    return found, "stays in place" in travel


PREFIXES = ["the person keeps looking ", "the person looks ", "his left forearm keeps at ",
            "his left forearm keeps ", "his left forearm moves to "]


def labels(text):
    """The status labels of a head or forearm run, in order ("forward", "left front up", ...):
    the enhancer's `, then` / `, finally` sequence, repeats joined by commas before
    `repeatly`, a held status ending in `all the time` (semboost-enhance caption.rs)."""
    for prefix in PREFIXES:
        if text.startswith(prefix):
            text = text[len(prefix):]
            break
    text = text.removesuffix(" all the time")
    found = []
    for item in text.split(", "):
        item = item.removeprefix("then ").removeprefix("finally ").removesuffix(" repeatly")
        if item:
            found.append(item)
    return found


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
