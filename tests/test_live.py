"""The live view (issue 27 §2): a case streamed to a running Rerun sink as it is simulated.

- The loop run in segments (pipeline.sim.loop.drive_segments) gives the artifact of the
  loop run in one call, number for number, and each segment is seen once, in order.
- ``python -m pipeline sim ... --connect URL`` against a sink started beforehand
  (``rerun --save`` listening on 127.0.0.1, its own process group): the data arrive
  (recording id, entities, the whole run on sim_time, the values of the artifact) and the
  NetCDF written is the one written without the flag. Every process the test starts is
  in its own process group, SIGKILLed on a hard wall-clock guard and always afterwards.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from test_recordings import read_chunks, recording, seconds, timed, vals  # noqa: F401

from pipeline.options import CaseOptions
from pipeline.recordings.live import group_alive
from pipeline.sim.simulate import simulate
from pipeline.sim.stage import load_inputs

from conftest import REPO

GUARD_S = 600  # a cold numba cache compiles the segmented loop first (about 2 min here)
CASE = {"controller": "sec", "duration_s": 12.0, "thrust_model": "paper",
        "mount_shapes": "axis"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _end(p: subprocess.Popen, grace_s: float = 5.0) -> None:
    """SIGTERM the process group of ``p``, SIGKILL it after ``grace_s``; reap ``p``."""
    for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and group_alive(p.pid):
            time.sleep(0.1)
        if not group_alive(p.pid):
            break
    try:
        p.wait(timeout=5)
    except subprocess.TimeoutExpired:
        pass


def test_segments_give_the_one_call_run_number_for_number(recording):  # noqa: F811
    root = recording["root"]
    vehicle, table, basis = load_inputs(root / "ingest", root / "fit")
    opts = CaseOptions.from_dict(CASE)
    whole = simulate(vehicle, table, basis, opts, name="sec").to_xarray()
    seen = []
    parts = simulate(vehicle, table, basis, opts, name="sec", segment_s=2.5,
                     on_segment=lambda H, k0, k1, st: seen.append((k0, k1, st))).to_xarray()
    for v in whole.data_vars:
        np.testing.assert_array_equal(parts[v].values, whole[v].values, err_msg=v)
    assert {k: str(v) for k, v in parts.attrs.items() if k != "wall_time_s"} == \
        {k: str(v) for k, v in whole.attrs.items() if k != "wall_time_s"}
    # 1201 samples in segments of 250: consecutive, each seen once, all OK
    n = whole.sizes["time"]
    assert [s[:2] for s in seen] == [(k, min(k + 250, n)) for k in range(0, n, 250)]
    assert all(s[2] == 0 for s in seen)


def test_sim_connect_streams_the_case_to_a_running_sink(recording, tmp_path):  # noqa: F811
    root = recording["root"]
    exe = Path(sys.executable).parent / "rerun"
    port = _free_port()
    sink_rrd = tmp_path / "sink.rrd"
    t_end = time.monotonic() + GUARD_S
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    procs: list[subprocess.Popen] = []

    def start(cmd, log):
        p = subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                             start_new_session=True, env=env, cwd=REPO)
        procs.append(p)
        return p

    def wait(p, what):
        try:
            p.wait(timeout=max(1.0, t_end - time.monotonic()))
        except subprocess.TimeoutExpired:
            pytest.fail(f"{what} did not finish within the {GUARD_S} s guard (killed)")
        return p.returncode

    base = [sys.executable, "-m", "pipeline", "sim", "--ingest-dir", str(root / "ingest"),
            "--fit-dir", str(root / "fit"), "--case", "sec", "--options", json.dumps(CASE)]
    try:
        sink = start([str(exe), "--save", str(sink_rrd), "--port", str(port), "--bind",
                      "127.0.0.1"], tmp_path / "sink.log")
        for _ in range(100):  # listening?
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert sink.poll() is None, (tmp_path / "sink.log").read_text()
            time.sleep(0.2)
        else:
            pytest.fail(f"the sink did not listen on {port}: {(tmp_path / 'sink.log').read_text()}")
        live = start(base + ["--out", str(tmp_path / "live.nc"), "--segment-s", "4",
                             "--recordings", json.dumps({"max_vertices": 100}),
                             "--connect", f"rerun+http://127.0.0.1:{port}/proxy"],
                     tmp_path / "live.log")
        assert wait(live, "the live run") == 0, (tmp_path / "live.log").read_text()[-3000:]
        plain = start(base + ["--out", str(tmp_path / "plain.nc")], tmp_path / "plain.log")
        assert wait(plain, "the plain run") == 0, (tmp_path / "plain.log").read_text()[-3000:]
        time.sleep(1.0)  # the sink writes what it received
        _end(sink)
    finally:
        for p in procs:
            _end(p, grace_s=1.0)
    for p in procs:
        assert not group_alive(p.pid), f"process group {p.pid} ({p.args[:3]}) still running"

    # the artifact is the one written without the flag
    with xr.open_dataset(tmp_path / "live.nc") as a, xr.open_dataset(tmp_path / "plain.nc") as b:
        a, b = a.load(), b.load()
    for v in b.data_vars:
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)
    log = (tmp_path / "live.log").read_text()
    assert log.count("live view: sec to t =") >= 3, log  # 12 s in segments of 4 s

    # what arrived: the case's live recording, the whole run, the artifact's values
    from rerun.chunk import RrdReader

    assert sink_rrd.is_file() and sink_rrd.stat().st_size > 10_000
    ids = {e.recording_id for e in RrdReader(sink_rrd).recordings()}
    assert "reference/sec/live" in ids, ids
    ch = read_chunks(sink_rrd)
    for e in ("/world/body", "/world/body/hull", "/world/body/thrust", "/timeseries/modal",
              "/timeseries/position", "/timeseries/thrust/f/applied"):
        assert e in ch, (e, sorted(ch))
    hull = timed(ch, "/world/body/hull")
    t_hull = seconds(hull["sim_time"])
    assert t_hull.min() == 0.0 and t_hull.max() == pytest.approx(CASE["duration_s"])
    assert len(np.asarray(hull["Mesh3D:vertex_positions"][0].as_py()).reshape(-1, 3)) == 100
    modal = timed(ch, "/timeseries/modal")
    tm = seconds(modal["sim_time"])
    assert tm.min() == 0.0 and tm.max() > CASE["duration_s"] - 0.1
    q = np.array([vals(modal["Scalars:scalars"], i) for i in range(modal.num_rows)])
    # min-max decimated and rounded to 2^-16 of each series' largest magnitude: the
    # extremes of q are the artifact's (to its single-precision storage and that step)
    qa = b["q"].values
    step = np.abs(qa).max(axis=0) * 2.0 ** -15
    assert np.all(np.abs(q.max(axis=0) - qa.max(axis=0)) <= step + 1e-6 * np.abs(qa).max(0))
    assert np.all(np.abs(q.min(axis=0) - qa.min(axis=0)) <= step + 1e-6 * np.abs(qa).max(0))
