#!/usr/bin/env python3
"""Circles among the module files of each crate (docs/design.md, "Checks").

    scripts/check-module-cycles.py                        every crate: semboost-*/src, benches/src
    scripts/check-module-cycles.py --crate semboost-model one crate

Each .rs file under src/ is a module: lib.rs / main.rs the crate root, foo.rs and foo/mod.rs the
module foo, nested accordingly. File A depends on file B when A names a path into B's module:
`crate::…`, `super::…`, `self::…` or `child::…` (a module A declares), in `use` trees and in
expressions. A path resolves to the longest prefix that names a module file, after following the
names that `use` lines bind: a path to an item points at the file of the module defining it, also
when it reaches the item through a re-export (`pub use`; a glob re-export stays where it is).
Not edges: `mod x;` lines, a parent re-exporting its descendants (`pub use child::X` only), and
`#[cfg(test)]` items (test modules may import anything). Comments and literals are stripped first.

Prints each strongly connected component of more than one file with its shortest cycle and, per
edge, the first line creating it; exits 1 if there is any.
"""
import argparse
import re
import sys
from bisect import bisect_right
from collections import deque
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
RAW_OPEN = re.compile(r'(#*)"')
CHAR = re.compile(r"'(?:[^'\\\n]|\\(?:x[0-9a-fA-F]{2}|u\{[0-9a-fA-F_]{1,8}\}|.))'")
CFG = re.compile(r"#\s*\[\s*cfg\s*\(")
USE = re.compile(r"\b(?:(pub)\s*(?:\([^)]*\))?\s+)?use\s+")
MOD_DECL = re.compile(r"\bmod\s+(?:r#)?([A-Za-z_]\w*)\s*;")
INLINE_MOD = re.compile(r"\bmod\s+(?:r#)?([A-Za-z_]\w*)\s*\{")
VIS_IN = re.compile(r"\bpub\s*\(\s*in\s[^)]*\)")
USE_TOKEN = re.compile(r"::|[{},*;]|(?:r#)?[A-Za-z_]\w*|\S")
SEG = r"(?:r#)?[A-Za-z_]\w*"


def strip(src):
    """`src` with comments, strings and char literals turned into spaces (newlines kept)."""
    out, i, n = list(src), 0, len(src)

    def blank(a, b):
        out[a:b] = ["\n" if ch == "\n" else " " for ch in src[a:b]]
        return b

    def quoted(j):  # end of the "..." starting at j
        j += 1
        while j < n and src[j] != '"':
            j += 2 if src[j] == "\\" else 1
        return min(j + 1, n)

    while i < n:
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = blank(i, n if j < 0 else j)
        elif src.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                step = src[j:j + 2]
                depth += (step == "/*") - (step == "*/")
                j += 2 if step in ("/*", "*/") else 1
            i = blank(i, j)
        elif src[i] == '"':
            i = blank(i, quoted(i))
        elif src[i] == "'":
            m = CHAR.match(src, i)
            i = blank(i, m.end()) if m else i + 1  # no match: a lifetime
        elif m := IDENT.match(src, i):
            word, j = m.group(), m.end()
            if word in ("r", "br", "cr") and (q := RAW_OPEN.match(src, j)):
                close = '"' + q.group(1)
                k = src.find(close, q.end())
                i = blank(i, n if k < 0 else k + len(close))
            elif word in ("b", "c") and src.startswith('"', j):
                i = blank(i, quoted(j))
            elif word == "b" and (c := CHAR.match(src, j)):
                i = blank(i, c.end())
            else:
                i = j
        else:
            i += 1
    return "".join(out)


def matching(code, i):
    """Index just past the bracket closing the one at `i` (brackets of all kinds counted)."""
    depth = 0
    for j in range(i, len(code)):
        depth += (code[j] in "([{") - (code[j] in ")]}")
        if depth == 0:
            return j + 1
    return len(code)


def blank_test_items(code):
    """`code` with every item under a test-only `#[cfg(...)]` blanked out."""
    for m in reversed(list(CFG.finditer(code))):
        close = matching(code, m.end() - 1)
        pred = re.sub(r"\s+", "", code[m.end():close - 1])
        if not (pred == "test" or (pred.startswith("all(") and re.search(r"[(,]test[,)]", pred)
                                   and "not(" not in pred and "any(" not in pred)):
            continue
        j = code.find("]", close) + 1
        while (a := re.compile(r"\s*#\s*\[").match(code, j)):  # further attributes
            j = matching(code, a.end() - 1) + 1
        is_statement = re.match(r"\s*(pub\s*(\([^)]*\))?\s*)?(use|let|static|type|const(?!\s+(unsafe\s+)?fn))\b",
                                code[j:j + 80])
        depth, k = 0, j
        while k < len(code):
            ch = code[k]
            depth += (ch in "([{") - (ch in ")]}")
            if depth < 0 or (depth == 0 and ch == ";"):
                break
            if depth == 0 and ch == "}" and not is_statement:
                break
            k += 1
        code = code[:m.start()] + re.sub(r"[^\n]", " ", code[m.start():k + 1]) + code[k + 1:]
    return code


def parse_use(toks, k, prefix):
    """Leaves (segments, token index, name bound) of the use tree at toks[k]; returns (leaves, next k)."""
    leaves, segs = [], []
    if toks[k][0] == "::":
        k += 1
    while IDENT.match(toks[k][0].removeprefix("r#")) and toks[k][0] != "as":
        segs.append(toks[k][0].removeprefix("r#"))
        k += 1
        if toks[k][0] != "::":
            break
        k += 1
    if toks[k][0] == "{":
        k += 1
        while toks[k][0] != "}":
            sub, k = parse_use(toks, k, prefix + segs)
            leaves += sub
            if toks[k][0] == ",":
                k += 1
        return leaves, k + 1
    if toks[k][0] == "*":
        return [(prefix + segs + ["*"], k, None)], k + 1
    if not segs:
        raise ValueError(f"unexpected {toks[k][0]!r} in a use tree")
    if segs[-1:] == ["self"]:
        segs = segs[:-1]
    leaf, name = prefix + segs, (prefix + segs)[-1]
    if toks[k][0] == "as":
        name, k = toks[k + 1][0].removeprefix("r#"), k + 2
    return [(leaf, k - 1, name)], k


class Crate:
    def __init__(self, src):
        self.files = {}  # module path (tuple) -> file
        root = "lib.rs" if (src / "lib.rs").exists() else "main.rs"
        for f in sorted(src.rglob("*.rs")):
            rel = f.relative_to(src).with_suffix("").parts
            if rel == ("main",) and root == "lib.rs":
                continue  # a binary beside the library: its own crate, reaching the library by name
            self.files[() if rel in (("lib",), ("main",)) else rel[:-1] if rel[-1] == "mod" else rel] = f
        self.module_of = {f: m for m, f in self.files.items()}
        self.aliases = {}  # module path -> {name bound by a `use`: absolute path, None if external}
        self.refs = []  # (from file, absolute path, line, path text, is a re-export)

    @staticmethod
    def absolute(segs, here, children):
        """The crate-absolute path `segs` names from module `here`, or None (another crate)."""
        if segs[0] == "crate":
            full = segs[1:]
        elif segs[0] in ("self", "super"):
            base, rest = list(here), segs[segs[0] == "self":]
            while rest and rest[0] == "super":
                if not base:
                    return None
                base.pop()
                rest = rest[1:]
            full = base + rest
        elif segs[0] in children:
            full = list(here) + segs
        else:
            return None  # another crate, std, or a name imported into scope
        return tuple(s for s in full if s != "*")

    def locate(self, full):
        """The file defining what `full` names (None: another crate): the longest prefix naming a
        module file, after following `use` aliases (a re-exported item lives where it is defined)."""
        for _ in range(16):
            j = next((j for j in range(len(full) - 1, -1, -1) if full[:j + 1] not in self.files
                      and full[j] in self.aliases.get(full[:j], {})), None)
            if j is None:
                break
            target = self.aliases[full[:j]][full[j]]
            if target is None:
                return None
            if target + full[j + 1:] == full:
                break
            full = target + full[j + 1:]
        return next(self.files[full[:k]] for k in range(len(full), -1, -1) if full[:k] in self.files)

    def scan(self, f):
        code = blank_test_items(VIS_IN.sub(lambda m: " " * len(m.group()), strip(f.read_text())))
        lines = [0] + [m.end() for m in re.finditer("\n", code)]
        inline = [(m.start(), matching(code, m.end() - 1), m.group(1)) for m in INLINE_MOD.finditer(code)]
        module = self.module_of[f]
        children = {m.group(1) for m in MOD_DECL.finditer(code)}

        def ref(segs, pos, text, reexport=False, name=None):
            here = module + tuple(n for a, b, n in inline if a < pos < b)
            full = self.absolute(segs, here, children if here == module else set())
            if name:
                self.aliases.setdefault(here, {})[name] = full
            if full is not None:
                self.refs.append((f, full, bisect_right(lines, pos), text, reexport))

        for m in USE.finditer(code):
            end = code.find(";", m.end())
            if end < 0:
                continue
            toks = [(t.group(), t.start()) for t in USE_TOKEN.finditer(code, m.end(), end + 1)]
            try:
                leaves = parse_use(toks, 0, [])[0]
            except (IndexError, ValueError):
                continue  # not a use tree we understand (e.g. `use $crate::…` in a macro)
            for segs, k, name in leaves:
                ref(segs, toks[k][1], "use " + "::".join(segs), bool(m.group(1)), name)
            code = code[:m.start()] + re.sub(r"[^\n]", " ", code[m.start():end]) + code[end:]
        names = "|".join(["crate", "super", "self"] + sorted(children))
        for m in re.finditer(rf"(?<![\w$:])(?:{names})(?:\s*::\s*{SEG})+", code):
            segs = [s.removeprefix("r#") for s in re.split(r"\s*::\s*", m.group())]
            ref(segs, m.start(), re.sub(r"\s+", "", m.group()))
        for m in re.finditer(r"#\s*\[\s*macro_export\s*\]\s*macro_rules!\s*(\w+)", code):
            self.aliases.setdefault((), {})[m.group(1)] = module + (m.group(1),)

    def graph(self):
        """{file: {file it depends on: (first line, path text, is a re-export)}}."""
        for f in self.files.values():
            self.scan(f)
        edges = {}
        for f, full, line, text, reexport in self.refs:
            target = self.locate(full)
            if target is not None and target != f:
                edges.setdefault((f, target), []).append((line, text, reexport))
        graph = {f: {} for f in self.files.values()}
        for (a, b), uses in edges.items():
            ma, mb = self.module_of[a], self.module_of[b]
            if mb[:len(ma)] == ma and all(reexport for _, _, reexport in uses):
                continue  # a parent re-exporting its descendant
            graph[a][b] = min(uses, key=lambda u: (u[2], u[0]))  # a plain use before a re-export
        return graph


def components(graph):
    """Strongly connected components (Tarjan, iterative), each of more than one node."""
    index, low, stack, on, out = {}, {}, [], set(), []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while (w := stack.pop()) != v:
                        comp.append(w)
                    on.difference_update(comp + [v])
                    if comp:
                        out.append(sorted(comp + [v]))
            elif w not in index:
                index[w] = low[w] = len(index)
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph[w]))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def shortest_cycle(graph, comp):
    """The shortest cycle through the component, as [a, b, ..., a] (BFS from each file)."""
    members, best = set(comp), None
    for s in comp:
        prev, queue, last = {s: None}, deque([s]), None
        while queue and last is None:
            v = queue.popleft()
            for w in sorted(graph[v]):
                if w == s:
                    last = v
                    break
                if w in members and w not in prev:
                    prev[w] = v
                    queue.append(w)
        path = [last]
        while prev[path[-1]] is not None:
            path.append(prev[path[-1]])
        if best is None or len(path) + 1 < len(best):
            best = path[::-1] + [s]
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--crate", metavar="DIR", help="only this crate directory (e.g. semboost-model)")
    ap.add_argument("--root", type=Path, default=ROOT, help="the workspace root (default: this script's)")
    args = ap.parse_args()
    root = args.root.resolve()
    dirs = [root / args.crate] if args.crate else sorted(root.glob("semboost-*")) + [root / "benches"]
    srcs = [d / "src" for d in dirs if (d / "src").is_dir()]
    if args.crate and not srcs:
        sys.exit(f"check-module-cycles: {args.crate}/src is not a directory")
    rel = lambda f: f.relative_to(root).as_posix()
    found = 0
    for src in srcs:
        graph = Crate(src).graph()
        for comp in components(graph):
            found += 1
            print(f"circle {found}: {src.parent.name}, {len(comp)} files: "
                  + ", ".join(rel(f).removeprefix(rel(src) + "/") for f in comp))
            cycle = shortest_cycle(graph, comp)
            in_cycle = set(zip(cycle, cycle[1:]))
            print(f"  shortest cycle ({len(cycle) - 1} edges):")
            for a, b in zip(cycle, cycle[1:]):
                line, text, _ = graph[a][b]
                print(f"    {rel(a)}:{line}  ->  {rel(b)}    {text}")
            rest = [(a, b) for a in comp for b in sorted(graph[a]) if b in comp and (a, b) not in in_cycle]
            if rest:
                print("  other edges inside it:")
                for a, b in rest:
                    line, text, _ = graph[a][b]
                    print(f"    {rel(a)}:{line}  ->  {rel(b)}    {text}")
    crates = f"{len(srcs)} crate" + "s" * (len(srcs) != 1)
    print(f"check-module-cycles: {found} circle{'s' * (found != 1)} in {crates}", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
