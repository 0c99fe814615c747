"""The simulation stage: one case -> ``sim/<case>.nc``."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import xarray as xr

from ..io import machine_record, provenance, write_netcdf
from ..options import (
    DOUBLE_VARIABLES,
    POSITION_CHANNELS,
    CaseOptions,
    SimOutputOptions,
    bitround,
)
from ..provenance import input_record, require
from ..vehicle import VEHICLE_FILE, load_vehicle
from .simulate import simulate
from .summary import stored_metrics

log = logging.getLogger(__name__)


def input_files(ingest_dir: str | Path, fit_dir: str | Path) -> dict[str, Path]:
    """The artifacts a simulation reads, by file name (for the provenance record):
    fit/aero_table.nc, fit/modal_basis.nc, ingest/vehicle.json."""
    fit_dir = Path(fit_dir)
    paths = [fit_dir / "aero_table.nc", fit_dir / "modal_basis.nc",
             Path(ingest_dir) / VEHICLE_FILE]
    return {p.name: p for p in paths}


def load_inputs(ingest_dir: str | Path, fit_dir: str | Path):
    """(Vehicle, aero table, modal basis) of a dataset's ingest and fit artifacts, each
    required to exist (the message says which stage to run)."""
    files = input_files(ingest_dir, fit_dir)
    require([files[VEHICLE_FILE]], "run ingest first")
    require([files["aero_table.nc"], files["modal_basis.nc"]],
            "run fit-aero and fit-modal first")
    vehicle = load_vehicle(files[VEHICLE_FILE])
    with xr.open_dataset(files["aero_table.nc"]) as t, \
            xr.open_dataset(files["modal_basis.nc"]) as b:
        return vehicle, t.load(), b.load()


def run_case(ingest_dir: str | Path, fit_dir: str | Path, name: str, case: dict,
             out: str | Path, output: dict | None = None, on_segment=None,
             segment_s: float = 10.0) -> Path:
    """Simulate the case ``name`` (its config dict, validated here) and write its NetCDF
    artifact, stored as ``output`` says (config.yaml ``sim_output``,
    pipeline.options.SimOutputOptions; its metrics computed before, in double). Reads
    ingest/vehicle.json, fit/aero_table.nc and fit/modal_basis.nc.

    ``on_segment`` (the live view, pipeline.recordings.live.LiveView) sees each
    ``segment_s`` of the run as it completes (:func:`pipeline.sim.simulate.simulate`);
    the artifact is the same."""
    opts = CaseOptions.from_dict(case, where=f"cases.{name}")
    store = SimOutputOptions.from_dict(output)
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    log.info("case %s: %s", name, case)
    ds = simulate(vehicle, table, basis, opts, name=name, on_segment=on_segment,
                  segment_s=segment_s).to_xarray()
    return _write(ds, ingest_dir, fit_dir, name, case, out, table, vehicle, store)


def _write(ds, ingest_dir, fit_dir, name, case, out, table, vehicle,
           store: SimOutputOptions) -> Path:
    """The case's NetCDF artifact, with its provenance, stored as ``store`` says (its
    metrics computed first, from the histories as computed)."""
    ds = stored_metrics(ds)
    ds.attrs["stored_precision"] = store.precision
    nsb = int(store.significant_bits)
    for k in list(ds.data_vars):
        v = ds[k]
        if store.rounded(k, v) and nsb < 23:
            ds[k] = (v.dims, bitround(v.values, nsb),
                     {**v.attrs, "_QuantizeBitRoundNumberOfSignificantBits": nsb})
        elif (store.precision == "single" and k in DOUBLE_VARIABLES and "channel" in v.dims
              and nsb < 23):
            # the angles and modal channels of X and X_ref rounded as the single histories
            # are (in double, so that the positions beside them keep every bit)
            keep = np.isin(v["channel"].values.astype(str), POSITION_CHANNELS)
            ax = v.dims.index("channel")
            vals = np.array(v.values, dtype=np.float64)
            idx = [slice(None)] * vals.ndim
            idx[ax] = ~keep
            vals[tuple(idx)] = bitround(vals[tuple(idx)], nsb, np.float64)
            ds[k] = (v.dims, vals, {**v.attrs, "rounded_channels": " ".join(
                map(str, v["channel"].values[~keep])), "rounded_significant_bits": nsb})
    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    meta = provenance("sim", **input_record(input_files(ingest_dir, fit_dir), Path(out).parent),
                      case=name, options=case, dataset=up.get("dataset", vehicle.name),
                      dataset_sha256=up.get("dataset_sha256"), machine=machine_record())
    p = write_netcdf(ds, out, meta, encoding=store.encoding(ds))
    log.info("case %s: %s, %.1f s simulated in %.2f s wall", name, ds.attrs["status"],
             float(ds.time[-1]), ds.attrs["wall_time_s"])
    return p
