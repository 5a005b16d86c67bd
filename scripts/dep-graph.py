#!/usr/bin/env python3
"""The workspace's crate dependency graph, from `cargo metadata` (docs/design.md, "Layers").

    scripts/dep-graph.py                          print the layered list and a Mermaid graph
    scripts/dep-graph.py --write docs/design.md   replace the block between the dep-graph markers
    scripts/dep-graph.py --check [--write FILE]   exit 1 on a cycle, on a second bottom crate, or
                                                  (with --write) when FILE's block is out of date

Crates: workspace members named `semboost-*` (so `semboost-benches`, not `workspace-hack`).
Edges: normal dependencies, optional ones included (dotted in the graph); dev- and
build-dependencies are ignored. Layer 0 depends on no workspace crate; a crate at layer n has
its highest dependency at layer n - 1.
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- dep-graph:begin -->", "<!-- dep-graph:end -->"


def load_graph():
    """{crate: {dependency: optional}} over the workspace's semboost crates."""
    # --no-deps: the declared dependencies are all we need, and resolving the full graph offline
    # fails whenever a crate for some other platform has never been downloaded. Nothing compiles.
    cmd = ["cargo", "metadata", "--format-version", "1", "--offline", "--no-deps"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"dep-graph: `{' '.join(cmd)}` failed:\n{out.stderr.strip()}")
    meta = json.loads(out.stdout)
    members = set(meta["workspace_members"])
    packages = [p for p in meta["packages"] if p["id"] in members and p["name"].startswith("semboost-")]
    names = {p["name"] for p in packages}
    graph = {}
    for p in packages:
        deps = graph.setdefault(p["name"], {})
        for d in p["dependencies"]:
            if d["kind"] is None and d["name"] in names and d["name"] != p["name"]:
                # Listed twice (e.g. once per target): a dependency is optional only if always so.
                deps[d["name"]] = deps.get(d["name"], True) and d["optional"]
    return graph


def layers(graph):
    """({crate: layer}, crates left on a cycle) by repeatedly peeling crates whose deps are placed."""
    layer, left = {}, set(graph)
    while left:
        ready = [c for c in left if all(d in layer for d in graph[c])]
        if not ready:
            break
        for c in ready:
            layer[c] = 1 + max((layer[d] for d in graph[c]), default=-1)
        left -= set(ready)
    return layer, left


def find_cycle(graph, nodes):
    """One dependency cycle among `nodes` (each of which has a dependency inside `nodes`)."""
    path, seen = [], {}
    node = min(nodes)
    while node not in seen:
        seen[node] = len(path)
        path.append(node)
        node = min(d for d in graph[node] if d in nodes)
    return path[seen[node]:] + [node]


def render(graph, layer):
    by_layer = {}
    for c in sorted(graph):
        by_layer.setdefault(layer[c], []).append(c)
    width = max(map(len, graph))

    def deps(c):
        return ", ".join(d + (" (optional)" if graph[c][d] else "") for d in sorted(graph[c])) or "-"

    text = ["```text", "layer  crate" + " " * (width - 3) + "depends on (workspace crates)"]
    for n in sorted(by_layer):
        for c in by_layer[n]:
            text.append(f"{n:>5}  {c:<{width}}  {deps(c)}")
    text.append("```")

    ident = lambda c: c.replace("-", "_")
    mermaid = ["```mermaid", "graph BT",
               "    %% bottom-up: an arrow points from a crate to a crate that depends on it;"
               " dotted = optional"]
    for n in sorted(by_layer):
        for c in by_layer[n]:
            mermaid.append(f'    {ident(c)}["{c}"]')
    for c in sorted(graph, key=lambda c: (layer[c], c)):
        for d in sorted(graph[c], key=lambda d: (layer[d], d)):
            mermaid.append(f"    {ident(d)} {'-.->' if graph[c][d] else '-->'} {ident(c)}")
    mermaid.append("```")
    return "\n".join(text + [""] + mermaid) + "\n"


def splice(doc, block, name):
    """`doc` with the text between the marker lines replaced by `block`."""
    lines = doc.splitlines(keepends=True)
    try:
        b = next(i for i, l in enumerate(lines) if l.strip() == BEGIN)
        e = next(i for i, l in enumerate(lines) if l.strip() == END and i > b)
    except StopIteration:
        sys.exit(f"dep-graph: {name} has no `{BEGIN}` line followed by an `{END}` line")
    return "".join(lines[: b + 1]) + block + "".join(lines[e:])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="fail on a cycle, a stray bottom crate or a stale --write file")
    ap.add_argument("--write", metavar="FILE", help="the markdown file whose dep-graph block to replace (or check)")
    ap.add_argument("--bottom", default="semboost-motion", help="the one crate meant to be at layer 0")
    ap.add_argument("--allow-root", action="append", metavar="CRATE",
                    help="another crate allowed at layer 0 (repeatable, or comma-separated; "
                         "default semboost-collective)")
    args = ap.parse_args()
    allowed = {c for a in (args.allow_root or ["semboost-collective"]) for c in a.split(",") if c}

    graph = load_graph()
    layer, cyclic = layers(graph)
    problems = []
    if cyclic:
        problems.append("dependency cycle: " + " -> ".join(find_cycle(graph, cyclic)))
        # Still draw the rest: put the crates on the cycle one layer above everything else.
        top = 1 + max(layer.values(), default=-1)
        layer.update({c: top for c in cyclic})
    roots = sorted(c for c, n in layer.items() if n == 0 and c not in cyclic)
    if args.bottom not in graph:
        problems.append(f"--bottom {args.bottom} is not a workspace crate (layer 0 is: {', '.join(roots)})")
    stray = [c for c in roots if c != args.bottom and c not in allowed]
    if stray:
        problems.append(f"layer 0 should hold only {args.bottom} (and {', '.join(sorted(allowed))}); "
                        f"also there, depending on no workspace crate: {', '.join(stray)}")

    block = render(graph, layer)
    if args.write:
        path = Path(args.write) if Path(args.write).is_absolute() else Path.cwd() / args.write
        doc = path.read_text()
        new = splice(doc, block, args.write)
        if args.check:
            if new != doc:
                problems.append(f"{args.write}: the dep-graph block is out of date; "
                                f"run `python3 scripts/dep-graph.py --write {args.write}`")
        elif new != doc:
            path.write_text(new)
            print(f"dep-graph: wrote the graph of {len(graph)} crates into {args.write}")
        else:
            print(f"dep-graph: {args.write} is already current")
    else:
        print(block, end="")

    if args.check:
        for p in problems:
            print(f"dep-graph: {p}", file=sys.stderr)
        if problems:
            return 1
        print("dep-graph: ok", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
