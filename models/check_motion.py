#!/usr/bin/env python3
"""Per-action yardstick for a semboost model (issue #22): does the motion do what the prompt says?

Usage:
    python3 models/check_motion.py [--checkpoint DIR] [--bin PATH] [--samples 3] [--out DIR]
        [--guidance 2.5] [--real DIR] [--train-captions DIR ...] [--actions a,b] [--json FILE]
        [--strict] [--raw] [--control TARGETS.npy]

Every wording of WORDINGS (below; three per action) is generated in ONE `semboost generate` call
(seed 0, 50 DDIM steps, the given guidance, the model's full window, --samples samples each) and
every sample is measured on its joints as `semboost generate` writes them — after its foot-contact
cleanup (semboost_motion::cleanup), or as the model made them with --raw — (HumanML3D 22-joint skeleton, 20 fps, y up, floor y = 0,
metres). A wording passes when at least two thirds of its samples (2 of 3) pass its action's test.
Markdown goes to stdout (progress to stderr); exit status 0 unless an error, or 1 with --strict
when a wording or a physical check fails. A wording equal to a training caption is an error
(exit 2, like every error).

Quantities ("start" / "end" = mean over the first / last EDGE = 5 frames; pelvis = joint 0):
- fwd:    pelvis displacement start -> end along the initial facing (m, backwards < 0).
- yaw:    net heading change start -> end (degrees, + = to the person's left). The heading is the
          HumanML3D facing rule (forward = up x (hip across + shoulder across)), unwrapped over
          the frames, so a full circle reads 360, not 0.
- path:   horizontal path length of the pelvis (m), on a 5-frame moving average so that
          frame-to-frame jitter does not add up to metres.
- stray:  largest horizontal distance of the pelvis from its start (m).
- y0, y1: pelvis start / end height (m).  drop: y0 - min of the 3-frame moving average (m).
- rise:   pelvis max - median height (m).  air: max over frames of the lowest foot joint (m).
- lfoot, rfoot: max over frames of the higher of the side's ankle / toe heights (m).
- lwr, rwr: max over frames of wrist height - same-side shoulder height (m, >= 0: at or above).
- lwave, rwave: swings of the wrist while it is at or above its shoulder: turning points of its
          offset from the shoulder (5-frame moving average; sideways in the body frame, or
          vertical, whichever has more) that reverse by >= SWING_M = 0.08 m (a zigzag count with
          0.08 m hysteresis). Why these numbers: the procedural waves swing the hand sideways by
          ~0.2 m peak to peak at almost constant height (5-9 turning points per wave clip, 1 for a
          raised arm), while the shipped model's *held* raised arm jitters by several cm from frame
          to frame: with a 3-frame average and 0.03 m it scored 14-20 "swings", more than its
          waves. With 5 frames / 0.08 m its held arms score <= 2, so a wave needs >= 3 (out, back,
          out again).

Tests (TESTS below), with why the thresholds:
- walk_forward   fwd >= 1.0 and |yaw| < 45    (a few steps, not a turn; procedural walks ~2.6 m)
- walk_backward  fwd <= -0.8                  (backward steps are shorter)
- turn_left      yaw >= +60;  turn_right yaw <= -60   (most of a quarter turn, the right way)
- turn_around    |yaw| > 150                  (most of a half turn, either way)
- walk_circle    |yaw| >= 270 and path >= 2.0 (three quarters of a circle, walked, not spun)
- sit_down       y1 <= y0 - 0.25;  stand_up  y0 <= y1 - 0.25  (standing pelvis ~0.85 m,
                 seated ~0.5 m: a quarter metre is unambiguous, a squat's dip is averaged out)
- crouch         drop >= 0.3                  (knees well bent; 3-frame average: no 1-frame spike)
- jump           air >= 0.10 and rise >= 0.12 (both feet off the floor, the body lifted with them)
- kick_left / kick_right: the side's foot >= 0.30 and >= the other foot + 0.15 (a kick, not a
                 step: walking lifts a foot ~0.15 m)
- raise_right_arm / raise_left_arm: the side's wrist >= 0 (shoulder height), the other < -0.05
- raise_both_arms: both wrists >= 0
- wave_right / wave_left: the side's wrist >= 0, >= MIN_SWINGS = 3 swings, the other < 0
- stand_still    stray < 0.3 and |yaw| < 30   (weight shifts allowed, no walking or turning)

Physical checks on every sample (PHYSICAL table):
- skating: mean horizontal speed (m/s) of the foot joints (ankles 7, 8; toes 10, 11) over the
  frames where the joint is in contact. Contact: the joint is within CONTACT_M = 0.05 m of its
  planted height in both frames of the step. The planted height is the joint's 5th-percentile
  height in the clip (toes ~0.0, ankles ~0.065 m above the floor on the procedural skeleton), so
  ankles can be in contact and a body sunk into the floor is still judged (penetration reports
  the sinking). No velocity cap (HumanML3D's contact rule caps the speed at sqrt(0.002) m/frame,
  ~0.9 m/s): a cap would drop exactly the fastest-sliding frames. A sample passes when its
  skating <= 1.2 x the mean over real clips (--real; when not given, REAL_CLIPS = 64 clips made
  with `semboost synth --seed 0 --mix everyday`, the shipped model's training mix; --real-mix).
  Walking skates more than standing (a foot near the floor at lift-off and touch-down moves), so
  the TRAVEL table also holds each travelling action against real clips of the same action:
  single-action clips (no caption has a sequencing word, SEQUENCE_WORDS) whose first caption
  matches the action's TRAVEL_CAPTION pattern. It is reported, not part of --strict.
- penetration: max(0, -lowest foot joint y) (m); fails above 0.03.
- bone drift: for each of the 21 bones of the HumanML3D kinematic chain, (max - min) / mean
  length over the frames; the largest (a rigid skeleton gives 0; reported, no threshold).

The tests were run on real procedural clips (2000-clip `semboost synth`, captions of one action
each): walks, backward walks, quarter and half turns, jumps, kicks, both-arm raises and standing
still pass 93-100 %, one-arm raises 14 of 15, waves 25 of 29 (one idle-arm style of the generator
holds the other hand up by the chest, at shoulder height: "the other wrist stays below" fails); the
full mix's squats only 3 of 9 at crouch's 0.3 m (they dip 0.25-0.42 m); its full-circle *spins*
fail walk_circle (path ~0: spun, not walked), as they should.

Also: with --train-captions DIR (a dataset folder or its texts/; HumanML3D lines
"caption#tokens#start#end" are cut at the first '#'), any wording equal to a training caption
(lower-cased, punctuation stripped, whitespace collapsed) is an error; when --train-captions is
not given but the script makes the real clips itself, their captions are checked (a weak check:
64 clips of the same mix and seed as the model's training set, far fewer than it has). Words of the wordings that
the checkpoint's tokenizer.json does not know (they become [UNK]) are listed as a warning.
Joint indices are HumanML3D's (shared/reference/humanml3d/constants.json).
"""
import argparse
import glob
import json
import math
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

# ============================== YARDSTICK WORDINGS (edit here) ===============================
# Three everyday wordings per action, kept short for a small word-level text encoder. They must
# not be training captions (checked with --train-captions). Keys must match TESTS below.
WORDINGS = {
    "walk_forward": ["a person walks straight forward", "a woman walks forward a few steps",
                     "somebody is heading straight forward"],
    "walk_backward": ["the woman walked backwards a bit", "a man takes a few steps backwards",
                      "someone is moving backwards"],
    "turn_left": ["a person turns left on the spot", "a woman turns towards her left",
                  "the man is turning left on the spot"],
    "turn_right": ["a person turns right on the spot", "a woman turns towards her right",
                   "the man is turning right on the spot"],
    "turn_around": ["someone turns around on the spot", "a woman does a 180",
                    "the guy turns himself around"],
    "walk_circle": ["a person walks around in a big circle", "someone is walking in a circle slowly",
                    "the woman goes round in a circle"],
    "sit_down": ["a man sits down in a chair", "somebody is sitting down on a seat",
                 "the woman sits down on the chair"],
    "stand_up": ["a man stands up from the chair", "somebody gets up from a seat",
                 "the woman stood up from the chair"],
    "crouch": ["a man crouches down low", "somebody gets down into a low crouch",
               "the woman crouched down low"],
    "jump": ["a man jumps high into the air", "somebody hops", "the woman leaps up into the air"],
    "kick_left": ["a person kicks out with the left leg", "somebody kicks with his left foot",
                  "the woman did a kick with her left leg"],
    "kick_right": ["a person kicks out with the right leg", "somebody kicks with his right foot",
                   "the woman did a kick with her right leg"],
    "raise_right_arm": ["a person raises the right arm up", "somebody lifts his right arm up",
                        "the woman is lifting her right hand up"],
    "raise_left_arm": ["a person raises the left arm up", "somebody lifts his left arm up",
                       "the woman is lifting her left hand up"],
    "raise_both_arms": ["a person lifts both arms", "somebody raises both hands over the head",
                        "the woman is putting her arms up"],
    "wave_right": ["a person waves with the right hand", "somebody waves his right hand in the air",
                   "the woman waved hello with her right hand"],
    "wave_left": ["a person waves with the left hand", "somebody waves his left hand in the air",
                  "the woman waved hello with her left hand"],
    "stand_still": ["a person stays in place", "somebody stands still on the spot",
                    "the woman stands there without moving"],
}
# ==============================================================================================

# action -> (quantities shown in the table, pass test on a sample's quantities)
TESTS = {
    "walk_forward": (["fwd", "yaw"], lambda m: m["fwd"] >= 1.0 and abs(m["yaw"]) < 45),
    "walk_backward": (["fwd"], lambda m: m["fwd"] <= -0.8),
    "turn_left": (["yaw"], lambda m: m["yaw"] >= 60),
    "turn_right": (["yaw"], lambda m: m["yaw"] <= -60),
    "turn_around": (["yaw"], lambda m: abs(m["yaw"]) > 150),
    "walk_circle": (["yaw", "path"], lambda m: abs(m["yaw"]) >= 270 and m["path"] >= 2.0),
    "sit_down": (["y0", "y1"], lambda m: m["y1"] <= m["y0"] - 0.25),
    "stand_up": (["y0", "y1"], lambda m: m["y0"] <= m["y1"] - 0.25),
    "crouch": (["drop"], lambda m: m["drop"] >= 0.3),
    "jump": (["air", "rise"], lambda m: m["air"] >= 0.10 and m["rise"] >= 0.12),
    "kick_left": (["lfoot", "rfoot"],
                  lambda m: m["lfoot"] >= 0.30 and m["lfoot"] >= m["rfoot"] + 0.15),
    "kick_right": (["rfoot", "lfoot"],
                   lambda m: m["rfoot"] >= 0.30 and m["rfoot"] >= m["lfoot"] + 0.15),
    "raise_right_arm": (["rwr", "lwr"], lambda m: m["rwr"] >= 0 and m["lwr"] < -0.05),
    "raise_left_arm": (["lwr", "rwr"], lambda m: m["lwr"] >= 0 and m["rwr"] < -0.05),
    "raise_both_arms": (["lwr", "rwr"], lambda m: m["lwr"] >= 0 and m["rwr"] >= 0),
    "wave_right": (["rwr", "rwave", "lwr"],
                   lambda m: m["rwr"] >= 0 and m["rwave"] >= MIN_SWINGS and m["lwr"] < 0),
    "wave_left": (["lwr", "lwave", "rwr"],
                  lambda m: m["lwr"] >= 0 and m["lwave"] >= MIN_SWINGS and m["rwr"] < 0),
    "stand_still": (["stray", "yaw"], lambda m: m["stray"] < 0.3 and abs(m["yaw"]) < 30),
}

ROOT, L_HIP, R_HIP = 0, 1, 2
L_SHOULDER, R_SHOULDER, L_WRIST, R_WRIST = 16, 17, 20, 21
L_FOOT, R_FOOT = [7, 10], [8, 11]  # ankle, toe
FEET = [7, 8, 10, 11]
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
FPS = 20
EDGE = 5  # frames averaged for "start" / "end"
CONTACT_M = 0.05
SKATE_FACTOR = 1.2
PENETRATION_M = 0.03
PATH_SMOOTH = 5  # frames of the moving average under "path"
DROP_SMOOTH = 3  # frames of the moving average under "drop"
SWING_M = 0.08
SWING_SMOOTH = 5  # frames
MIN_SWINGS = 3
REAL_CLIPS = 64
TRAVEL_CAPTION = {
    "walk_forward": r"\b(walk|walks|walked|walking|strides?|strolls?)\b(?!.*\bback)(?!.*\bcircle)",
    "walk_backward": r"\b(walk|walks|walked|walking|steps?|moves?|moved)\b.*\bback",
    "walk_circle": r"\bcircle\b",
}
SEQUENCE_WORDS = r"\b(then|after|afterwards|before|while|and|finally|next)\b"
DEGREE_KEYS = {"yaw"}
COUNT_KEYS = {"lwave", "rwave"}


def die(message):
    """An error: message to stderr, exit status 2."""
    print("error: " + message, file=sys.stderr)
    sys.exit(2)


# ---------------------------------------------------------------- measurements (one sample)

def smooth(x, w):
    """Moving average over w frames along axis 0 ('valid' part; the clip itself if shorter)."""
    if len(x) < w:
        return x
    c = np.cumsum(np.concatenate([np.zeros_like(x[:1]), x]), axis=0)
    return (c[w:] - c[:-w]) / w


def across(joints):
    """Per-frame horizontal right-minus-left body axis (x, z) of the HumanML3D facing rule."""
    a = (joints[:, R_HIP] - joints[:, L_HIP]) + (joints[:, R_SHOULDER] - joints[:, L_SHOULDER])
    return a[:, [0, 2]]


def facing(joints):
    """Per-frame unit forward (x, z): up x across = (a_z, -a_x) for up = +y."""
    a = across(joints)
    f = np.stack([a[:, 1], -a[:, 0]], axis=1)
    return f / np.linalg.norm(f, axis=1, keepdims=True)


def yaw(joints):
    """Unwrapped heading (radians) of the facing vector, atan2(f_x, f_z) like HumanML3D."""
    f = facing(joints)
    return np.unwrap(np.arctan2(f[:, 0], f[:, 1]))


def zigzag(x, amp):
    """Number of turning points of x that reverse by at least amp (hysteresis count)."""
    turns, lo, hi, trend = 0, x[0], x[0], 0
    for v in x[1:]:
        lo, hi = min(lo, v), max(hi, v)
        if trend >= 0 and v <= hi - amp:
            turns, trend, lo = turns + (trend > 0), -1, v
        elif trend <= 0 and v >= lo + amp:
            turns, trend, hi = turns + (trend < 0), 1, v
    return turns


def swings(joints, wrist, shoulder):
    """Wrist swings while at/above the shoulder: zigzag count, sideways (body frame) or vertical."""
    rel = smooth(joints[:, wrist] - joints[:, shoulder], SWING_SMOOTH)
    side = across(joints)
    side = smooth(side / np.linalg.norm(side, axis=1, keepdims=True), SWING_SMOOTH)
    lateral = np.sum(rel[:, [0, 2]] * side, axis=1)
    up = rel[:, 1] >= 0
    best = 0
    for signal in (lateral, rel[:, 1]):
        count = 0
        for seg in runs_of(up):
            count += zigzag(signal[seg], SWING_M)
        best = max(best, count)
    return best


def runs_of(mask):
    """Slices of the consecutive True stretches of a boolean array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [slice(a, b) for a, b in zip(edges[::2], edges[1::2])]


def measure(joints):
    """Every quantity the tests use, for one (T, 22, 3) motion."""
    psi = yaw(joints)
    psi0 = psi[:EDGE].mean()
    f0 = np.array([np.sin(psi0), np.cos(psi0)])
    root = joints[:, ROOT]
    start, end = root[:EDGE].mean(axis=0), root[-EDGE:].mean(axis=0)
    ground = smooth(root[:, [0, 2]], PATH_SMOOTH)
    shoulder_y = {L_WRIST: joints[:, L_SHOULDER, 1], R_WRIST: joints[:, R_SHOULDER, 1]}
    return {
        "fwd": float((end - start)[[0, 2]] @ f0),
        "yaw": float(np.degrees(psi[-EDGE:].mean() - psi0)),
        "path": float(np.linalg.norm(np.diff(ground, axis=0), axis=1).sum()),
        "stray": float(np.linalg.norm(root[:, [0, 2]] - start[[0, 2]], axis=1).max()),
        "y0": float(start[1]),
        "y1": float(end[1]),
        "drop": float(start[1] - smooth(root[:, 1], DROP_SMOOTH).min()),
        "rise": float(root[:, 1].max() - np.median(root[:, 1])),
        "air": float(joints[:, FEET, 1].min(axis=1).max()),
        "lfoot": float(joints[:, L_FOOT, 1].max()),
        "rfoot": float(joints[:, R_FOOT, 1].max()),
        "lwr": float((joints[:, L_WRIST, 1] - shoulder_y[L_WRIST]).max()),
        "rwr": float((joints[:, R_WRIST, 1] - shoulder_y[R_WRIST]).max()),
        "lwave": swings(joints, L_WRIST, L_SHOULDER),
        "rwave": swings(joints, R_WRIST, R_SHOULDER),
    }


def skating(joints):
    """Mean horizontal foot-joint speed (m/s) over contact frames (nan, a pass, without any)."""
    y = joints[:, FEET, 1]
    low = y - np.percentile(y, 5, axis=0) < CONTACT_M
    contact = low[1:] & low[:-1]
    speed = np.linalg.norm(np.diff(joints[:, FEET][:, :, [0, 2]], axis=0), axis=-1) * FPS
    return float(speed[contact].mean()) if contact.any() else float("nan")


def physical(joints):
    """Skating (m/s), floor penetration (m), largest bone-length drift (fraction)."""
    child = np.arange(1, len(PARENTS))
    bones = np.linalg.norm(joints[:, child] - joints[:, [PARENTS[c] for c in child]], axis=-1)
    drift = (bones.max(axis=0) - bones.min(axis=0)) / bones.mean(axis=0)
    return {
        "skating": skating(joints),
        "penetration": float(max(0.0, -joints[:, FEET, 1].min())),
        "bone_drift": float(drift.max()),
    }


# ---------------------------------------------------------------- captions and vocabulary

def read_as_encoder(text, rules):
    """Lower-cased, then the tokenizer's Replace `rules` (the subject rule), in order."""
    text = text.lower()
    for pattern, content in rules:
        text = re.sub(pattern, content, text)
    return text


def normalise(text, rules=()):
    """As the encoder reads it, punctuation stripped, whitespace collapsed."""
    return " ".join(re.sub(r"[^\w\s]", "", read_as_encoder(text, rules)).split())


def replace_rules(tokenizer):
    """The (regex, content) Replace normalisers of a tokenizer.json, in order: with
    `canonical_subjects` the encoder reads "somebody hops" as "a person hops", so that is the
    wording that must not be a training caption."""
    if tokenizer is None:
        return []
    with open(tokenizer, encoding="utf-8") as f:
        normalizer = json.load(f).get("normalizer") or {}
    steps = normalizer.get("normalizers", [normalizer])
    return [(n["pattern"]["Regex"], n["content"]) for n in steps
            if n.get("type") == "Replace" and "Regex" in n.get("pattern", {})]


def caption_files(folder):
    texts = os.path.join(folder, "texts")
    return sorted(glob.glob(os.path.join(texts if os.path.isdir(texts) else folder, "*.txt")))


def training_captions(folder, rules):
    """Normalised captions of a dataset folder (HumanML3D lines cut at the first '#')."""
    caps = set()
    for path in caption_files(folder):
        with open(path, encoding="utf-8") as f:
            caps.update(normalise(line.split("#", 1)[0], rules) for line in f if line.strip())
    caps.discard("")
    return caps


def check_held_out(wordings, folder, rules):
    """Exit 2 if a wording is a training caption, both as the encoder reads them (after the
    tokenizer's `rules`); returns the number of captions read."""
    caps = training_captions(folder, rules)
    if not caps:
        die(f"no captions found under {folder}")
    clash = [w for w in wordings if normalise(w, rules) in caps]
    if clash:
        die("yardstick wordings equal training captions of " + folder + ":\n  "
                 + "\n  ".join(clash) + "\nedit WORDINGS in models/check_motion.py")
    return len(caps)


def unknown_words(wordings, tokenizer, rules):
    """Words per wording that the WordLevel tokenizer maps to [UNK] (lower-case, its Replace
    `rules`, \\w+ split)."""
    with open(tokenizer, encoding="utf-8") as f:
        vocab = json.load(f)["model"]["vocab"]
    out = {}
    for w in wordings:
        text = read_as_encoder(w, rules)
        missing = [t for t in re.findall(r"\w+|[^\w\s]+", text) if t not in vocab]
        if missing:
            out[w] = missing
    return out


# ---------------------------------------------------------------- running the binary

def generate(args, prompts, out):
    """All prompts in one `semboost generate` call; returns [[joints per sample] per prompt]."""
    path = os.path.join(out, "prompts.txt")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(prompts) + "\n")
    cmd = [args.bin, "generate", "--prompts", path, "--num-samples", str(args.samples),
           "--seed", "0", "--guidance", args.guidance, "--out", os.path.join(out, "m.npy")]
    if args.checkpoint:
        cmd += ["--checkpoint", args.checkpoint]
    if args.raw:
        cmd += ["--raw-joints"]
    if args.control:
        cmd += ["--control", args.control]
    print("running: " + " ".join(cmd), file=sys.stderr)
    log = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    written = re.findall(r'^wrote (\S+) \(\d+ frames, "(.*)"\)$', log, flags=re.M)
    if written and len(written) != len(prompts) * args.samples:
        die(f"expected {len(prompts) * args.samples} motions, got {len(written)}")
    for i, (_, caption) in enumerate(written):
        if caption != prompts[i // args.samples]:
            die(f"m_{i}.npy is {caption!r}, expected {prompts[i // args.samples]!r}")
    return [[np.load(os.path.join(out, f"m_{p * args.samples + k}.npy"))
             for k in range(args.samples)] for p in range(len(prompts))]


def synth_real(args, folder):
    """REAL_CLIPS clips of the procedural dataset (--real-mix, seed 0) into folder."""
    cmd = [args.bin, "synth", "--out", folder, "--clips", str(REAL_CLIPS), "--seed", "0",
           "--threads", "1", "--mix", args.real_mix]
    print("running: " + " ".join(cmd), file=sys.stderr)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def load_real(folder):
    """(path, joints) of every real clip under folder."""
    return [(f, np.load(f)) for f in real_files(folder)]


def real_files(folder):
    joints = os.path.join(folder, "new_joints")
    files = sorted(glob.glob(os.path.join(joints if os.path.isdir(joints) else folder, "*.npy")))
    if not files:
        die(f"no .npy joints under {folder}")
    return files


def real_travel_skating(folder, clips):
    """Mean skating of real single-action clips per travelling action (TRAVEL_CAPTION): clips are
    load_real(folder)'s, captions from the dataset's texts/; {} without captions."""
    texts = os.path.join(folder, "texts")
    if not os.path.isdir(texts):
        return {}
    found = {a: [] for a in TRAVEL_CAPTION}
    for f, joints in clips:
        path = os.path.join(texts, os.path.basename(f)[:-4] + ".txt")
        if not os.path.isfile(path):
            continue
        with open(path, encoding="utf-8") as fh:
            captions = [line.split("#")[0].lower() for line in fh if line.strip()]
        if not captions or any(re.search(SEQUENCE_WORDS, c) for c in captions):
            continue
        for action, pattern in TRAVEL_CAPTION.items():
            if re.search(pattern, captions[0]):
                found[action].append(skating(joints))
    return {a: {"clips": len(v), "skating_mean": float(np.nanmean(v))}
            for a, v in found.items() if v}


def travel_table(results, travel):
    """Each travelling action's skating against real clips of the same action."""
    if not travel:
        return []
    lines = ["Travelling actions against real single-action clips of the same action "
             "(reported, not --strict):", "",
             "| action | real clips | real skating | limit (1.2 x) | generated skating | "
             "samples ≤ limit |", "|---|---|---|---|---|---|"]
    for action, real in travel.items():
        sk = np.array([p["skating"] for r in results if r["action"] == action
                       for p in r["physical"]])
        if not len(sk):
            continue
        limit = SKATE_FACTOR * real["skating_mean"]
        lines.append(f"| {action} | {real['clips']} | {real['skating_mean']:.3f} | {limit:.3f} | "
                     f"{np.nanmean(sk):.3f} | {int(np.sum(~(sk > limit)))}/{len(sk)} |")
    return lines + [""]


# ---------------------------------------------------------------- report

def fmt(key, v):
    if key in DEGREE_KEYS:
        return f"{v:.0f}"
    if key in COUNT_KEYS:
        return f"{v:.1f}" if v != int(v) else f"{int(v)}"
    return f"{v:.2f}"


def numbers_cell(keys, rows):
    parts = []
    for k in keys:
        vals = [r[k] for r in rows]
        each = " ".join(fmt(k, v) for v in vals)
        parts.append(f"{k} {fmt(k, float(np.mean(vals)))} [{each}]")
    return "; ".join(parts)


def action_table(results):
    lines = ["| action | wording | passes | numbers: mean [per sample] |", "|---|---|---|---|"]
    for r in results:
        keys, _ = TESTS[r["action"]]
        mark = "" if r["ok"] else " ✘"
        star = "*" if r["unk"] else ""
        lines.append(f"| {r['action']} | {r['wording']}{star} | {r['passes']}/{len(r['samples'])}"
                     f"{mark} | {numbers_cell(keys, r['samples'])} |")
    return lines


def physical_table(results, limit):
    lines = [f"| action | skating mean | skating max | skating ≤ {limit:.3f} | penetration max | "
             f"penetration ≤ {PENETRATION_M} | bone drift max |", "|---|---|---|---|---|---|---|"]
    groups = {}
    for r in results:
        groups.setdefault(r["action"], []).extend(r["physical"])
    groups["all"] = [p for r in results for p in r["physical"]]
    for name, ph in groups.items():
        sk = np.array([p["skating"] for p in ph])
        pen = np.array([p["penetration"] for p in ph])
        n = len(ph)
        lines.append(f"| {name} | {np.nanmean(sk):.3f} | {np.nanmax(sk):.3f} | "
                     f"{int(np.sum(~(sk > limit)))}/{n} | {pen.max():.3f} | "
                     f"{int(np.sum(pen <= PENETRATION_M))}/{n} | "
                     f"{max(p['bone_drift'] for p in ph):.3f} |")
    return lines


def summarise_real(real):
    ph = [physical(j) for j in real]
    sk = np.array([p["skating"] for p in ph])
    return {
        "clips": len(real),
        "skating_mean": float(np.nanmean(sk)),
        "skating_max": float(np.nanmax(sk)),
        "penetration_max": max(p["penetration"] for p in ph),
        "bone_drift_max": max(p["bone_drift"] for p in ph),
    }


# ---------------------------------------------------------------- main

def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", default=None, help="checkpoint dir (default: the binary's)")
    ap.add_argument("--bin", default=os.path.expanduser("~/.cache/semboost-target/debug/semboost"))
    ap.add_argument("--samples", type=int, default=3)
    ap.add_argument("--out", default=None, help="keep the generated .npy files here")
    ap.add_argument("--guidance", default="2.5")
    ap.add_argument("--real", default=None, help="real joints (.npy (T,22,3) or a dataset dir)")
    ap.add_argument("--real-mix", default="everyday",
                    help="synth --mix of the real clips made when --real is not given")
    ap.add_argument("--train-captions", action="append", default=None,
                    help="dataset (or texts/) dir to hold out; repeat it for every stage's data")
    ap.add_argument("--actions", default=None, help="comma-separated subset of the actions")
    ap.add_argument("--json", default=None, help="write every per-sample number here")
    ap.add_argument("--strict", action="store_true", help="exit 1 when anything fails")
    ap.add_argument("--control", default=None,
                    help="generate every wording on these targets ((T, 22, 3) .npy, NaN = free; "
                         "`semboost eval-control --write-targets DIR`): is a controlled motion "
                         "still the prompt's action? (issue #40)")
    ap.add_argument("--raw", action="store_true",
                    help="judge the model's raw joints (generate --raw-joints: no foot-contact cleanup)")
    return ap.parse_args()


def chosen_actions(arg):
    if set(WORDINGS) != set(TESTS):
        die("WORDINGS and TESTS name different actions")
    names = list(WORDINGS) if not arg else [a.strip() for a in arg.split(",") if a.strip()]
    bad = [a for a in names if a not in TESTS]
    if bad:
        die(f"unknown actions {bad}; known: {', '.join(TESTS)}")
    return names


def tokenizer_path(checkpoint):
    """The checkpoint's tokenizer.json; the embedded model's copy is models/demo/."""
    folder = checkpoint or os.environ.get("SEMBOOST_MODEL_DIR") or \
        os.path.join(os.path.dirname(os.path.abspath(__file__)), "demo")
    path = os.path.join(folder, "tokenizer.json")
    return path if os.path.isfile(path) else None


def evaluate(actions, motions, unk, samples):
    """Per-wording results: per-sample quantities, physical numbers, pass counts."""
    need = math.ceil(2 * samples / 3)
    results, i = [], 0
    for a in actions:
        _, test = TESTS[a]
        for w in WORDINGS[a]:
            ms = [measure(j) for j in motions[i]]
            passes = sum(bool(test(m)) for m in ms)
            results.append({"action": a, "wording": w, "samples": ms, "passes": passes,
                            "ok": passes >= need, "unk": unk.get(w, []),
                            "physical": [physical(j) for j in motions[i]]})
            i += 1
    return results, need


def physical_header(real, limit):
    return (f"Physical checks (real: {real['clips']} clips, skating mean "
            f"{real['skating_mean']:.3f} / max {real['skating_max']:.3f} m/s, penetration max "
            f"{real['penetration_max']:.3f} m, bone drift max {real['bone_drift_max']:.3f}; "
            f"skating limit {SKATE_FACTOR} × real mean = {limit:.3f} m/s):")


def unknown_lines(unk):
    if not unk:
        return []
    return ([f"\\* {len(unk)} wordings have words the tokenizer does not know ([UNK]):", ""]
            + [f"- {w}: {', '.join(m)}" for w, m in unk.items()] + [""])


def totals(results, need, samples):
    per_action = {}
    for r in results:
        per_action.setdefault(r["action"], []).append(r["ok"])
    good = sum(sum(v) >= 2 for v in per_action.values())
    ok = sum(r["ok"] for r in results)
    return [f"actions with ≥ 2 of 3 wordings passing: {good}/{len(per_action)}", "",
            f"actions passing: {ok}/{len(results)} wordings (≥ {need} of {samples} samples)"]


def report(results, need, real, args, unk, held_out_note):
    """The markdown lines and the skating limit."""
    limit = SKATE_FACTOR * real["skating_mean"]
    model = args.checkpoint or os.environ.get("SEMBOOST_MODEL_DIR") or "the binary's embedded model"
    out = [f"## Yardstick: {model} (seed 0, guidance {args.guidance}, {args.samples} samples, "
           f"full window)", ""]
    out += action_table(results) + ["", physical_header(real, limit), ""]
    out += physical_table(results, limit) + [""]
    out += travel_table(results, real.get("travel", {}))
    out += unknown_lines(unk) + [held_out_note, ""]
    return out + totals(results, need, args.samples), limit


def main():
    args = parse_args()
    actions = chosen_actions(args.actions)
    prompts = [w for a in actions for w in WORDINGS[a]]
    tok = tokenizer_path(args.checkpoint)
    rules = replace_rules(tok)
    unk = unknown_words(prompts, tok, rules) if tok else {}
    if unk:
        print(f"warning: {len(unk)} wordings have words unknown to {tok}", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="semboost-check-") as tmp:
        held_out_note = "training captions: not checked (no --train-captions)"
        if args.real is None:
            real_dir = os.path.join(tmp, "real")
            synth_real(args, real_dir)
            if args.train_captions is None:
                n = check_held_out(prompts, real_dir, rules)
                held_out_note = (f"training captions: none equal a wording ({n} captions of the "
                                 f"{REAL_CLIPS} synth clips only; pass --train-captions)")
        else:
            real_dir = args.real
        if args.train_captions:
            counts = [check_held_out(prompts, folder, rules) for folder in args.train_captions]
            held_out_note = "training captions: none equal a wording (" + ", ".join(
                f"{n} of {folder}" for n, folder in zip(counts, args.train_captions)) + ")"
        clips = load_real(real_dir)
        real = summarise_real([joints for _, joints in clips])
        real["travel"] = real_travel_skating(real_dir, clips)
        out = args.out or os.path.join(tmp, "gen")
        os.makedirs(out, exist_ok=True)
        motions = generate(args, prompts, out)
    results, need = evaluate(actions, motions, unk, args.samples)
    lines, limit = report(results, need, real, args, unk, held_out_note)
    print("\n".join(lines))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"real": real, "skating_limit": limit, "results": results}, f, indent=1)
    failed = any(not r["ok"] for r in results) or any(
        p["skating"] > limit or p["penetration"] > PENETRATION_M
        for r in results for p in r["physical"])
    return 1 if args.strict and failed else 0


if __name__ == "__main__":
    sys.exit(main())
