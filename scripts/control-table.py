#!/usr/bin/env python3
"""The control table of issue #37: for held-out enhanced prompts (configs/eval/control_prompts.txt,
written for this table, not training captions), the share of generated samples that follow each
status the prompt names. Semantic Enhancement reads the statuses back from each generated motion
(`semboost enhance --joints … --json`, the world-frame joints `generate` writes), and each
status of the prompt is matched in order against the motion's:

- travel: every leg of the path, followed when the motion's legs contain it in order within 45°
  (the same or a neighbouring compass word); a prompt that stays in place is followed when the
  motion names no leg;
- head and left forearm: every status of the prompt's sequence, followed when the motion's
  sequence contains it in order (the same label).

The statuses are read with the joint rotations when the model's features carry them (269),
as the training captions were; a 263 model's head is estimated from positions.

    python3 scripts/control-table.py --bin semboost --checkpoint DIR [--samples 3] [--seconds 6]
        [--prompts configs/eval/control_prompts.txt] [--train-captions DATASET] [--json OUT]

`--train-captions` refuses prompts equal to a caption of that dataset (the held-out rule).
Prints one Markdown row per status kind; --json writes every sample's result.
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from enhanced_caption import compass_gap, labels, legs, statuses  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent


def in_order(wanted, got, same):
    """How many of `wanted` are found in `got` in order (greedy), with `same(a, b)` as equality."""
    found, k = 0, 0
    for w in wanted:
        while k < len(got) and not same(w, got[k]):
            k += 1
        if k < len(got):
            found += 1
            k += 1
    return found


def motion_statuses(binary, joints, rotations=None):
    """(legs, head labels, forearm labels) semboost enhance reads from a joints file (and its
    joint rotations, which make the head exact, as they do when a dataset is enhanced)."""
    command = [binary, "enhance", "--joints", str(joints), "--text", "x", "--json"]
    if rotations:
        command += ["--rotations", str(rotations)]
    out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    parts = {p["part"]: p["sequence"] for p in json.loads(out)["description"]["parts"]}
    travel = [s for s in parts.get("trajectory", []) if s != "stays in place"]
    return travel, parts.get("head", []), parts.get("left_forearm", [])


def joints_of_features(binary, features):
    """Joints (and, for 269 features, the joint rotations) recovered from a features file, as
    `semboost joints` recovers them: (joints path, rotations path or None)."""
    joints = features.with_name(features.stem + "_joints.npy")
    rotations = features.with_name(features.stem + "_rotations.npy")
    done = subprocess.run([binary, "joints", "--features", str(features), "--out", str(joints),
                           "--rotations-out", str(rotations)], capture_output=True, text=True)
    if done.returncode != 0:  # 263 features carry no rotations
        subprocess.run([binary, "joints", "--features", str(features), "--out", str(joints)],
                       check=True, capture_output=True)
        return joints, None
    return joints, rotations


def real_ceiling(args):
    """The measure on real motions: each clip's first enhanced caption against its own joints
    and rotations (what a perfect model would score)."""
    root = pathlib.Path(args.real)
    rows = {}
    clips = sorted((root / "texts").glob("*.txt"))[: args.clips]
    for path in clips:
        enhanced = [l for l in path.read_text().splitlines() if statuses(l)]
        if not enhanced:
            continue
        rotations = root / "new_joint_rots" / f"{path.stem}.npy"
        motion = motion_statuses(args.bin, root / "new_joints" / f"{path.stem}.npy",
                                 rotations if rotations.is_file() else None)
        add(rows, score(enhanced[0].split("#", 1)[0], motion))
    print_rows(f"real motions of {root}, {len(clips)} clips", rows)


def add(rows, result):
    """Adds one sample's {kind: (followed, named)} to the totals."""
    for kind, (followed, named) in result.items():
        f, n = rows.get(kind, (0, 0))
        rows[kind] = (f + followed, n + named)


def print_rows(title, rows):
    print(f"| status ({title}) | followed |")
    print("|---|---|")
    for kind, (followed, named) in rows.items():
        print(f"| {kind} | {followed}/{named} ({100 * followed / max(named, 1):.0f} %) |")


def score(prompt, motion):
    """{kind: (followed, named)} of one sample."""
    travel, head, arm = statuses(prompt)
    want_legs, _ = legs(travel)
    got_legs, got_head, got_arm = motion
    result = {}
    if want_legs:
        result["travel legs"] = (in_order(want_legs, got_legs, lambda a, b: compass_gap(a, b) <= 1),
                                 len(want_legs))
    else:
        result["staying in place"] = (int(not got_legs), 1)
    want_head, want_arm = labels(head), labels(arm)
    result["head"] = (in_order(want_head, got_head, str.__eq__), len(want_head))
    result["left forearm"] = (in_order(want_arm, got_arm, str.__eq__), len(want_arm))
    return result


def training_captions(dataset):
    texts = set()
    for path in (pathlib.Path(dataset) / "texts").glob("*.txt"):
        for line in path.read_text().splitlines():
            texts.add(line.split("#", 1)[0].strip().lower())
    return texts


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", default="semboost")
    parser.add_argument("--checkpoint")
    parser.add_argument("--prompts", default=str(ROOT / "configs/eval/control_prompts.txt"))
    parser.add_argument("--samples", type=int, default=3)
    parser.add_argument("--seconds", type=float)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--train-captions", action="append", default=[])
    parser.add_argument("--json", type=pathlib.Path)
    parser.add_argument("--real", metavar="DATASET",
                        help="score a dataset's own motions against their enhanced captions "
                             "(the ceiling of the measure) instead of generating")
    parser.add_argument("--clips", type=int, default=60, help="clips of --real")
    args = parser.parse_args()
    if args.real:
        return real_ceiling(args)
    prompts = [l.strip() for l in pathlib.Path(args.prompts).read_text().splitlines() if l.strip()]
    for dataset in args.train_captions:
        seen = training_captions(dataset)
        clash = [p for p in prompts if p.lower() in seen]
        if clash:
            sys.exit(f"error: {len(clash)} prompt(s) are training captions of {dataset}: {clash[0]!r}")
    with tempfile.TemporaryDirectory() as tmp:
        command = [args.bin, "generate", "--prompts", args.prompts, "--num-samples",
                   str(args.samples), "--seed", str(args.seed), "--out", f"{tmp}/m.npy"]
        if args.checkpoint:
            command += ["--checkpoint", args.checkpoint]
        if args.seconds:
            command += ["--seconds", str(args.seconds)]
        command += ["--features"]
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        total = len(prompts) * args.samples
        files = [pathlib.Path(tmp) / ("m.npy" if total == 1 else f"m_{k}.npy") for k in range(total)]
        rows, samples = {}, []
        for k, path in enumerate(files):
            prompt = prompts[k // args.samples]
            motion = motion_statuses(args.bin, *joints_of_features(args.bin, path))
            result = score(prompt, motion)
            samples.append({"prompt": prompt, "sample": k % args.samples, "motion": motion,
                            "result": result})
            add(rows, result)
    print_rows(f"{args.checkpoint or 'shipped model'}, {args.samples} samples a prompt", rows)
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "samples": samples}, indent=1) + "\n")


if __name__ == "__main__":
    main()
