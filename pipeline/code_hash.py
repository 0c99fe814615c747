"""The code one stage runs, and its hash: each Snakemake rule's ``code`` parameter.

A rule runs ``python -m pipeline <command>``: the command line (pipeline/__main__.py, its
module-level imports), the function the command calls there (``_cmd_<command>``) with the
helpers of __main__ it calls, and every module of the package those import, directly or
through others (imports inside functions included: the stages import lazily). The hash
covers the files of that closure, every parent package's ``__init__.py`` (importing a module
runs them) and the package's YAML files (the option schemas). Editing the figures' code
then reruns the figures, not the ingest, fit and simulations.

The closure is read from the sources (``ast``), without importing them: about 0.1 s for
every command, computed once when the workflow starts.
"""

from __future__ import annotations

import ast
import hashlib
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent
"""The package's folder (``pipeline/``)."""


def module_file(name: str, root: Path = ROOT) -> Path | None:
    """The source file of module ``name`` (``pipeline.x.y``) under ``root``, or None for a
    module outside the package (numpy, the standard library) or one that does not exist."""
    parts = name.split(".")
    if parts[0] != root.name:
        return None
    base = root.joinpath(*parts[1:])
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    f = base.with_suffix(".py")
    return f if parts[1:] and f.is_file() else None


def _imported(nodes, name: str, is_package: bool, root: Path) -> set[str]:
    """The package's modules that the import statements among ``nodes`` (of module
    ``name``) name: ``from a import b`` names ``a`` and, when it is a module, ``a.b``."""
    out: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's package, one level up per extra dot
                pkg = name.split(".") if is_package else name.split(".")[:-1]
                pkg = pkg[:len(pkg) - (node.level - 1)]
                base = ".".join([*pkg, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if module_file(m, root) is not None}


@cache
def module_imports(name: str, root: Path = ROOT) -> frozenset[str]:
    """The package's modules that module ``name`` imports anywhere in its source."""
    path = module_file(name, root)
    tree = ast.parse(path.read_bytes(), filename=str(path))
    return frozenset(_imported(ast.walk(tree), name, path.name == "__init__.py", root))


def closure(entries: set[str], root: Path = ROOT) -> set[str]:
    """``entries`` and every package module they import, transitively, with their parent
    packages. The command line (``pipeline.__main__``) is kept but not followed: which of
    its imports a command runs is :func:`command_entries`'s business."""
    main = f"{root.name}.__main__"
    seen: set[str] = set()
    todo = list(entries)
    while todo:
        m = todo.pop()
        if m in seen or module_file(m, root) is None:
            continue
        seen.add(m)
        parts = m.split(".")
        todo += [".".join(parts[:k]) for k in range(1, len(parts))]
        if m != main:
            todo += module_imports(m, root)
    return seen


def command_entries(command: str, root: Path = ROOT) -> set[str]:
    """The modules ``python -m pipeline <command>`` starts from: __main__ with its
    module-level imports, and what the command's function and the helpers of __main__ it
    calls import. The command's function is found through the parser (its ``func``
    default), so a new subcommand needs nothing here."""
    from pipeline.__main__ import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "stage")
    if command not in sub.choices:
        raise KeyError(f"no subcommand {command!r} of python -m pipeline "
                       f"(there are {sorted(sub.choices)})")
    func = sub.choices[command].get_default("func").__name__
    main = f"{root.name}.__main__"
    path = module_file(main, root)
    tree = ast.parse(path.read_bytes(), filename=str(path))
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    entries = {main} | _imported(tree.body, main, False, root)
    done: set[str] = set()
    todo = [func]
    while todo:
        f = todo.pop()
        if f in done or f not in functions:
            continue
        done.add(f)
        body = list(ast.walk(functions[f]))
        entries |= _imported(body, main, False, root)
        todo += [n.func.id for n in body
                 if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)]
    return entries


def files_hash(files, root: Path = ROOT) -> str:
    """SHA-256 (16 hex digits) of the files (paths relative to ``root`` and contents) and
    of the package's YAML files."""
    h = hashlib.sha256()
    for p in sorted({*files, *root.rglob("*.yaml")}):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


@cache
def command_code_hash(command: str, root: Path = ROOT) -> str:
    """The hash of the code ``python -m pipeline <command>`` runs (module docstring)."""
    mods = closure(command_entries(command, root), root)
    return files_hash([module_file(m, root) for m in mods], root)
