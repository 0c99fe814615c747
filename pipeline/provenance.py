"""Provenance of the artifacts: what is recorded, and the chain back to the raw files.

Every Parquet and NetCDF artifact carries one record (``pipeline.io``: the
Parquet schema metadata key ``pipeline``, the NetCDF attribute
``pipeline_provenance``; JSON) with

- ``stage``, ``package_version`` and ``source_hash`` (``pipeline.SOURCE_HASH``,
  the hash of the package's sources: the code identity);
- ``dataset`` (its name) and ``dataset_sha256`` (the content hash of the raw
  dataset: every file the manifest references, by relative name and SHA-256);
- ``options``: the configuration that produced it (the stage options; ``{}``
  for ingest, which has none);
- ``inputs``: the SHA-256 of every file the stage read, keyed by the path
  relative to the dataset folder (raw files) or by the artifact's file name;
- ``input_paths``: where each input was, relative to the artifact's folder, so
  the chain can be followed from any artifact.

``python -m pipeline provenance <artifact>`` prints the chain: the artifact's
record, then each input; an input that is itself an artifact is expanded
(indented), raw files are the leaves. An input whose file now hashes
differently from the recorded hash is flagged ``STALE``; one that is gone,
``MISSING``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import InputError
from .io import PROVENANCE_KEY, file_sha256

REQUIRED = ("dataset_sha256", "options", "package_version", "source_hash", "inputs")
"""Keys every artifact's record must have."""

NETCDF_ATTR = "pipeline_provenance"
_NOT_ARTIFACT = ("not an artifact of this pipeline: no provenance record (expected a Parquet "
                 "table with schema metadata key 'pipeline' or a NetCDF file with the "
                 f"attribute {NETCDF_ATTR!r})")


def input_record(files: Mapping[str, str | Path], out_dir: str | Path,
                 hashes: Mapping[str, str] | None = None) -> dict[str, dict[str, str]]:
    """The ``inputs`` and ``input_paths`` entries of a record.

    Parameters
    ----------
    files : mapping of str to path
        Input key (relative name in the dataset, or artifact name) to the file.
    out_dir : path
        The folder the artifact is written to (paths are stored relative to it).
    hashes : mapping, optional
        Already computed SHA-256 digests by key (the rest are computed).
    """
    base = os.path.abspath(out_dir)
    hashes = hashes or {}
    return {
        "inputs": {k: hashes.get(k) or file_sha256(p) for k, p in files.items()},
        "input_paths": {k: Path(os.path.relpath(os.path.abspath(p), base)).as_posix()
                        for k, p in files.items()},
    }


def require(paths: list[Path], hint: str) -> None:
    """InputError naming the first of ``paths`` (a stage's input artifacts) that is missing."""
    for p in paths:
        if not Path(p).is_file():
            raise InputError("input artifact not found", p, hint=hint)


def read_record(path: str | Path) -> dict[str, Any]:
    """The provenance record of an artifact (Parquet, NetCDF or JSON).

    Raises
    ------
    InputError
        The file is missing, or is not an artifact written by this pipeline.
    """
    path = Path(path)
    if not path.exists():
        raise InputError("file not found", path, hint="give the path of a .parquet or .nc "
                         "artifact under data/processed/<dataset>/")
    if not path.is_file():
        raise InputError("not a file; expected a .parquet or .nc artifact", path)
    with open(path, "rb") as fh:
        magic = fh.read(8)
    raw = None
    if magic[:4] == b"PAR1":
        import pyarrow.parquet as pq

        try:
            raw = (pq.read_schema(path).metadata or {}).get(PROVENANCE_KEY)
        except Exception as exc:  # pyarrow raises ArrowInvalid/OSError on a damaged file
            raise InputError(f"unreadable Parquet file ({exc})", path) from None
    elif magic.lstrip()[:1] == b"{" and path.suffix == ".json":
        try:
            doc = json.loads(path.read_text())
        except ValueError as exc:
            raise InputError(f"unreadable JSON file ({exc})", path) from None
        rec = doc.get(NETCDF_ATTR) if isinstance(doc, dict) else None
        raw = None if rec is None else json.dumps(rec)
    elif magic == b"\x89HDF\r\n\x1a\n":
        import h5netcdf

        try:
            with h5netcdf.File(path, "r") as f:
                raw = f.attrs.get(NETCDF_ATTR)
        except Exception as exc:  # h5py raises OSError/KeyError on a damaged file
            raise InputError(f"unreadable NetCDF file ({exc})", path) from None
    if raw is None:
        raise InputError(_NOT_ARTIFACT, path)
    try:
        rec = json.loads(raw)
    except (ValueError, TypeError):
        raise InputError(f"the provenance record is not valid JSON; {_NOT_ARTIFACT}",
                         path) from None
    if not isinstance(rec, dict) or "stage" not in rec:
        raise InputError(_NOT_ARTIFACT, path)
    return rec


def _is_artifact(path: Path) -> bool:
    try:
        read_record(path)
    except InputError:
        return False
    return True


def chain(path: str | Path, _seen: dict[str, dict] | None = None) -> dict[str, Any]:
    """The provenance tree of an artifact.

    Returns
    -------
    dict
        ``{"path", "record", "inputs": [{"key", "path", "recorded_sha256",
        "current_sha256", "status", "artifact"(a sub-tree, for artifact
        inputs)}], "stale": n}`` where ``status`` is ``ok``, ``stale`` or
        ``missing``; ``stale_paths`` lists the distinct stale or missing files
        at any depth and ``stale`` counts them. An artifact met a second time is
        not expanded again (``"seen"``).
    """
    path = Path(path)
    seen = {} if _seen is None else _seen
    key = os.path.abspath(path)
    if key in seen:
        done = seen[key].get("stale_paths", [])
        return {"path": str(path), "seen": True, "stale": len(done), "stale_paths": done}
    rec = read_record(path)
    node: dict[str, Any] = {"path": str(path), "record": rec, "inputs": []}
    seen[key] = node
    bad: set[str] = set()
    unchecked: set[str] = set()
    paths = rec.get("input_paths", {})
    for k, sha in sorted(rec.get("inputs", {}).items()):
        rel = paths.get(k)
        guessed = rel is None
        p = _guess(path, rec, k) if guessed else (path.parent / rel)
        item: dict[str, Any] = {"key": k, "path": None if p is None else os.path.normpath(p),
                                "recorded_sha256": sha, "current_sha256": None,
                                "location_guessed": guessed}
        if p is None:
            item["status"] = "location not recorded"
            unchecked.add(k)
        elif not p.is_file():
            item["status"] = "missing"
        else:
            cur = file_sha256(p)
            item["current_sha256"] = cur
            item["status"] = "ok" if cur == sha else "stale"
            if p.suffix in (".parquet", ".nc", ".json") and _is_artifact(p):
                item["artifact"] = chain(p, seen)
                bad.update(item["artifact"]["stale_paths"])
                unchecked.update(item["artifact"].get("unchecked", []))
        if item["status"] in ("stale", "missing"):
            bad.add(item["path"])
        node["inputs"].append(item)
    node["stale_paths"] = sorted(bad)
    node["stale"] = len(bad)
    node["unchecked"] = sorted(unchecked)
    return node


def _guess(artifact: Path, rec: dict, key: str) -> Path | None:
    """Where an input of a record without ``input_paths`` (an older artifact) probably is.

    The standard layout: artifacts in ``data/processed/<dataset>/<stage>/``, raw
    files in ``data/raw/<dataset>/``.
    """
    stage_dir = artifact.parent
    cands = [stage_dir / key, *sorted(stage_dir.parent.glob(f"*/{key}"))]
    ds = rec.get("dataset") or stage_dir.parent.name
    cands.append(stage_dir.parents[2] / "raw" / ds / key if len(stage_dir.parents) > 2
                 else stage_dir / key)
    return next((c for c in cands if c.is_file()), None)


def _summary(rec: dict) -> str:
    parts = [f"stage {rec.get('stage')}"]
    for k in ("dataset", "case"):
        if k in rec:
            parts.append(f"{k} {rec[k]}")
    parts.append(f"package {rec.get('package_version')}, code {rec.get('source_hash', '?')}")
    return "; ".join(parts)


def format_chain(tree: dict[str, Any], indent: int = 0,
                 _shown: dict | None = None) -> str:
    """The tree of :func:`chain` as indented text.

    Sibling artifacts of one stage share their inputs (the five ingest tables
    come from the same raw files): the list is printed once, then referred to.
    """
    pad = "  " * indent
    shown = {} if _shown is None else _shown
    if tree.get("seen"):
        return f"{pad}{tree['path']}  (shown above)"
    rec = tree["record"]
    out = [f"{pad}{tree['path']}", f"{pad}  {_summary(rec)}",
           f"{pad}  dataset sha256 {rec.get('dataset_sha256')}"]
    opts = rec.get("options")
    out.append(f"{pad}  options {json.dumps(opts, sort_keys=True)}")
    missing = [k for k in REQUIRED if k not in rec]
    if missing:
        out.append(f"{pad}  (record lacks {', '.join(missing)}: written by an older version)")
    sig = json.dumps(sorted(rec.get("inputs", {}).items()))
    if len(tree["inputs"]) > 3 and sig in shown:
        out.append(f"{pad}  <- the same {len(tree['inputs'])} inputs as {shown[sig]} "
                   "(shown above)")
        return "\n".join(out)
    shown[sig] = tree["path"]
    for it in tree["inputs"]:
        flag = {"ok": "", "stale": "  STALE: the file changed since (now "
                f"{str(it['current_sha256'])[:12]})", "missing": "  MISSING"}.get(
                    it["status"], f"  ({it['status']})")
        where = it["path"] or it["key"]
        if it.get("location_guessed") and it["path"]:
            where += " (location not recorded; found by the standard layout)"
        kind = "artifact" if "artifact" in it else "file"
        out.append(f"{pad}  <- {kind} {where}  sha256 {it['recorded_sha256']}{flag}")
        if "artifact" in it:
            out.append(format_chain(it["artifact"], indent + 2, shown))
    return "\n".join(out)


def _strip(tree: dict[str, Any]) -> dict[str, Any]:
    """The tree for --json (the nested records without the repeated input maps)."""
    if tree.get("seen"):
        return tree
    rec = {k: v for k, v in tree["record"].items() if k not in ("inputs", "input_paths")}
    ins = []
    for it in tree["inputs"]:
        d = {k: v for k, v in it.items() if k != "artifact"}
        if "artifact" in it:
            d["artifact"] = _strip(it["artifact"])
        ins.append(d)
    return {"path": tree["path"], "record": rec, "inputs": ins, "stale": tree["stale"],
            "stale_paths": tree["stale_paths"]}


def report(path: str | Path, as_json: bool = False) -> tuple[str, int]:
    """The text (or JSON) the CLI prints, and the number of stale or missing inputs."""
    tree = chain(path)
    if as_json:
        return json.dumps(_strip(tree), indent=1, sort_keys=True, default=str), tree["stale"]
    text = format_chain(tree)
    n, u = tree["stale"], len(tree["unchecked"])
    text += ("\n\nall inputs match their recorded hashes" if n == 0 and u == 0 else
             f"\n\n{n} input(s) STALE or MISSING: the artifact no longer reflects its inputs; "
             "rerun the workflow" if n else "")
    if u:
        text += (f"\n{u} input(s) could not be checked (location not recorded: "
                 f"{', '.join(tree['unchecked'][:5])})")
    return text, n
