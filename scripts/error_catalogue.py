"""Run the bad-input corpus and write the table of cases and messages into docs/errors.md.

    .venv/bin/python scripts/error_catalogue.py          # print the table
    .venv/bin/python scripts/error_catalogue.py --write  # replace it in docs/errors.md
    .venv/bin/python scripts/error_catalogue.py --safety # the input-safety table (below)
    .venv/bin/python scripts/error_catalogue.py --any --write  # round two (issue 26)

The cases are those of tests/test_bad_input_corpus.py (one definition); each is
built in a temporary folder and run through the same stage functions (ingest, the
fit, or ``load_config`` for the ``config`` cases), and the message it gives is
recorded verbatim, with the temporary dataset folder shown as a relative path. With
``--any``, the cases of tests/test_any_dataset.py (issue 26: any dataset, round two) go
into their own table, by class.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "errors.md"
BEGIN, END = "<!-- corpus:begin -->", "<!-- corpus:end -->"
SAFETY = REPO / "test-artifacts" / "refusal_budget.json"
S_BEGIN, S_END = "<!-- safety:begin -->", "<!-- safety:end -->"
A_BEGIN, A_END = "<!-- any:begin -->", "<!-- any:end -->"
CLASSES = {1: "a vehicle that cannot exist", 2: "modal files that disagree",
           3: "a history that has not converged", 4: "outside the aerodynamic table",
           5: "refused at planning", 7: "the input to fix"}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def catalogue() -> list[tuple[str, str, str, str]]:
    sys.path.insert(0, str(REPO / "tests"))
    import test_bad_input_corpus as corpus

    rows = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        bases = {False: corpus._private_copy(d / "full" / "reference", None),
                 True: corpus._private_copy(d / "trimmed" / "reference",
                                            corpus.KEEP_CONDITIONS)}
        for i, case in enumerate(corpus.CASES):
            work = d / f"case{i:02d}"
            root, _ = corpus.make_variant(case, bases[corpus.trimmed(case)], work)
            err, _ = corpus.run_stage(case, root, work)
            msg = str(err).replace(f"{root}/", "").replace(str(root), "<dataset>")
            msg = msg.replace(str(work), "<tmp>")
            rows.append((case.id, case.what, case.stage, msg))
    return rows


def any_catalogue() -> list[tuple[str, str, str, str, str]]:
    """(class, case, what, stage, message) of tests/test_any_dataset.py's corpus."""
    sys.path.insert(0, str(REPO / "tests"))
    import test_any_dataset as corpus

    rows = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for i, case in enumerate(corpus.CORPUS):
            work = d / f"case{i:02d}"
            work.mkdir()
            err, root, _ = case.run(work)
            msg = str(err)
            for r in {root, corpus._DRAWN.get("root")} - {None}:
                msg = msg.replace(f"{r}/", "").replace(str(r), "<dataset>")
            msg = msg.replace(str(work), "<tmp>")
            rows.append((f"{case.klass}. {CLASSES[case.klass]}", case.id, case.what,
                         case.stage, msg))
    return rows


def any_table(rows) -> str:
    out = ["| class | case | what is broken | fails at | message |", "|---|---|---|---|---|"]
    out += [f"| {k} | `{cid}` | {_cell(what)} | {stage} | `{_cell(msg)}` |"
            for k, cid, what, stage, msg in rows]
    return "\n".join(out)


def table(rows) -> str:
    out = ["| case | what is broken | fails at | message |", "|---|---|---|---|"]
    out += [f"| `{cid}` | {_cell(what)} | {stage} | `{_cell(msg)}` |"
            for cid, what, stage, msg in rows]
    return "\n".join(out)


def safety_table() -> str:
    """The input-safety refusals with the time and memory measured by the last run of
    tests/test_untrusted_input.py (which writes test-artifacts/refusal_budget.json)."""
    import json

    rows = json.loads(SAFETY.read_text())
    out = ["| case | what | time (s) | peak memory (MiB) | message |", "|---|---|---|---|---|"]
    out += [f"| `{cid}` | {_cell(r['what'])} | {r['seconds']:.2f} | {r['peak_MiB']} | "
            f"`{_cell(r['message'])}` |" for cid, r in rows.items()]
    return "\n".join(out)


def _replace(begin: str, end: str, t: str) -> int:
    text = DOC.read_text()
    new, n = re.subn(re.escape(begin) + r".*?" + re.escape(end),
                     lambda _: f"{begin}\n{t}\n{end}", text, flags=re.S)
    if n != 1:
        print(f"{DOC}: markers {begin} ... {end} not found", file=sys.stderr)
        return 1
    DOC.write_text(new)
    print(f"wrote {len(t.splitlines()) - 2} cases into {DOC}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"replace the table in {DOC}")
    ap.add_argument("--safety", action="store_true",
                    help=f"replace the input-safety table in {DOC} from {SAFETY} (run "
                         "tests/test_untrusted_input.py first)")
    ap.add_argument("--any", action="store_true",
                    help="the round-two table (tests/test_any_dataset.py) instead")
    a = ap.parse_args()
    if a.safety:
        return _replace(S_BEGIN, S_END, safety_table())
    if a.any:
        t = any_table(any_catalogue())
        return _replace(A_BEGIN, A_END, t) if a.write else print(t) or 0
    t = table(catalogue())
    if not a.write:
        print(t)
        return 0
    return _replace(BEGIN, END, t)


if __name__ == "__main__":
    sys.exit(main())
