"""Artifact input/output: atomic writes and provenance metadata.

Every artifact is written to a temporary name beside its target and renamed
into place (``os.replace``, atomic on POSIX), so an interrupted stage leaves
either the previous artifact or none, never half a file. Parquet tables carry
their provenance in the schema metadata (key ``pipeline``, JSON); NetCDF files
in the global attribute ``pipeline_provenance``; JSON artifacts (``vehicle.json``)
under the top-level key ``pipeline_provenance``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from . import SOURCE_HASH, __version__

PROVENANCE_KEY = b"pipeline"


def file_sha256(path: str | Path, chunk: int = 1 << 20) -> str:
    """SHA-256 hex digest of a file's bytes (a regular file: opened non-blocking, and an
    InputError for a named pipe or a device, which would otherwise block or never end)."""
    from .safety import sha256_regular

    return sha256_regular(path, chunk)


def tree_sha256(files: Mapping[str, str]) -> str:
    """Content hash of a set of files, from their relative names and digests."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(f"{name}\0{files[name]}\n".encode())
    return h.hexdigest()


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` on success.

    On any exception the temporary file is removed and ``target`` is untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates the file 0600; give the artifact the mode a plain open() would
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp_path, 0o666 & ~mask)
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def provenance(stage: str, inputs: Mapping[str, str] | None = None,
               **extra: Any) -> dict[str, Any]:
    """The provenance record stored with an artifact.

    Parameters
    ----------
    stage : str
        Stage that wrote the artifact (ingest, fit, ...).
    inputs : mapping of str to str, optional
        Input file (or artifact) name to its SHA-256.
    **extra
        Anything else worth keeping (dataset hash, configuration, units);
        ``pipeline.provenance`` lists what every artifact records.
    """
    rec: dict[str, Any] = {"stage": stage, "package_version": __version__,
                           "source_hash": SOURCE_HASH}
    if inputs is not None:
        rec["inputs"] = dict(inputs)
    rec.update(extra)
    return rec


def machine_record() -> dict[str, Any]:
    """The machine that computed an artifact: CPU model, architecture, and the target
    numba compiled the simulation for (its CPU name and features decide the machine
    code, hence the last bits of a chaotic trajectory; docs/simulation.md,
    "Reproducibility"). Recorded in the provenance of every simulation artifact."""
    import platform

    cpu = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    rec: dict[str, Any] = {"cpu_model": cpu or platform.processor() or "unknown",
                           "machine": platform.machine(), "system": platform.system(),
                           "cpu_count": os.cpu_count()}
    try:
        import llvmlite
        import llvmlite.binding as ll
        import numba

        rec.update({"numba_version": numba.__version__,
                    "llvmlite_version": llvmlite.__version__,
                    "numba_target_cpu": numba.config.CPU_NAME or ll.get_host_cpu_name(),
                    "numba_cpu_features": numba.config.CPU_FEATURES
                    or ll.get_host_cpu_features().flatten()})
    except ImportError:  # pragma: no cover - numba is a dependency
        pass
    return rec


def write_parquet(df: pd.DataFrame, target: str | Path, meta: Mapping[str, Any]) -> Path:
    """Write ``df`` to Parquet atomically with ``meta`` (JSON) in the schema metadata."""
    table = pa.Table.from_pandas(df, preserve_index=False)
    md = dict(table.schema.metadata or {})
    md[PROVENANCE_KEY] = json.dumps(meta, sort_keys=True, default=str).encode()
    table = table.replace_schema_metadata(md)
    with atomic_path(target) as tmp:
        pq.write_table(table, tmp)
    return Path(target)


def read_parquet_meta(path: str | Path) -> dict[str, Any]:
    """The provenance record of a Parquet artifact written by :func:`write_parquet`."""
    md = pq.read_schema(path).metadata or {}
    raw = md.get(PROVENANCE_KEY)
    return {} if raw is None else json.loads(raw)


def write_json(doc: Mapping[str, Any], target: str | Path, meta: Mapping[str, Any]) -> Path:
    """Write a JSON artifact atomically with ``meta`` under ``pipeline_provenance``."""
    out = dict(doc)
    out["pipeline_provenance"] = dict(meta)
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(out, indent=1, sort_keys=True, default=str) + "\n")
    return Path(target)


CF_CONVENTIONS = "CF-1.8"
"""The ``Conventions`` attribute of every NetCDF artifact (docs/modal_basis.md,
§7a "NetCDF: CF and units"): 1.8, the newest that cf-checker 4.1 (PyPI) checks;
nothing here needs a later version."""


def write_netcdf(ds: Any, target: str | Path, meta: Mapping[str, Any],
                 encoding: Mapping[str, Any] | None = None) -> Path:
    """Write an xarray Dataset to NetCDF-4 (h5netcdf) atomically with provenance;
    ``encoding``: xarray's per-variable encoding (compression, stored dtype).

    Every file says ``Conventions = CF-1.8``; a variable of strings (a label) carries no
    ``units`` (CF gives units to numbers only: a string's ``units = "1"`` would claim a
    dimensionless quantity)."""
    ds = ds.copy()
    for v in ds.variables.values():
        if v.dtype.kind in "OSU" and "units" in v.attrs:
            v.attrs = {k: a for k, a in v.attrs.items() if k != "units"}
    ds.attrs["Conventions"] = CF_CONVENTIONS
    ds.attrs["pipeline_provenance"] = json.dumps(meta, sort_keys=True, default=str)
    with atomic_path(target) as tmp:
        with np.errstate(over="ignore", invalid="ignore"):  # (a diverged run: inf in single)
            ds.to_netcdf(tmp, engine="h5netcdf", encoding=dict(encoding or {}))
    return Path(target)
