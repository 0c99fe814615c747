"""The floors of the package, drawn from its own imports (docs/architecture.md).

A *room* is a top-level module of ``pipeline`` (``options.py``) or a subpackage
(``pipeline/sim``); an *arrow* A -> B is an import of B anywhere in A (at the top or inside
a function: a lazy import is a dependency too). A room's *floor* is one above the highest
room it imports; the ground floor imports no other room. The house is sound when the room
graph has no circle (then no arrow runs back up) and the compiled floor,
``pipeline/core``, imports nothing of the package but itself.

    .venv/bin/python scripts/architecture.py            # rewrite docs/architecture.md
    .venv/bin/python scripts/architecture.py --check    # exit 1 if it is out of date or unsound
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "pipeline"
DOC = REPO / "docs" / "architecture.md"
BEGIN, END = "<!-- floors:start -->", "<!-- floors:end -->"


def room_of(module: str) -> str | None:
    """The room of a dotted module name inside the package (None outside it)."""
    parts = module.split(".")
    if parts[0] != "pipeline":
        return None
    if len(parts) == 1:
        return "pipeline/__init__"
    return f"pipeline/{parts[1]}"  # a subpackage or a top-level module alike


def module_name(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path) -> set[str]:
    """Dotted names of the modules a file imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    me = module_name(path).split(".")
    pkg = me if path.name == "__init__.py" else me[:-1]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[:len(pkg) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            for a in node.names:  # "from . import parts": a module of the package
                out.add(f"{mod}.{a.name}")
    return out


def graph() -> dict[str, set[str]]:
    """room -> the rooms it imports."""
    g: dict[str, set[str]] = defaultdict(set)
    for f in sorted(PKG.rglob("*.py")):
        if f.name == "__init__.py" and f.parent != PKG and not f.read_text().strip():
            continue  # a folder of data files (pipeline/schemas), not a room of code
        src = room_of(module_name(f))
        g[src]  # a room even when it imports nothing
        for m in imports(f):
            dst = room_of(m)
            if (dst and dst != src and (REPO / (dst + ".py")).exists()) or (
                    dst and dst != src and (REPO / dst).is_dir()):
                g[src].add(dst)
    return g


def circles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one room (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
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

    sys.setrecursionlimit(10000)
    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def floors(g: dict[str, set[str]]) -> dict[str, int]:
    memo: dict[str, int] = {}

    def f(v, seen=()):
        if v in memo:
            return memo[v]
        if v in seen:
            return 1
        memo[v] = 1 + max((f(w, (*seen, v)) for w in g[v]), default=0)
        return memo[v]

    for v in g:
        f(v)
    return memo


def problems(g: dict[str, set[str]]) -> list[str]:
    out = [f"circle: {' <-> '.join(c)}" for c in circles(g)]
    out += [f"the compiled floor imports {d}" for d in sorted(g.get("pipeline/core", ()))]
    for a, b in (("pipeline/fit", "pipeline/sim"), ("pipeline/sim", "pipeline/fit")):
        if b in g.get(a, ()):
            out.append(f"{a} imports {b}")
    return out


def lines(path: Path) -> int:
    files = [path] if path.is_file() else sorted(path.rglob("*.py"))
    return sum(len(p.read_text().splitlines()) for p in files)


def render(g: dict[str, set[str]]) -> str:
    fl = floors(g)
    top = max(fl.values())
    rows = ["| floor | room | lines | imports |", "|---|---|---|---|"]
    for k in range(top, 0, -1):
        for r in sorted(v for v in fl if fl[v] == k):
            p = REPO / (r + ".py") if (REPO / (r + ".py")).exists() else REPO / r
            deps = ", ".join(sorted(d.removeprefix("pipeline/") for d in g[r])) or "—"
            rows.append(f"| {k} | `{r.removeprefix('pipeline/')}` | {lines(p)} | {deps} |")
    mer = ["```mermaid", "flowchart TB"]
    for k in range(top, 0, -1):
        mer.append(f"    subgraph floor{k}[floor {k}]")
        mer += [f"        {r.replace('/', '_')}[{r.removeprefix('pipeline/')}]"
                for r in sorted(v for v in fl if fl[v] == k)]
        mer.append("    end")
    for a in sorted(g):
        for b in sorted(g[a]):
            if fl[a] - fl[b] == 1:  # the arrows to the floor right below (the rest is implied)
                mer.append(f"    {a.replace('/', '_')} --> {b.replace('/', '_')}")
    mer.append("```")
    bad = problems(g)
    verdict = ("No circle, no arrow back up, the compiled floor imports nothing above it, "
               "fit and sim do not import each other." if not bad else
               "**Problems:** " + "; ".join(bad))
    return "\n".join([BEGIN, *rows, "", *mer, "", verdict, END])


def _shape(doc: str) -> str:
    """The drawing without its line counts (the rooms, floors and imports are what the
    check holds the document to; a count changes with every edit)."""
    return re.sub(r"^(\| \d+ \| `[^`]+` \| )\d+( \|)", r"\1#\2", doc, flags=re.M)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    g = graph()
    new = render(g)
    text = DOC.read_text()
    i, j = text.index(BEGIN), text.index(END) + len(END)
    out = text[:i] + new + text[j:]
    if a.check:
        bad = problems(g)
        if bad or _shape(out) != _shape(text):
            print("\n".join(bad) or "docs/architecture.md is out of date: run "
                  "scripts/architecture.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
