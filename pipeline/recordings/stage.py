"""The recordings stage: one simulated case -> ``recordings/<case>.rrd``."""

from __future__ import annotations

import logging
from pathlib import Path

from ..options import RecordingOptions
from ..vehicle import load_vehicle
from .recording import RecordingSummary, write_recording

log = logging.getLogger(__name__)


def run_recording(ingest_dir: str | Path, fit_dir: str | Path, sim_nc: str | Path,
                  out: str | Path, options: dict | None = None) -> RecordingSummary:
    """Write the recording of one case (``options``: config.yaml ``recordings:``); the
    vehicle (mounts, thrust limits) from ``ingest/vehicle.json``."""
    opts = RecordingOptions.from_dict(options)
    return write_recording(sim_nc, Path(fit_dir) / "modal_basis.nc",
                           Path(ingest_dir) / "mode_shapes.parquet", load_vehicle(ingest_dir),
                           out, opts)
