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

from ..errors import InputError
from ..options import RecordingOptions
from ..vehicle import Vehicle
from .recording import (
    APPLICATION_ID,
    C_TRAJ,
    _info_markdown,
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


def _listening(port: int) -> bool:
    import socket

    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def end_group(pgid: int, grace_s: float = 3.0) -> None:
    """End the process group ``pgid``: SIGTERM, SIGKILL what is left after ``grace_s``."""
    import os
    import signal
    import time

    for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 0.0)):
        try:
            os.killpg(pgid, sig)
        except (ProcessLookupError, PermissionError):
            return
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            try:
                os.killpg(pgid, 0)
            except (ProcessLookupError, PermissionError):
                return
            time.sleep(0.1)


def group_alive(pgid: int) -> bool:
    """Whether the process group ``pgid`` still has a process (one of another user's
    counts: it cannot be signalled, but it exists)."""
    import os

    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def start_web_server(grpc_port: int | None = None, web_port: int | None = None):
    """``rerun --serve-web`` on 127.0.0.1 (gRPC ``grpc_port``, default 9876; web viewer
    ``web_port``, default 9090) in its own process group: (the process, its gRPC URL)."""
    import subprocess
    import sys
    import time

    g, w = grpc_port or 9876, web_port or 9090
    for port in (g, w):
        if _listening(port):
            raise InputError(f"port {port} on 127.0.0.1 is in use (another viewer or server?); "
                             "stop it, pass --grpc-port/--web-port, or --connect to it",
                             "--serve-web")
    exe = Path(sys.executable).parent / "rerun"
    p = subprocess.Popen([str(exe), "--serve-web", "--bind", "127.0.0.1", "--port", str(g),
                          "--web-viewer-port", str(w)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 30.0
    while not _listening(g):
        if p.poll() is not None or time.monotonic() > deadline:
            end_group(p.pid)
            raise InputError(f"`rerun --serve-web` did not start listening on 127.0.0.1:{g}",
                             str(exe))
        time.sleep(0.1)
    return p, f"rerun+http://127.0.0.1:{g}/proxy"


class LiveSink:
    """Where the live view goes: a recording stream connected to a viewer (``connect``: a
    URL, or "" for :data:`DEFAULT_URL`) and/or to a ``rerun --serve-web`` this process
    starts on 127.0.0.1 (``serve_web``; the browser opens
    ``http://127.0.0.1:<web_port>``). :meth:`close` flushes and ends the server."""

    def __init__(self, case: str, dataset: str, connect: str | None = None,
                 serve_web: bool = False, web_port: int | None = None,
                 grpc_port: int | None = None):
        self.server = None
        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"{dataset}/{case}/live",
                                      send_properties=False)
        self.rec.set_log_time_enabled(False)
        self.rec.set_log_tick_enabled(False)
        urls = []
        if connect is not None:
            urls.append(connect or DEFAULT_URL)
        if serve_web:
            self.server, url = start_web_server(grpc_port, web_port)
            urls.append(url)
            w = web_port or 9090
            g = url.rsplit(":", 1)[1].split("/")[0]
            log.info("live view: web viewer at http://127.0.0.1:%d/?url=%s (server pid %d, "
                     "its data at %s; forward ports %d and %s to view from elsewhere)", w,
                     quote(url, safe=""), self.server.pid, url, w, g)
        if len(urls) == 1:
            self.rec.connect_grpc(urls[0])
        else:  # both: one stream, two sinks
            self.rec.set_sinks(*(rr.GrpcSink(u) for u in urls))
        for u in urls:
            log.info("live view: streaming %s/%s to %s", dataset, case, u)

    def close(self, keep_serving: bool = False) -> None:
        """Flush; with ``keep_serving`` wait (serving) until Ctrl-C or SIGTERM; end the
        server this process started."""
        import signal
        import time

        self.rec.flush()
        if self.server is None:
            return
        try:
            if keep_serving:
                def stop(signum, frame):
                    raise KeyboardInterrupt
                old = signal.signal(signal.SIGTERM, stop)
                log.info("live view: the case is done; serving until Ctrl-C")
                try:
                    while self.server.poll() is None:
                        time.sleep(0.5)
                except KeyboardInterrupt:
                    pass
                finally:
                    signal.signal(signal.SIGTERM, old)
        finally:
            self.rec.disconnect()  # nothing left to send to the server about to end
            end_group(self.server.pid)
            self.server.wait(timeout=10)
            self.server = None


class LiveView:
    """``on_segment`` of :func:`pipeline.sim.simulate.simulate`: logs each completed segment
    of the run to ``rec`` as the case's recording shows it."""

    def __init__(self, rec: rr.RecordingStream, case: str, vehicle: Vehicle,
                 basis_nc: str | Path, shapes_parquet: str | Path, attrs: dict,
                 options: RecordingOptions | None = None):
        self.rec, self.case, self.vehicle = rec, case, vehicle
        self.basis_nc, self.shapes_pq = Path(basis_nc), Path(shapes_parquet)
        with xr.open_dataset(self.basis_nc) as b:
            self.basis = b.load()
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
        self.attrs["controller"] = str(setup.resolved.controller)  # as the artifact's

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
            _log_static(rec, {**c.info(self.opts, self.cmax), "inputs": {}}, self.opts, c)
        # the flown path so far (static: replaced by the longer one each segment)
        step = max(1, int(round(1.0 / (self.opts.trajectory_rate_hz * self.Ts))))
        idx = np.unique(np.append(np.arange(0, k1, step), k1 - 1))
        rec.log("world/trajectory", rr.LineStrips3D([H.X[idx, :3]], colors=[C_TRAJ],
                                                    radii=[0.6], labels=["flown"]),
                static=True)
        # the info text: the run so far, its colour scale so far
        info = {**c.info(self.opts, self.cmax), "inputs": {}}
        rec.log("info", rr.TextDocument(
            _info_markdown(info, c.sim, c.basis, c.lim, np.array([0.0, (k1 - 1) * self.Ts]),
                           c.modes), media_type=rr.MediaType.MARKDOWN), static=True)
        _log_scene(rec, c, self.opts, self.cmax)
        _log_series(rec, c, self.opts)
        rec.flush()
        self.segments += 1
        self.samples = k1
        log.info("live view: %s to t = %.1f s sent", self.case, (k1 - 1) * self.Ts)
