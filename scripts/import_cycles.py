#!/usr/bin/env python3
"""Lists import cycles between the library's modules (src/, without the binary's cli/
and main.rs): at the top level (`crate::a` <-> `crate::b`) and between sibling
submodules (`a::x` <-> `a::y`, through `super::` or `crate::a::`). A parent's
`mod.rs` re-exporting its children is not a cycle, so a submodule naming its parent is
not counted at the sibling level. Prints each strongly connected component of more
than one module with one example reference per edge; exits 1 if there is any.

Usage: scripts/import_cycles.py [SRC_DIR]
"""
import os
import re
import sys

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


def module_of(rel):
    parts = rel[:-3].split(os.sep)
    if parts[-1] == "mod":
        parts = parts[:-1]
    return parts


def strip_comments(text):
    out = []
    for line in text.splitlines():
        s = line.lstrip()
        if s.startswith("//"):
            out.append("")
            continue
        # drop a trailing comment outside a string (good enough for this code base)
        i, in_str = 0, False
        while i < len(line):
            c = line[i]
            if c == '"' and (i == 0 or line[i - 1] != "\\"):
                in_str = not in_str
            if not in_str and line.startswith("//", i):
                line = line[:i]
                break
            i += 1
        out.append(line)
    return "\n".join(out)


def group_paths(text, start):
    """Paths inside the `{...}` at text[start], flattened: 'a::{b, c::d}' -> a::b, a::c::d."""
    depth, i = 0, start
    while i < len(text):
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                break
        i += 1
    body = text[start + 1:i]
    items, depth, cur = [], 0, ""
    for c in body:
        if c == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        depth += c == "{"
        depth -= c == "}"
        cur += c
    items.append(cur)
    paths = []
    for it in items:
        it = it.strip()
        if not it:
            continue
        m = re.match(rf"((?:{IDENT}::)*)\{{", it)
        if m:
            prefix = [p for p in m.group(1).split("::") if p]
            for sub in group_paths(it, len(m.group(1))):
                paths.append(prefix + sub)
        else:
            paths.append([p for p in re.split(r"::", it.split(" as ")[0].strip()) if p])
    return paths


def references(text, me):
    """(target module path, snippet) for each crate:: and super:: path in text."""
    refs = []
    test_at = text.find("#[cfg(test)]")
    for m in re.finditer(r"\b(crate|super(?:::super)*)::", text):
        root, end = m.group(1), m.end()
        if root == "crate":
            base = []
        else:
            n = root.count("super")
            inner = test_at != -1 and m.start() > test_at  # `super` of a `mod tests`
            n -= 1 if inner else 0
            base = me[:len(me) - n] if n > 0 else list(me)
        if end < len(text) and text[end] == "{":
            paths = group_paths(text, end)
        else:
            pm = re.match(rf"{IDENT}(?:::{IDENT})*", text[end:])
            paths = [pm.group(0).split("::")] if pm else []
        for p in paths:
            if p and p[0] not in ("self", "*"):
                refs.append((base + p, text[m.start():m.start() + 60].split("\n")[0]))
    return refs


def sccs(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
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
            out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [c for c in out if len(c) > 1]


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "src")
    modules, files = set(), {}
    for root, _, names in os.walk(src):
        for n in names:
            if not n.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(root, n), src)
            if rel in ("main.rs", "lib.rs") or rel.startswith("cli" + os.sep):
                continue
            me = module_of(rel)
            modules.add(tuple(me))
            files[rel] = me
    top, sub = {}, {}
    for rel, me in sorted(files.items()):
        text = strip_comments(open(os.path.join(src, rel)).read())
        for target, snippet in references(text, me):
            a, b = me[0], target[0]
            if a != b and (b,) in modules:
                top.setdefault(a, {}).setdefault(b, f"{rel}: {snippet}")
            # sibling level: both below the same parent, neither the parent itself
            if len(me) >= 2 and len(target) >= 2 and me[0] == target[0] and tuple(target[:2]) in modules:
                x, y = "::".join(me[:2]), "::".join(target[:2])
                if x != y:
                    sub.setdefault(x, {}).setdefault(y, f"{rel}: {snippet}")
    found = 0
    for name, graph in (("top-level modules", top), ("sibling submodules", sub)):
        for comp in sccs(graph):
            found += 1
            print(f"cycle among {name}: {' <-> '.join(comp)}")
            for a in comp:
                for b, ex in sorted(graph.get(a, {}).items()):
                    if b in comp:
                        print(f"  {a} -> {b}   ({ex})")
    if not found:
        tops = {m[0] for m in modules}
        print(f"no import cycles among {len(tops)} top-level modules and {len(modules) - len(tops)} submodules")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
