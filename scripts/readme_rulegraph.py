"""Regenerate the README's stage diagram from ``snakemake --rulegraph mermaid-js``.

    .venv/bin/python scripts/readme_rulegraph.py          # rewrite README.md's block
    .venv/bin/python scripts/readme_rulegraph.py --check  # exit 1 if it is out of date
    .venv/bin/python scripts/readme_rulegraph.py --check --configfile other.yaml

The block sits between ``<!-- rulegraph:start -->`` and ``<!-- rulegraph:end -->``;
a test runs ``--check`` so the diagram cannot drift from the workflow. The graph is the
workflow's with the shipped datasets (``--config datasets=[reference,skyship_b,lowalt_a]``), and
the per-dataset analysis rules (``analysis_<dataset>``) are drawn as one, so a dataset a
user adds to config.yaml changes neither.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
START, END = "<!-- rulegraph:start -->", "<!-- rulegraph:end -->"
SHIPPED = ("reference", "skyship_b", "lowalt_a")
"""The datasets the README's diagram is drawn with."""


def _rule(name: str) -> str:
    """A rule's name in the diagram: one node for the per-dataset analysis rules."""
    return "analysis_dataset" if name.startswith("analysis_") and name != "analysis_report" \
        else name


def mermaid(configfile: str | None = None) -> str:
    snakemake = Path(sys.executable).with_name("snakemake")
    extra = ["--configfile", configfile] if configfile else []
    out = subprocess.run([str(snakemake), "--rulegraph", "mermaid-js", "--quiet", *extra,
                          "--config",
                          f"datasets=[{','.join(SHIPPED)}]", "--", "all"],
                         cwd=REPO, capture_output=True, text=True, check=True, timeout=120)
    lines = [ln.strip() for ln in out.stdout.splitlines()]
    nodes = {}
    edges = []
    for ln in lines:
        if ln.startswith("id") and "[" in ln and "-->" not in ln:
            k, name = ln.split("[", 1)
            nodes[k] = _rule(name.rstrip("]"))
        elif "-->" in ln:
            a, b = (s.strip() for s in ln.split("-->"))
            edges.append((a, b))
    # the 'all' target adds an edge from every final rule: leave it out of the picture
    keep = sorted({(nodes[a], nodes[b]) for a, b in edges if nodes[b] != "all"})
    body = "\n".join(f"    {a} --> {b}" for a, b in keep)
    return f"{START}\n```mermaid\nflowchart LR\n{body}\n```\n{END}"


def main() -> int:
    readme = REPO / "README.md"
    text = readme.read_text()
    if START not in text or END not in text:
        print(f"{readme}: no {START} ... {END} block", file=sys.stderr)
        return 1
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    cfg = sys.argv[sys.argv.index("--configfile") + 1] if "--configfile" in sys.argv else None
    new = head + mermaid(cfg) + tail
    if "--check" in sys.argv:
        if new != text:
            print("README.md's rule graph is out of date: run scripts/readme_rulegraph.py",
                  file=sys.stderr)
            return 1
        return 0
    readme.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
