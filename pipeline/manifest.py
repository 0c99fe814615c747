"""Dataset manifests: loading, validation and path resolution.

A dataset is a folder with a ``manifest.yaml`` (docs/dataset_format.md). The
manifest is loaded with ``yaml.safe_load`` semantics, validated against
``pipeline/schemas/manifest.schema.yaml`` and then checked for what a schema
cannot say: every referenced file exists and lies inside the folder, no
condition or mode is listed twice. Errors name the manifest, the line and the
key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any

import jsonschema
import yaml

from .errors import InputError

MANIFEST_NAME = "manifest.yaml"


def load_yaml_with_lines(path: Path) -> tuple[Any, dict[tuple, int]]:
    """Load YAML safely and map each key path to its 1-based line number.

    Returns
    -------
    data : object
        The document, as ``yaml.safe_load`` would give it.
    lines : dict
        ``{("aero", "conditions", 3, "file"): 57, ...}``.
    """
    from .ingest.text import utf16_note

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
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available
    try:
        node = yaml.compose(text, Loader=loader)
        data = yaml.load(text, Loader=loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = None if mark is None else mark.line + 1
        hint = None
        if isinstance(exc, yaml.constructor.ConstructorError) and "python" in str(exc):
            hint = ("tags that build Python objects are refused: the manifest is loaded with "
                    "YAML's safe loader; write plain values")
        raise InputError(f"invalid YAML: {getattr(exc, 'problem', exc)}", path, line,
                         hint=hint) from None
    lines: dict[tuple, int] = {}
    visited: set[int] = set()  # an alias repeats a node (and may make a cycle)

    def walk(n: yaml.Node | None, key: tuple) -> None:
        if n is None or id(n) in visited:
            return
        visited.add(id(n))
        lines[key] = n.start_mark.line + 1
        if isinstance(n, yaml.MappingNode):
            first: dict[str, int] = {}
            for k, v in n.value:
                if isinstance(k, yaml.ScalarNode) and k.value in first:
                    # safe_load would silently keep the last one
                    raise InputError(f"{_dotted(key + (k.value,))}: key {k.value!r} appears "
                                     f"twice in one mapping (first at line {first[k.value]})",
                                     path, k.start_mark.line + 1, _dotted(key + (k.value,)))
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

    @property
    def path(self) -> Path:
        return self.root / MANIFEST_NAME

    @property
    def name(self) -> str:
        return self.data["name"]

    def resolve(self, rel: str, key: tuple = ()) -> Path:
        """Absolute path of a manifest-relative file; it must exist inside the folder."""
        return resolve_inside(self.root, rel, self.path, _line_for(self.lines, key), _dotted(key))

    def line(self, key: tuple) -> int | None:
        return _line_for(self.lines, key)

    def raw_files(self) -> list[Path]:
        """Every file the manifest references (the raw inputs of ingest), manifest first."""
        out = [self.path]
        aero = self.data["aero"]
        for i, c in enumerate(aero["conditions"]):
            out.append(self.resolve(c["file"], ("aero", "conditions", i, "file")))
            if "monitor_file" in c:
                out.append(self.resolve(c["monitor_file"],
                                        ("aero", "conditions", i, "monitor_file")))
        st = self.data["structure"]
        for k in ("frequencies_file", "participation_file", "rst_file"):
            if k in st:
                out.append(self.resolve(st[k], ("structure", k)))
        for i, m in enumerate(st.get("modes", [])):
            for d, f in m["files"].items():
                out.append(self.resolve(f, ("structure", "modes", i, "files", d)))
        return out


def resolve_inside(root: Path, rel: str, manifest: Path, line: int | None, key: str) -> Path:
    """Resolve ``rel`` against ``root``, refusing absolute paths and escapes."""
    p = PurePosixPath(rel.replace("\\", "/"))
    if p.is_absolute() or Path(rel).is_absolute() or ".." in p.parts:
        raise InputError(f"{key} = {rel!r}: paths must be relative and stay inside the dataset "
                         "folder (no absolute paths, no '..')", manifest, line, key)
    full = (root / Path(*p.parts)).resolve()
    if not full.is_relative_to(root.resolve()):
        raise InputError(f"{key} = {rel!r} resolves outside the dataset folder", manifest,
                         line, key)
    if not full.is_file():
        raise InputError(f"{key} = {rel!r}: file not found in {root}", manifest, line, key,
                         hint="add the file or correct the manifest")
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
    data, lines = load_yaml_with_lines(path)
    if not isinstance(data, dict):
        raise InputError("the manifest must be a YAML mapping", path, 1)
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
    return m


def _check_unique(m: Manifest) -> None:
    seen_id: dict[str, int] = {}
    seen_pt: dict[tuple, int] = {}
    for i, c in enumerate(m.data["aero"]["conditions"]):
        key = ("aero", "conditions", i)
        pt = (float(c["V_m_s"]), float(c["alpha_deg"]), float(c["beta_deg"]))
        if c["id"] in seen_id:
            raise InputError(f"condition id {c['id']!r} is listed twice (first at line "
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
