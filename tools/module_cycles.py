#!/usr/bin/env python3
"""Import cycles between the modules of each crate of the workspace (exit 1 when there is one).

A module's `use crate::..`, `use super::..` and `use self::..` paths (and `crate::a::b` paths in
code) are edges to the module that holds the item. Edges between a module and its own
ancestors (a child using its parent's items, a parent re-exporting its children's) are how
Rust modules nest and are not cycles; every other edge is lifted to the two sibling modules
under the nearest common ancestor, and a cycle among siblings is reported: `a -> b -> a`.

    python3 tools/module_cycles.py
"""
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def modules(src):
    """Module path (tuple) -> file, for a crate's src/ directory."""
    out = {}
    for dirpath, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, f), src)[:-3].split(os.sep)
            if rel[-1] in ("lib", "main") and len(rel) == 1:
                path = ()
            elif rel[-1] == "mod":
                path = tuple(rel[:-1])
            else:
                path = tuple(rel)
            if "bin" in rel[:1]:
                continue
            out[path] = os.path.join(dirpath, f)
    return out


def strip_comments(text):
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


def use_paths(text):
    """Every path a file names from its crate: use trees expanded, and crate:: paths in code."""
    text = strip_comments(text)
    paths = []
    for m in re.finditer(r"\buse\s+([^;]+);", text):
        paths.extend(expand(m.group(1).replace("\n", " ").strip()))
    for m in re.finditer(r"(?<![:\w])((?:crate|super|self)(?:::\w+)+)", text):
        paths.append(m.group(1))
    return paths


def expand(tree):
    """`a::{b, c::{d, e}}` -> [a::b, a::c::d, a::c::e]."""
    tree = tree.strip()
    if tree.startswith("pub ") or tree.startswith("pub("):
        tree = re.sub(r"^pub(\([^)]*\))?\s+", "", tree)
    i = tree.find("{")
    if i < 0:
        return [re.sub(r"\s+as\s+\w+$", "", tree)]
    prefix = tree[:i].rstrip(":").strip()
    inner = tree[i + 1 : tree.rfind("}")]
    parts, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    parts.append(cur)
    out = []
    for p in parts:
        p = p.strip()
        if not p:
            continue
        for e in expand(p):
            out.append(prefix + "::" + e if e != "self" else prefix)
    return out


def resolve(path, here, mods):
    """The module (tuple) a path from module `here` points into, or None outside the crate."""
    segs = path.split("::")
    if segs[0] == "crate":
        base, rest = (), segs[1:]
    elif segs[0] in ("super", "self"):
        base = list(here)
        rest = segs
        while rest and rest[0] in ("super", "self"):
            if rest[0] == "super":
                base = base[:-1]
            rest = rest[1:]
        base = tuple(base)
    else:
        # A path relative to `here` (a child module, `use child::X`).
        if (here + (segs[0],)) in mods:
            base, rest = here, segs
        else:
            return None
    best = base
    for k in range(1, len(rest) + 1):
        if base + tuple(rest[:k]) in mods:
            best = base + tuple(rest[:k])
    return best


def cycles(graph):
    """The strongly connected components with more than one node (Tarjan)."""
    index, low, on, stack, out, n = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def main():
    found = []
    crates = os.path.join(ROOT, "crates")
    for name in sorted(os.listdir(crates)):
        src = os.path.join(crates, name, "src")
        if not os.path.isdir(src):
            continue
        mods = modules(src)
        graph = {}
        for here, f in mods.items():
            with open(f, encoding="utf-8") as fh:
                text = fh.read()
            # Unit tests may reach anywhere in their crate.
            text = re.split(r"#\[cfg\(test\)\]\s*(?:pub(?:\([^)]*\))?\s+)?mod tests", text)[0]
            for p in use_paths(text):
                there = resolve(p, here, mods)
                if there is None or there == here:
                    continue
                k = 0
                while k < min(len(here), len(there)) and here[k] == there[k]:
                    k += 1
                if k == len(here) or k == len(there):
                    continue  # one holds the other
                a, b = here[: k + 1], there[: k + 1]
                graph.setdefault(a, set()).add(b)
        for comp in cycles(graph):
            found.append(f"{name}: " + " <-> ".join("::".join(c) for c in comp))
    for f in found:
        print("import cycle:", f)
    if not found:
        print("module_cycles: no import cycle between the modules of any crate")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
