"""The live view: a case streamed to a Rerun viewer while it is simulated (issue 27 §2;
``docs/recordings.md``, "Live view").

``python -m pipeline sim ... --connect [URL]`` and/or ``--serve-web`` run the case in
segments (:func:`pipeline.sim.loop.drive_segments`: the same numbers as one run, so the
NetCDF artifact is unchanged) and, after each segment, log what the case's recording
shows of it (:mod:`pipeline.recordings.recording`: pose, deforming hull, thrust arrows,
the time series, with the recording's options) to a :class:`rerun.RecordingStream` with
the recording's blueprint. Two differences from the recording written afterwards: the
colour scale is the largest displacement seen so far (the recording's is fixed for the
whole run), and the flown path grows segment by segment.
"""

from __future__ import annotations

import logging
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pandas as pd
import rerun as rr
import xarray as xr

from ..options import RecordingOptions
from ..vehicle import Vehicle
from .recording import (
    APPLICATION_ID,
    C_TRAJ,
    _log_scene,
    _log_series,
    _log_static,
    blueprint,
    load_case,
)

log = logging.getLogger(__name__)

DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``--connect`` without an address sends: a viewer started with ``rerun`` (its
default gRPC port 9876)."""


def open_stream(case: str, dataset: str, connect: str | None = None,
                serve_web: bool = False, web_port: int | None = None,
                grpc_port: int | None = None) -> rr.RecordingStream:
    """A recording stream for the live view of ``dataset/case``: connected to the viewer
    at ``connect`` (a URL, or "" for :data:`DEFAULT_URL`), and/or serving it over gRPC
    with a web viewer (``serve_web``: open the printed address in a browser)."""
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"{dataset}/{case}/live",
                             send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    if connect is not None:
        url = connect or DEFAULT_URL
        rec.connect_grpc(url)
        log.info("live view: streaming %s/%s to %s", dataset, case, url)
    if serve_web:
        url = rec.serve_grpc(grpc_port=grpc_port)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=url)
        log.info("live view: web viewer at http://127.0.0.1:%s/?url=%s (its data: %s)",
                 web_port or 9090, quote(url, safe=""), url)
    return rec


class LiveView:
    """``on_segment`` of :func:`pipeline.sim.simulate.simulate`: logs each completed segment
    of the run to ``rec`` as the case's recording shows it."""

    def __init__(self, rec: rr.RecordingStream, case: str, vehicle: Vehicle,
                 basis: xr.Dataset, basis_nc: str | Path, shapes_parquet: str | Path,
                 attrs: dict, options: RecordingOptions | None = None):
        self.rec, self.case, self.vehicle, self.basis = rec, case, vehicle, basis
        self.basis_nc, self.shapes_pq = Path(basis_nc), Path(shapes_parquet)
        self.shapes = pd.read_parquet(self.shapes_pq)
        self.mount_phi: np.ndarray | None = None
        self.Ts = self.duration_s = 0.0
        self.attrs = {**attrs, "case": case, "status": "running"}
        self.opts = options or RecordingOptions()
        self.cmax = 0.0
        self.segments = 0
        self.samples = 0

    def start(self, setup) -> None:
        """Called by simulate with the prepared case (pipeline.sim.simulate.CaseSetup):
        the plant's mount shapes (the mount displacements), the sample time, the duration."""
        self.mount_phi = np.asarray(setup.plant.mounts.phi)
        self.Ts = float(setup.resolved.Ts_s)
        self.duration_s = float(setup.resolved.duration_s)
        self.attrs["thrust_model"] = str(setup.resolved.thrust_model)  # as the artifact's

    def __call__(self, H, k0: int, k1: int, status: int) -> None:
        from ..sim.loop import History
        from ..sim.result import history_dataset

        lo = max(0, k0 - 1)  # one sample of overlap: a segment of one sample still plots
        if k1 - lo < 2:
            return
        seg = History(*(a[lo:k1] for a in H))
        ds = history_dataset(seg, k1 - lo, self.Ts, self.mount_phi,
                             [str(m) for m in self.basis["mode"].values],
                             list(self.vehicle.propeller_names))
        ds = ds.assign_coords(time=("time", (lo + np.arange(k1 - lo)) * self.Ts))
        ds.attrs.update(self.attrs)
        c = load_case(ds, self.basis_nc, self.shapes_pq, self.vehicle, self.opts,
                      basis=self.basis, shapes=self.shapes)
        self.cmax = max(self.cmax, float(c.umag.max()) if c.umag.size else 0.0, 1e-12)
        rec = self.rec
        if self.segments == 0:
            rec.send_blueprint(blueprint(0.0, self.duration_s, c.v0))
            info = {**c.info(self.opts, self.cmax), "inputs": {}}
            _log_static(rec, info, self.opts, c)
        # the flown path so far (static: replaced by the longer one each segment)
        step = max(1, int(round(1.0 / (self.opts.trajectory_rate_hz * self.Ts))))
        idx = np.unique(np.append(np.arange(0, k1, step), k1 - 1))
        rec.log("world/trajectory", rr.LineStrips3D([H.X[idx, :3]], colors=[C_TRAJ],
                                                    radii=[0.6], labels=["flown"]),
                static=True)
        _log_scene(rec, c, self.opts, self.cmax)
        _log_series(rec, c, self.opts)
        rec.flush()
        self.segments += 1
        self.samples = k1
        log.info("live view: %s to t = %.1f s sent", self.case, (k1 - 1) * self.Ts)
