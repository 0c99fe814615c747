"""Dataset manifests: loading, validation and path resolution.

A dataset is a folder with a ``manifest.yaml`` (docs/dataset_format.md). The
manifest is loaded with ``yaml.safe_load`` semantics, validated against
``pipeline/schemas/manifest.schema.yaml`` and then checked for what a schema
cannot say: every number is finite (YAML reads ``.nan``, ``.inf`` and
``1.0e+400`` as numbers a JSON schema's ranges let through), every referenced
file exists and lies inside the folder, no condition or mode is listed twice,
and no two entries map to one thing: two conditions to one report file (or
to two copies of one, by SHA-256), a monitor file to another condition's
report, two coefficients or two monitors to one column. Errors name the
manifest, the line and the key (both keys and lines for a shared file).

Legitimately shared: ``frequencies_file`` and ``participation_file`` may be one
table (the participation table has a frequency column); one condition's
``file`` and ``monitor_file`` may be one report file holding both report
definitions; mode-shape exports may share a file only when it is zero at every
node (checked at ingest, which parses them).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any

import jsonschema
import yaml

from .errors import InputError, quote
from .safety import (
    check_regular,
    inside,
    limit,
    limit_hint,
    not_regular,
    read_regular,
    sha256_regular,
    utf16_note,
)

MANIFEST_NAME = "manifest.yaml"


def load_yaml_with_lines(path: Path, scalars: dict | None = None, untrusted: bool = False
                         ) -> tuple[Any, dict[tuple, int]]:
    """Load YAML safely and map each key path to its 1-based line number.

    Parameters
    ----------
    path : Path
    scalars : dict, optional
        Filled with the source text of each scalar value, by key path (``.NaN``,
        ``1.0e+400``), for messages.
    untrusted : bool
        A dataset's manifest (issue 19): the file must be a regular file within
        ``manifest_bytes``, and one pass over its YAML events, before any document is
        built, refuses aliases and anchors, more than ``manifest_nodes`` values, a
        nesting deeper than ``manifest_depth``, a value longer than
        ``manifest_scalar_chars`` and more entries than ``conditions`` or ``modes``
        (pipeline.safety.LIMITS), each naming the line.

    Returns
    -------
    data : object
        The document, as ``yaml.safe_load`` would give it.
    lines : dict
        ``{("aero", "conditions", 3, "file"): 57, ...}``.
    """
    if untrusted:
        try:
            raw = read_regular(path, "dataset manifest (manifest.yaml)", "manifest_bytes")
        except InputError as exc:
            if exc.message.startswith("not found"):
                raise InputError("file not found", path,
                                 hint="a dataset folder needs a manifest.yaml") from None
            raise
    else:
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            raise InputError("file not found", path,
                             hint="a dataset folder needs a manifest.yaml") from None
        except IsADirectoryError:
            raise InputError("expected a YAML file, found a directory", path) from None
    note = utf16_note(raw)
    if note:
        raise InputError(f"{note}; expected UTF-8 YAML", path, 1,
                         hint="save the manifest as UTF-8")
    if b"\x00" in raw:
        raise InputError("binary content (NUL byte); expected UTF-8 YAML text", path,
                         raw[: raw.index(b"\x00")].count(b"\n") + 1)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})",
                         path, raw[: exc.start].count(b"\n") + 1,
                         hint="save the manifest as UTF-8") from None
    del raw
    loader_cls = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available
    anchor = _prescan(text, path, loader_cls) if untrusted else None
    loader = loader_cls(text)
    try:  # one parse: the node tree (for the lines), then the document built from it
        node = loader.get_single_node()
        data = None if node is None else loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, path) from None
    finally:
        loader.dispose()
    if anchor is not None:  # after the parse, which names a duplicate anchor in full
        name, line = anchor
        raise InputError(f"YAML anchor &{quote(name, 40)[1:-1]}: anchors and aliases are "
                         "refused in a manifest (an alias repeats the anchored value; a "
                         "few lines of them can expand to billions of values); expected plain "
                         "values", path, line, hint="write the value out where it is needed")
    lines: dict[tuple, int] = {}
    visited: set[int] = set()  # an alias repeats a node (and may make a cycle)

    def walk(n: yaml.Node | None, key: tuple) -> None:
        if n is None or id(n) in visited:
            return
        visited.add(id(n))
        lines[key] = n.start_mark.line + 1
        if scalars is not None and isinstance(n, yaml.ScalarNode):
            scalars[key] = n.value
        if isinstance(n, yaml.MappingNode):
            first: dict[str, int] = {}
            for k, v in n.value:
                if isinstance(k, yaml.ScalarNode) and k.value in first:
                    # safe_load would silently keep the last one
                    raise InputError(f"{_dotted(key + (k.value,))}: key {quote(k.value)} "
                                     f"appears twice in one mapping (first at line "
                                     f"{first[k.value]})", path, k.start_mark.line + 1,
                                     _dotted(key + (k.value,)))
                if isinstance(k, yaml.ScalarNode):
                    first[k.value] = k.start_mark.line + 1
                lines[key + (k.value,)] = k.start_mark.line + 1
                walk(v, key + (k.value,))
                lines[key + (k.value,)] = k.start_mark.line + 1
        elif isinstance(n, yaml.SequenceNode):
            for i, v in enumerate(n.value):
                walk(v, key + (i,))

    walk(node, ())
    return data, lines


def _yaml_error(exc: yaml.YAMLError, path: Path) -> InputError:
    """The loader's whole explanation, as one message: its context (with its place), the
    problem and the note of a ``MarkedYAMLError`` (a duplicate anchor reads "found
    duplicate anchor 'a'; first occurrence at line 3, column 4; second occurrence"), each
    cut to a bounded length; the line is the problem's."""
    mark = getattr(exc, "problem_mark", None)
    line = None if mark is None else mark.line + 1
    parts = []
    context, cmark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    if context:
        where = ""
        if cmark is not None and (mark is None or (cmark.line, cmark.column) !=
                                  (mark.line, mark.column)):
            where = f" at line {cmark.line + 1}, column {cmark.column + 1}"
        parts.append(_cut(context) + where)
    problem = getattr(exc, "problem", None)
    if problem:
        where = "" if mark is None else f" (line {mark.line + 1}, column {mark.column + 1})"
        parts.append(_cut(problem) + (where if context else ""))
    note = getattr(exc, "note", None)
    if note:
        parts.append(_cut(note))
    if not parts:
        parts.append(_cut(str(exc)))
    hint = None
    if isinstance(exc, yaml.constructor.ConstructorError) and "python" in str(exc):
        hint = ("tags that build Python objects are refused: the manifest is loaded with "
                "YAML's safe loader; write plain values")
    return InputError(f"invalid YAML: {'; '.join(parts)}", path, line, hint=hint)


def _key_text(key: tuple, n: int = 100) -> str:
    """A key path for a message, cut to ``n`` characters (a list nested 1000 deep)."""
    text = _dotted(key)
    return text if len(text) <= n else f"{text[:n]}..."


def _cut(text: str, n: int = 300) -> str:
    return text if len(text) <= n else f"{text[:n]}... ({len(text)} characters)"


_COUNTED = {("aero", "conditions"): "conditions", ("structure", "modes"): "modes"}
"""The manifest's lists whose length is limited (pipeline.safety.LIMITS)."""


def _prescan(text: str, path: Path, loader_cls: type) -> tuple[str, int] | None:
    """One pass over the manifest's YAML events, before any document is built.

    Refuses (InputError naming the line) an alias, more than ``manifest_nodes`` values, a
    nesting deeper than ``manifest_depth``, a scalar longer than
    ``manifest_scalar_chars``, and a list ``aero.conditions`` or ``structure.modes``
    longer than its limit: libyaml emits the events one at a time, so this pass holds
    no more than the current path, and a refusal comes as soon as a limit is passed
    (a manifest of 100,000 conditions is refused at the 10,001st). Returns the first
    anchor (its name and line), refused by the caller after the parse (which reports a
    duplicate anchor with the loader's own explanation), or None.
    """
    max_nodes, max_depth = limit("manifest_nodes"), limit("manifest_depth")
    max_chars = limit("manifest_scalar_chars")
    counted = {k: limit(v) for k, v in _COUNTED.items()}
    anchors: dict[str, int] = {}
    first_anchor = None
    # one frame per open collection: [is_mapping, path, next index or current key,
    # expecting a key, limit of its length or None]
    stack: list[list] = []
    nodes = 0
    loader = loader_cls(text)
    try:
        while True:
            ev = loader.get_event()
            if ev is None or isinstance(ev, yaml.StreamEndEvent):
                break
            if isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                stack.pop()
                if stack and stack[-1][0]:
                    stack[-1][3] = True  # the value is complete: a key comes next
                continue
            if not isinstance(ev, yaml.NodeEvent):
                continue
            line = ev.start_mark.line + 1
            nodes += 1
            key: tuple = ()
            is_key = False
            if stack:
                top = stack[-1]
                if top[0]:  # in a mapping
                    if top[3]:
                        is_key = True
                        top[2] = ev.value if isinstance(ev, yaml.ScalarEvent) else "?"
                        top[3] = False
                        key = top[1]
                    else:
                        key = top[1] + (top[2],)
                        if not isinstance(ev, yaml.CollectionStartEvent):
                            top[3] = True
                else:
                    key = top[1] + (top[2],)
                    top[2] += 1
                    if top[4] is not None and top[2] > top[4]:
                        name = _COUNTED[top[1]]
                        raise InputError(f"{_dotted(top[1])}: more than {top[4]} entries (entry "
                                         f"{top[2]} is at line {line}); expected at most "
                                         f"{top[4]} {name}", path, line, _dotted(top[1]),
                                         hint=limit_hint(name))
            if isinstance(ev, yaml.AliasEvent):
                name = ev.anchor or ""
                at = f" (anchored at line {anchors[name]})" if name in anchors else ""
                raise InputError(f"YAML alias *{quote(name, 40)[1:-1]}{at}: anchors and "
                                 "aliases are refused in a manifest (an alias repeats the "
                                 "anchored value; a few lines of them can expand to billions "
                                 "of values, or refer to themselves); expected plain values",
                                 path, line, _dotted(key) if key else None,
                                 hint="write the value out where it is needed")
            if nodes > max_nodes:
                raise InputError(f"more than {max_nodes} YAML values (scalars, lists and "
                                 f"mappings, keys included); expected at most {max_nodes}",
                                 path, line, hint=limit_hint("manifest_nodes"))
            if ev.anchor is not None:
                anchors.setdefault(ev.anchor, line)
                first_anchor = first_anchor or (ev.anchor, line)
            if isinstance(ev, yaml.ScalarEvent) and len(ev.value) > max_chars:
                what = "key" if is_key else "value"
                raise InputError(f"{_key_text(key)}: the {what} {quote(ev.value, 40)} is too "
                                 f"long; expected at most {max_chars} characters", path, line,
                                 _key_text(key) if key else None,
                                 hint=limit_hint("manifest_scalar_chars"))
            if isinstance(ev, yaml.CollectionStartEvent):
                if len(stack) + 1 > max_depth:
                    raise InputError(f"{_key_text(key)}: nested more than {max_depth} levels "
                                     f"deep; expected at most {max_depth} levels", path, line,
                                     _key_text(key) if key else None,
                                     hint=limit_hint("manifest_depth"))
                mapping = isinstance(ev, yaml.MappingStartEvent)
                path_of = key if not is_key else key + ("?",)
                cap = None if mapping else counted.get(path_of)
                stack.append([mapping, path_of, None if mapping else 0, True, cap])
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, path) from None
    finally:
        loader.dispose()
    return first_anchor


def non_finite(obj: Any, key: tuple = (), strings: bool = False
               ) -> tuple[tuple, Any, str] | None:
    """The first number in a loaded YAML/JSON document that is not finite.

    NaN and infinities (YAML's ``.nan``, ``.inf``, ``-.inf``, and ``1.0e+400``,
    which overflows), and integers too large for a double (``float()`` of them
    overflows). Mapping keys are checked too. Booleans are not numbers. With
    ``strings``, also a string value that ``float()`` reads as NaN or infinite
    (``"nan"``, ``"inf"``, ``"1e400"``): where a value is not typed (a sweep's list
    of values) a quoted number reaches ``float()``.

    Returns
    -------
    (key path, value, what) or None
        ``what`` is "NaN", "infinite", "too large for a floating-point number" or
        "a string that reads as NaN or infinity".
    """
    if isinstance(obj, bool):
        return None
    if isinstance(obj, str):
        if strings:
            try:
                v = float(obj)
            except ValueError:
                return None
            if not math.isfinite(v):
                return key, obj, "a string that reads as NaN or infinity"
        return None
    if isinstance(obj, float):
        if math.isnan(obj):
            return key, obj, "NaN"
        if math.isinf(obj):
            return key, obj, "infinite"
        return None
    if isinstance(obj, int):
        try:
            float(obj)
        except OverflowError:
            return key, obj, "too large for a floating-point number"
        return None
    if isinstance(obj, dict):
        for k, v in obj.items():
            hit = non_finite(k, key + (k,)) or non_finite(v, key + (k,), strings)
            if hit:
                return hit
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            hit = non_finite(v, key + (i,), strings)
            if hit:
                return hit
    return None


NON_FINITE_HINT = ("write a finite number: YAML reads .nan, .inf, -.inf and numbers beyond "
                   "1.8e308 such as 1.0e+400 as NaN or infinity, which schema ranges let through")


def non_finite_message(key: tuple, value: Any, what: str, token: str | None) -> str:
    """The message of a non-finite number at manifest key ``key``: the value as written
    (``token``, shortened), what it is, what was expected."""
    shown = repr(value) if isinstance(value, str) or token is None else token
    if len(shown) > 40:
        shown = shown[:20] + "..." + shown[-8:]
    return f"{_dotted(key)}: {shown} is not a finite number ({what}); expected a finite number"


def _schema() -> dict:
    text = resources.files("pipeline.schemas").joinpath("manifest.schema.yaml").read_text()
    return yaml.safe_load(text)


def _line_for(lines: dict[tuple, int], key: tuple) -> int | None:
    while key:
        if key in lines:
            return lines[key]
        key = key[:-1]
    return lines.get(())


def _dotted(key: tuple) -> str:
    out = ""
    for k in key:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out or "(top level)"


@dataclass(frozen=True)
class Manifest:
    """A validated dataset manifest.

    Attributes
    ----------
    root : Path
        The dataset folder.
    data : dict
        The manifest document (validated).
    lines : dict
        Key path to line number, for error messages.
    """

    root: Path
    data: dict
    lines: dict = field(repr=False, default_factory=dict)
    _resolved: dict = field(repr=False, compare=False, default_factory=dict)
    """rel -> resolved path, of the references checked so far (each is resolved once: a
    manifest of 10,000 conditions is checked in three passes)."""

    @property
    def path(self) -> Path:
        return self.root / MANIFEST_NAME

    @property
    def name(self) -> str:
        return self.data["name"]

    def resolve(self, rel: str, key: tuple = ()) -> Path:
        """Absolute path of a manifest-relative file; it must exist inside the folder."""
        hit = self._resolved.get(rel)
        if hit is None:
            if "" not in self._resolved:
                self._resolved[""] = self.root.resolve()
            hit = self._resolved[rel] = resolve_inside(
                self.root, rel, self.path, _line_for(self.lines, key), _dotted(key),
                self._resolved[""])
        return hit

    def line(self, key: tuple) -> int | None:
        return _line_for(self.lines, key)

    def referenced(self, part: str | None = None) -> dict[str, Path]:
        """The files the manifest references, by their manifest-relative name, each
        resolved (it must exist inside the folder): the Fluent reports and monitor files
        (``part="aero"``), the Mechanical exports (``part="structure"``), or both
        (``None``). The manifest itself is not included."""
        out: dict[str, Path] = {}
        if part in (None, "aero"):
            for i, c in enumerate(self.data["aero"]["conditions"]):
                for k in ("file", "monitor_file"):
                    if k in c:
                        out[c[k]] = self.resolve(c[k], ("aero", "conditions", i, k))
        if part in (None, "structure"):
            st = self.data["structure"]
            for k in ("frequencies_file", "participation_file", "rst_file"):
                if k in st:
                    out[st[k]] = self.resolve(st[k], ("structure", k))
            for i, m in enumerate(st.get("modes", [])):
                for d, f in m["files"].items():
                    out[f] = self.resolve(f, ("structure", "modes", i, "files", d))
        return out

    def raw_files(self) -> list[Path]:
        """Every file the manifest references (the raw inputs of ingest), manifest first."""
        return [self.path, *self.referenced().values()]


def resolve_inside(root: Path, rel: str, manifest: Path, line: int | None, key: str,
                   base: Path | None = None) -> Path:
    """Resolve ``rel`` against ``root``: it must stay inside the folder and be a regular
    file (not a directory, named pipe, device or socket; not a symbolic link loop or a
    dangling link). Nothing is opened."""
    shown = quote(rel)
    p = PurePosixPath(rel.replace("\\", "/"))
    if p.is_absolute() or Path(rel).is_absolute() or ".." in p.parts:
        raise InputError(f"{key} = {shown}: paths must be relative and stay inside the dataset "
                         "folder (no absolute paths, no '..')", manifest, line, key)
    full, why = inside(root, root / Path(*p.parts), base)
    if full is None:
        raise InputError(f"{key} = {shown} {why}; expected a file inside the dataset folder",
                         manifest, line, key)
    why = not_regular(root / Path(*p.parts))
    if why == "not found":
        raise InputError(f"{key} = {shown}: file not found in {root}", manifest, line, key,
                         hint="add the file or correct the manifest")
    if why is not None:
        raise InputError(f"{key} = {shown} is {why}; expected a regular file (an export)",
                         manifest, line, key, hint="a dataset folder holds regular files "
                                                   "only: replace it by the exported file")
    return full


def load_manifest(root: str | Path) -> Manifest:
    """Load, validate and check the manifest of the dataset folder ``root``.

    Raises
    ------
    InputError
        With the manifest path, the line and the key of the first problem.
    """
    root = Path(root)
    path = root / MANIFEST_NAME
    if not root.is_dir():
        raise InputError("dataset folder not found", root,
                         hint="data/raw/<dataset>/ must exist and hold manifest.yaml")
    if os.path.lexists(path):
        _, why = inside(root, path)
        if why is not None:
            raise InputError(f"{why.removeprefix('is ')}; expected the dataset's manifest, a "
                             "regular file inside the folder", path)
    scalars: dict[tuple, str] = {}
    data, lines = load_yaml_with_lines(path, scalars, untrusted=True)
    if not isinstance(data, dict):
        raise InputError("the manifest must be a YAML mapping", path, 1)
    try:
        bad = non_finite(data)
    except RecursionError:
        raise InputError("a YAML alias refers to itself (a recursive structure); expected "
                         "plain nested values", path, 1) from None
    if bad:  # before the schema, whose ranges NaN passes (every comparison is False)
        key, value, what = bad
        raise InputError(non_finite_message(key, value, what, scalars.get(key)), path,
                         _line_for(lines, key), _dotted(key), hint=NON_FINITE_HINT)
    validator = jsonschema.Draft202012Validator(_schema())
    try:
        errors = sorted(validator.iter_errors(data),
                        key=lambda e: list(map(str, e.absolute_path)))
    except RecursionError:
        raise InputError("a YAML alias refers to itself (a recursive structure); expected "
                         "plain nested values", path, 1) from None
    if errors:
        e = errors[0]
        key = tuple(e.absolute_path)
        msg = e.message
        if len(msg) > 300:  # jsonschema quotes the whole offending value
            shown = repr(e.instance)
            msg = msg.replace(shown, f"{shown[:80]}... ({len(shown)} characters)")
        if e.validator == "additionalProperties":
            msg = f"unknown key: {msg}"
            known = set(e.schema.get("properties", {}))
            extra = sorted(str(k) for k in e.instance if k not in known)
            if extra:  # point at the unknown key itself, not at its parent
                key = key + (extra[0],)
        raise InputError(f"{_dotted(key)}: {msg}", path, _line_for(lines, key), _dotted(key),
                         hint=f"{len(errors)} schema error(s); see docs/dataset_format.md")
    m = Manifest(root=root, data=data, lines=lines)
    _check_unique(m)
    st = data["structure"]
    if "rst_file" not in st and not st.get("modes"):
        raise InputError("structure: give either rst_file or modes (with frequencies_file)",
                         path, m.line(("structure",)), "structure")
    if "modes" in st and "frequencies_file" not in st:
        raise InputError("structure.modes needs structure.frequencies_file", path,
                         m.line(("structure",)), "structure.frequencies_file")
    m.raw_files()  # every referenced file exists, inside the folder
    _check_sizes(m)
    _check_files_distinct(m)
    return m


def _check_unique(m: Manifest) -> None:
    seen_id: dict[str, int] = {}
    seen_pt: dict[tuple, int] = {}
    for i, c in enumerate(m.data["aero"]["conditions"]):
        key = ("aero", "conditions", i)
        pt = (float(c["V_m_s"]), float(c["alpha_deg"]), float(c["beta_deg"]))
        if c["id"] in seen_id:
            raise InputError(f"condition id {quote(c['id'])} is listed twice (first at line "
                             f"{m.line(('aero', 'conditions', seen_id[c['id']]))})", m.path,
                             m.line(key), "aero.conditions")
        if pt in seen_pt:
            raise InputError(f"condition (V, alpha, beta) = {pt} is listed twice (first at line "
                             f"{m.line(('aero', 'conditions', seen_pt[pt]))})", m.path,
                             m.line(key), "aero.conditions")
        seen_id[c["id"]] = i
        seen_pt[pt] = i
    seen_mode: dict[int, int] = {}
    for i, md in enumerate(m.data["structure"].get("modes", [])):
        if md["mode"] in seen_mode:
            raise InputError(f"mode {md['mode']} is listed twice", m.path,
                             m.line(("structure", "modes", i)), "structure.modes")
        seen_mode[md["mode"]] = i
    coefs = m.data["aero"]["coefficients"]
    by_col: dict[str, str] = {}
    for name, spec in coefs.items():
        col = spec["column"]
        if col in by_col:
            key = ("aero", "coefficients", name, "column")
            first = ("aero", "coefficients", by_col[col], "column")
            raise InputError(f"{_dotted(key)} = {quote(col)} is also {_dotted(first)} (line "
                             f"{m.line(first)}): two coefficients would be one column; "
                             "expected each coefficient's own column", m.path, m.line(key),
                             _dotted(key), hint="correct the copy-paste slip; a sign flip "
                                                "is a scale of -1 on the coefficient's own "
                                                "column")
        by_col[col] = name
    _check_distinct_field(m, ("monitors",), m.data.get("monitors", []) or [], "name",
                          "two monitor points would share one history")
    _check_distinct_field(m, ("monitors",), m.data.get("monitors", []) or [], "column",
                          "two monitor points would read one column")
    mm = m.data["structure"].get("mass_model", {}) or {}
    _check_distinct_field(m, ("structure", "mass_model", "concentrated_masses"),
                          mm.get("concentrated_masses", []) or [], "name",
                          "the mass model names each mass once")


def _check_distinct_field(m: Manifest, where: tuple, items: list, field_name: str,
                          why: str) -> None:
    seen: dict[Any, int] = {}
    for i, it in enumerate(items):
        v = it[field_name]
        if v in seen:
            key, first = where + (i, field_name), where + (seen[v], field_name)
            raise InputError(f"{_dotted(key)} = {quote(v)} is also {_dotted(first)} (line "
                             f"{m.line(first)}): {why}; expected distinct values", m.path,
                             m.line(key), _dotted(key))
        seen[v] = i


@dataclass(frozen=True)
class FileRef:
    """One file reference of a manifest: its key, the path as written, what it is, and the
    condition (``report``, ``monitor``) or (mode, direction) it belongs to."""

    key: tuple
    rel: str
    kind: str
    owner: Any = None


def file_refs(m: Manifest) -> list[FileRef]:
    """Every data-file reference of the manifest, in manifest order."""
    refs = []
    for i, c in enumerate(m.data["aero"]["conditions"]):
        refs.append(FileRef(("aero", "conditions", i, "file"), c["file"], "report", i))
        if "monitor_file" in c:
            refs.append(FileRef(("aero", "conditions", i, "monitor_file"), c["monitor_file"],
                                "monitor", i))
    st = m.data["structure"]
    for k in ("frequencies_file", "participation_file", "rst_file"):
        if k in st:
            refs.append(FileRef(("structure", k), st[k], k))
    for i, md in enumerate(st.get("modes", [])):
        for d, f in md["files"].items():
            refs.append(FileRef(("structure", "modes", i, "files", d), f, "mode", (i, d)))
    return refs


_WHAT = {"report": "a condition's report file", "monitor": "a condition's monitor file",
         "frequencies_file": "the frequency table", "participation_file":
         "the participation-factor table", "rst_file": "the MAPDL result file",
         "mode": "a mode-shape export"}


def _may_share(a: FileRef, b: FileRef) -> bool:
    """Whether two references may name one file (or two identical files)."""
    kinds = {a.kind, b.kind}
    if kinds <= {"frequencies_file", "participation_file"}:
        return True  # one table: Mode, Frequency [Hz], X ... ROTZ
    if kinds == {"report", "monitor"} and a.owner == b.owner:
        return True  # one report file holding both report definitions of the condition
    return a.kind == b.kind == "mode"  # all-zero components; ingest checks the content


def _sha256(path: Path) -> str:
    return sha256_regular(path)


_LIMIT_OF = {"report": "export_bytes", "monitor": "export_bytes", "mode": "export_bytes",
             "frequencies_file": "table_bytes", "participation_file": "table_bytes",
             "rst_file": "rst_bytes"}
"""The size limit (pipeline.safety.LIMITS) of each kind of data file."""
_SIZE_WHAT = {"report": "Fluent report file", "monitor": "Fluent monitor file",
              "mode": "Mechanical deformation export", "frequencies_file": "frequency table",
              "participation_file": "participation-factor table",
              "rst_file": "MAPDL result file"}


def _check_sizes(m: Manifest) -> None:
    """Every data file within its size limit, before any is read or hashed: a file too
    large is refused in milliseconds, naming it, its size, the limit and the entry."""
    for r in file_refs(m):
        p = m.resolve(r.rel, r.key)
        try:
            check_regular(p, _SIZE_WHAT[r.kind], _LIMIT_OF[r.kind])
        except InputError as exc:
            raise InputError(f"{exc.message} ({_dotted(r.key)}, {m.path.name} line "
                             f"{m.line(r.key)})", exc.path, hint=exc.hint) from None


def _check_files_distinct(m: Manifest) -> None:
    """Refuse two manifest entries that name one file, or two files with one content
    (SHA-256), unless they may share it (`_may_share`)."""
    conds = m.data["aero"]["conditions"]
    by_path: dict[Path, FileRef] = {}
    by_hash: dict[str, FileRef] = {}
    own = m.path.resolve()
    for r in file_refs(m):
        p = m.resolve(r.rel, r.key)
        if p == own:
            raise InputError(f"{_dotted(r.key)} = {quote(r.rel)} is the manifest itself; expected "
                             f"{_WHAT[r.kind]}", m.path, m.line(r.key), _dotted(r.key))
        h = _sha256(p)
        for other, how in ((by_path.get(p), "is the same file as"),
                           (by_hash.get(h), "has the same content as")):
            if other is None or _may_share(other, r):
                continue
            if how.startswith("has") and other.rel == r.rel:
                continue
            if {other.kind, r.kind} <= {"report", "monitor"}:
                why = (f"two flight conditions ({quote(conds[other.owner]['id'])} and "
                       f"{quote(conds[r.owner]['id'])}) would get one history")
            elif other.kind == r.kind:
                why = f"two entries would read one {_WHAT[r.kind].split(' ', 1)[1]}"
            else:
                why = f"one file would be read as {_WHAT[other.kind]} and as {_WHAT[r.kind]}"
            sha = f"; SHA-256 {h[:12]}..." if how.startswith("has") else ""
            raise InputError(f"{_dotted(r.key)} = {quote(r.rel)} {how} {_dotted(other.key)} = "
                             f"{quote(other.rel)} (line {m.line(other.key)}{sha}): {why}; expected "
                             "a separate export for each", m.path, m.line(r.key),
                             _dotted(r.key),
                             hint="correct the copy-paste slip in one of the two entries")
        by_path.setdefault(p, r)
        by_hash.setdefault(h, r)


def referenced_files(root: str | Path, part: str) -> list[str]:
    """The raw files of a dataset folder one ingest part reads besides the manifest, for
    the workflow's input functions (called while Snakemake builds its DAG, so it never
    raises).

    ``part``: ``aero`` (the Fluent reports and monitor files), ``structure`` (the
    Mechanical exports) or ``vehicle`` (none). When the manifest cannot be read, is
    invalid or names a file that is missing: every file of the folder (the ingest job
    then runs and names the problem, with the manifest line).
    """
    root = Path(root)
    try:
        m = load_manifest(root)
        files = [] if part == "vehicle" else list(m.referenced(part).values())
        return sorted(str(root / f.relative_to(root.resolve())) for f in files)
    except Exception:  # a broken dataset is ingest's to report, not the DAG's
        return sorted(str(q) for q in root.rglob("*") if q.is_file())
