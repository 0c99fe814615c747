"""Each rule's code parameter is the hash of the code its command runs
(pipeline/code_hash.py): an edit reruns the stages that run the edited module, not every
stage. Checked on copies of the package, edited."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

from pipeline import code_hash as ch
from pipeline.__main__ import build_parser

COMMANDS = sorted(next(a for a in build_parser()._actions if a.dest == "stage").choices)
UPSTREAM = {"ingest", "fit-aero", "fit-modal", "sim", "warm-cache"}


def _hashes(root: Path) -> dict[str, str]:
    return {c: ch.files_hash([ch.module_file(m, root)
                              for m in ch.closure(ch.command_entries(c, root), root)], root)
            for c in COMMANDS}


def _edited(tmp: Path, name: str, rel: str, text: str = "\n# an edit\n") -> Path:
    """A copy of the package with ``text`` appended to ``rel`` (a path inside it)."""
    root = tmp / name / "pipeline"
    shutil.copytree(ch.ROOT, root, ignore=shutil.ignore_patterns("__pycache__"))
    with open(root / rel, "a") as f:
        f.write(text)
    return root


@pytest.fixture(scope="module")
def before(tmp_path_factory):
    return _hashes(_edited(tmp_path_factory.mktemp("code"), "same", "__init__.py", ""))


def _changed(before: dict, after: dict) -> set[str]:
    return {c for c in COMMANDS if before[c] != after[c]}


def test_the_hash_is_the_copys_own(before):
    """An unedited copy hashes as the package itself (paths relative to the package)."""
    assert before == {c: ch.command_code_hash(c) for c in COMMANDS}
    assert len(set(before.values())) > 5  # the commands run different code


def test_editing_the_figures_reruns_the_figures_only(before, tmp_path):
    after = _hashes(_edited(tmp_path, "fig", "figures/stage.py"))
    assert _changed(before, after) == {"figures"}


def test_editing_a_shared_plotting_module_reruns_what_plots_with_it(before, tmp_path):
    """pipeline/figures/results.py is imported by the figures and by the analysis's
    figures: both rerun, nothing upstream."""
    changed = _changed(before, _hashes(_edited(tmp_path, "res", "figures/results.py")))
    assert "figures" in changed and "analysis-report" in changed
    assert not changed & UPSTREAM


def test_editing_the_simulation_loop_reruns_what_simulates(before, tmp_path):
    changed = _changed(before, _hashes(_edited(tmp_path, "loop", "sim/loop.py")))
    assert {"sim", "warm-cache", "ensembles", "roa", "sweep-chunk", "analysis"} <= changed
    assert not changed & {"ingest", "fit-aero", "fit-modal", "figures", "report-tables"}


def test_a_module_imported_inside_a_function_counts(before, tmp_path):
    """The stages import lazily (inside functions): pipeline/ingest/mapdl.py (the .rst
    reader) is imported only inside a function of pipeline/ingest/stage.py, and an edit to
    it still reruns the ingest (and what compares datasets), not the figures."""
    assert "pipeline.ingest.mapdl" not in ch._imported(
        ast.parse((ch.ROOT / "ingest" / "stage.py").read_text()).body,
        "pipeline.ingest.stage", False, ch.ROOT)  # not a module-level import
    changed = _changed(before, _hashes(_edited(tmp_path, "mapdl", "ingest/mapdl.py")))
    assert "ingest" in changed and "figures" not in changed


def test_the_command_line_and_the_schemas_rerun_everything(before, tmp_path):
    for name, rel in (("main", "__main__.py"), ("init", "__init__.py")):
        assert _changed(before, _hashes(_edited(tmp_path, name, rel))) == set(COMMANDS), rel
    schema = next((ch.ROOT / "schemas").glob("*.yaml")).relative_to(ch.ROOT)
    after = _hashes(_edited(tmp_path, "schema", str(schema), "\n# an edit\n"))
    assert _changed(before, after) == set(COMMANDS)


def test_an_unknown_command_is_refused():
    with pytest.raises(KeyError, match="no subcommand 'fgures'"):
        ch.command_entries("fgures")


def test_every_rule_hashes_the_command_it_runs():
    """Each rule's ``code=code("<command>")`` names the command its shell runs (a rule
    hashing another command's code would not rerun when its own code changes)."""
    import re

    from conftest import REPO

    seen = 0
    for smk in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        for body in re.split(r"\n\s*rule\b", smk.read_text()):
            runs = re.findall(r"python -m pipeline --log \{log:q\} ([\w-]+)", body)
            hashed = re.findall(r"code=code\(\"([\w-]+)\"\)", body)
            assert len(runs) == len(hashed) <= 1, (smk.name, runs, hashed)
            if runs:
                assert runs == hashed, (smk.name, runs, hashed)
                assert runs[0] in COMMANDS
                seen += 1
    assert seen >= 17  # every stage rule


def test_the_import_scan_finds_every_import_the_parser_finds():
    """module_imports reads import lines with a regular expression (fast); for every module
    of the package it finds at least what Python's parser finds (more only from a docstring
    line that reads like an import: harmless, a module more in a hash)."""
    for f in sorted(ch.ROOT.rglob("*.py")):
        name = ".".join(f.relative_to(ch.ROOT.parent).with_suffix("").parts)
        name = name.removesuffix(".__init__")
        parsed = ch._imported(ast.walk(ast.parse(f.read_bytes())), name,
                              f.name == "__init__.py", ch.ROOT)
        assert parsed <= ch.module_imports(name), (name, parsed - ch.module_imports(name))


def test_the_import_scan_reads_every_form_of_import():
    text = ("import os\nimport pipeline.io as pio, pipeline.errors\n"
            "from . import config\nfrom ..sim import (\n    loop,  # the loop\n    plant,\n)\n"
            "def f():\n    from .fit.stage import run_aero as r\n")
    got = [(type(n).__name__, getattr(n, "module", None), getattr(n, "level", 0),
            [a.name for a in n.names]) for n in ch.scanned_imports(text)]
    assert sorted(got, key=str) == sorted([
        ("ImportFrom", None, 1, ["config"]), ("ImportFrom", "sim", 2, ["loop", "plant"]),
        ("ImportFrom", "fit.stage", 1, ["run_aero"]), ("Import", None, 0, ["os"]),
        ("Import", None, 0, ["pipeline.io", "pipeline.errors"])], key=str)
