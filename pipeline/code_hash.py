"""The code one stage runs, and its hash: each Snakemake rule's ``code`` parameter.

A rule runs ``python -m pipeline <command>``: the command line (pipeline/__main__.py, its
module-level imports), the function the command calls there (``_cmd_<command>``) with the
helpers of __main__ it calls, and every module of the package those import, directly or
through others (imports inside functions included: the stages import lazily). The hash
covers the files of that closure, every parent package's ``__init__.py`` (importing a module
runs them) and the package's YAML files (the option schemas). Editing the figures' code
then reruns the figures, not the ingest, fit and simulations.

The closure is read from the sources without importing them (their import lines; the
command line's functions parsed with ``ast``): about 0.3 s for every command together,
computed once when the workflow starts.
"""

from __future__ import annotations

import ast
import hashlib
import re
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
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_bytes(), filename=str(path))


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n]*)", re.M)


def _names(text: str) -> list[str]:
    """The imported names of an import list (``a as b, c`` or a parenthesised one, comments
    and aliases dropped)."""
    text = re.sub(r"#[^\n]*", "", text).replace("(", " ").replace(")", " ")
    words = (part.split() for part in text.replace("\\", " ").split(","))
    return [w[0] for w in words if w and re.fullmatch(r"[\w.]+", w[0])]


def scanned_imports(text: str) -> list[ast.stmt]:
    """The import statements of a module's source, found line by line (a regular
    expression, 20 times faster than parsing it): every ``import`` and ``from ... import``
    at the start of a line, at any indentation. A line of a docstring that reads like an
    import counts too, which can only add a module to a hash, never leave one out
    (tests/test_code_hash.py checks every module against the parsed source)."""
    out: list[ast.stmt] = []
    for m in _FROM.finditer(text):
        out.append(ast.ImportFrom(module=m.group(2) or None, level=len(m.group(1)),
                                  names=[ast.alias(name=n) for n in _names(m.group(3))]))
    for m in _IMPORT.finditer(text):
        out.append(ast.Import(names=[ast.alias(name=n) for n in _names(m.group(1))]))
    return out


@cache
def module_imports(name: str, root: Path = ROOT) -> frozenset[str]:
    """The package's modules that module ``name`` imports anywhere in its source."""
    path = module_file(name, root)
    nodes = scanned_imports(path.read_text(encoding="utf-8"))
    return frozenset(_imported(nodes, name, path.name == "__init__.py", root))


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


@cache
def _command_functions() -> dict[str, str]:
    """Subcommand -> the name of the function of pipeline/__main__.py it calls."""
    from pipeline.__main__ import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "stage")
    return {c: p.get_default("func").__name__ for c, p in sub.choices.items()}


def command_entries(command: str, root: Path = ROOT) -> set[str]:
    """The modules ``python -m pipeline <command>`` starts from: __main__ with its
    module-level imports, and what the command's function and the helpers of __main__ it
    calls import. The command's function is found through the parser (its ``func``
    default), so a new subcommand needs nothing here."""
    functions = _command_functions()
    if command not in functions:
        raise KeyError(f"no subcommand {command!r} of python -m pipeline "
                       f"(there are {sorted(functions)})")
    func = functions[command]
    main = f"{root.name}.__main__"
    tree = _tree(module_file(main, root))
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    entries = {main} | _imported(tree.body, main, False, root)
    done: set[str] = set()
    todo = [func]
    while todo:
        f = todo.pop()
        if f in done or f not in functions:
            continue
        done.add(f)
        body = list(ast.walk(functions[f]))  # calls too: the helpers of __main__ it uses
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
