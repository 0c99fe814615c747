"""Every public function and class of the package says what it is (issue 23, the
documentation habit): a module-level name without a leading underscore has a docstring.
A floor, not numpydoc everywhere; docs/architecture.md says where the parts live."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "pipeline"


def _undocumented(root: Path) -> list[str]:
    out = []
    for p in sorted(root.rglob("*.py")):
        for n in ast.parse(p.read_text()).body:
            if (isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
                    and not n.name.startswith("_") and not ast.get_docstring(n)):
                out.append(f"{p.relative_to(root.parent)}:{n.lineno} {n.name}")
    return out


def test_every_public_function_and_class_has_a_docstring():
    missing = _undocumented(PACKAGE)
    assert not missing, "without a docstring: " + ", ".join(missing)


def test_the_check_sees_a_missing_docstring(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text('def f():\n    """Said."""\n\n\ndef g():\n    pass\n\n\n'
                              "class C:\n    pass\n\n\ndef _private():\n    pass\n")
    assert _undocumented(pkg) == ["pkg/m.py:5 g", "pkg/m.py:9 C"]
