#!/usr/bin/env python3
"""Alternates `semboost bench --json` and `denoisers_torch.py` for a few rounds on the same
threads and prints one Markdown table (per-round values, medians, ours / PyTorch), the way
docs/performance.md reports them. This machine's speed drifts from minute to minute, so only
same-run, alternating comparisons mean anything (issue #9).

    cargo build --release -p semboost-cli
    python3 benches/reference/compare.py --rounds 3 --threads 2 [--reps 5] [--binary PATH] [--json OUT]

The PyTorch side needs `torch` (a measuring stick, never a dependency of semboost).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def default_binary():
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    return os.path.join(target, "release", "semboost")


def run_json(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return {r["name"]: r for r in json.loads(out)["results"]}


def fmt(v):
    return "—" if v is None else f"{v:.1f}"


def median_rate(rounds, name):
    """The median GFLOP/s; None for a row without a FLOP count (train_step_demo)."""
    rates = [r[name]["gflops"] for r in rounds if name in r and r[name]["gflops"] is not None]
    return statistics.median(rates) if rates else None


def median_gflops(rounds, name):
    """[`median_rate`] as text, "—" when there is none."""
    rate = median_rate(rounds, name)
    return "—" if rate is None else f"{rate:.0f}"


# Summary rows that each side picks for itself (`gemm`: each side's fastest shape), so their
# times are of different work: their ratio is taken from the rates instead.
BEST_OF_ROWS = {"gemm"}


def ratio(name, ours, torch, om, tm):
    """ours / PyTorch as a time ratio (< 1: we are faster)."""
    if name in BEST_OF_ROWS:
        og, tg = median_rate(ours, name), median_rate(torch, name)
        if og and tg:
            return tg / og
    return om / tm


def table(ours, torch):
    names = [n for n in ours[0] if any(n in t for t in torch)]
    lines = [
        "| name | ours ms (per round) | ours ms | ours GFLOP/s | PyTorch ms (per round) "
        "| PyTorch ms | PyTorch GFLOP/s | ours / PyTorch |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        o = [r[name]["ms"] for r in ours if name in r]
        t = [r[name]["ms"] for r in torch if name in r]
        og, tg = median_gflops(ours, name), median_gflops(torch, name)
        om, tm = statistics.median(o), statistics.median(t)
        lines.append(
            f"| {name} | {' / '.join(fmt(v) for v in o)} | {fmt(om)} | {og} "
            f"| {' / '.join(fmt(v) for v in t)} | {fmt(tm)} | {tg} "
            f"| {ratio(name, ours, torch, om, tm):.2f} |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--binary", default=default_binary())
    ap.add_argument("--reps", type=int, default=5, help="timed repetitions, both sides")
    ap.add_argument("--only", default=None,
                    help="passed to `semboost bench --only` and `denoisers_torch.py --only`")
    ap.add_argument("--json", default=None, help="also write every round's results here")
    args = ap.parse_args()
    if not os.path.exists(args.binary):
        sys.exit(f"{args.binary}: not found (cargo build --release -p semboost-cli)")
    reps = ["--reps", str(args.reps)]
    ours_cmd = [args.binary, "bench", "--json", "--threads", str(args.threads)] + reps
    if args.only:
        ours_cmd += ["--only", args.only]
    torch_script = os.path.join(HERE, "denoisers_torch.py")
    torch_cmd = [sys.executable, torch_script, "--threads", str(args.threads)] + reps
    if args.only:
        torch_cmd += ["--only", args.only]
    ours, torch = [], []
    for i in range(args.rounds):
        print(f"round {i + 1}/{args.rounds}", file=sys.stderr)
        ours.append(run_json(ours_cmd))
        torch.append(run_json(torch_cmd))
    print(table(ours, torch))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"ours": ours, "torch": torch}, f, indent=1)


if __name__ == "__main__":
    main()
