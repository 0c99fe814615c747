"""The simulation stage: one case -> ``sim/<case>.nc``."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import xarray as xr

from ..io import machine_record, provenance, write_netcdf
from ..manifest import load_manifest
from ..provenance import input_record, require
from .simulate import CaseOptions, simulate

log = logging.getLogger(__name__)


def run_case(dataset_dir: str | Path, fit_dir: str | Path, name: str, case: dict,
             out: str | Path) -> Path:
    """Simulate the case ``name`` (its config dict) and write its NetCDF artifact."""
    fit_dir = Path(fit_dir)
    manifest = load_manifest(dataset_dir)
    opts = CaseOptions.from_dict(case)
    paths = [fit_dir / "aero_table.nc", fit_dir / "modal_basis.nc"]
    require(paths, "run fit-aero and fit-modal first")
    with xr.open_dataset(paths[0]) as t, xr.open_dataset(paths[1]) as b:
        table, basis = t.load(), b.load()
    log.info("case %s: %s", name, case)
    ds = simulate(manifest, table, basis, opts, name=name)
    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    meta = provenance("sim", **input_record({p.name: p for p in [*paths, manifest.path]},
                                            Path(out).parent),
                      case=name, options=case, dataset=up.get("dataset", manifest.name),
                      dataset_sha256=up.get("dataset_sha256"), machine=machine_record())
    p = write_netcdf(ds, out, meta)
    log.info("case %s: %s, %.1f s simulated in %.2f s wall", name, ds.attrs["status"],
             float(ds.time[-1]), ds.attrs["wall_time_s"])
    return p
