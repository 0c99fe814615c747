"""The simulation stage: one case -> ``sim/<case>.nc``."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import xarray as xr

from ..io import machine_record, provenance, write_netcdf
from ..options import CaseOptions
from ..provenance import input_record, require
from ..vehicle import VEHICLE_FILE, load_vehicle
from .simulate import simulate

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
             out: str | Path, live: dict | None = None) -> Path:
    """Simulate the case ``name`` (its config dict, validated here) and write its NetCDF
    artifact. Reads ingest/vehicle.json, fit/aero_table.nc and fit/modal_basis.nc.

    ``live`` (the ``sim --connect/--serve-web`` options: ``connect`` URL or "" for the
    default, ``serve_web``, ``web_port``, ``grpc_port``, ``keep_serving``, ``segment_s``,
    ``recordings`` config.yaml's recordings section) streams the case to a Rerun viewer
    as it runs (pipeline.recordings.live); the artifact is the same."""
    opts = CaseOptions.from_dict(case, where=f"cases.{name}")
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    log.info("case %s: %s", name, case)
    view = sink = None
    if live is not None:
        from ..options import RecordingOptions
        from ..recordings.live import LiveSink, LiveView

        ropts = RecordingOptions.from_dict(live.get("recordings"))
        shapes = Path(ingest_dir) / "mode_shapes.parquet"
        require([shapes], "run ingest first (the live view draws the hull from it)")
        sink = LiveSink(name, vehicle.name, live.get("connect"), bool(live.get("serve_web")),
                        live.get("web_port"), live.get("grpc_port"))
    try:
        if sink is not None:
            view = LiveView(sink.rec, name, vehicle, basis, Path(fit_dir) / "modal_basis.nc",
                            shapes, {"controller": case.get("controller")}, ropts)
        ds = simulate(vehicle, table, basis, opts, name=name, on_segment=view,
                      segment_s=float((live or {}).get("segment_s", 10.0))).to_xarray()
        p = _write(ds, ingest_dir, fit_dir, name, case, out, table, vehicle)
    except BaseException:
        if sink is not None:
            sink.close()
        raise
    if sink is not None:
        sink.close(keep_serving=bool(live.get("keep_serving")))
    return p


def _write(ds, ingest_dir, fit_dir, name, case, out, table, vehicle) -> Path:
    """The case's NetCDF artifact, with its provenance."""
    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    meta = provenance("sim", **input_record(input_files(ingest_dir, fit_dir), Path(out).parent),
                      case=name, options=case, dataset=up.get("dataset", vehicle.name),
                      dataset_sha256=up.get("dataset_sha256"), machine=machine_record())
    p = write_netcdf(ds, out, meta)
    log.info("case %s: %s, %.1f s simulated in %.2f s wall", name, ds.attrs["status"],
             float(ds.time[-1]), ds.attrs["wall_time_s"])
    return p
