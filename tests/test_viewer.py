"""The real Rerun viewer opens a recording, headless (issue 6 §1; issue 27).

The viewer (``rerun --headless --renderer vulkan``, Mesa's software Vulkan from
Debian's ``mesa-vulkan-drivers`` and ``libvulkan1``; ``scripts/system-deps.sh``)
is started and driven by this file run as a script (``python tests/test_viewer.py
<rrd> <out-dir> <time>``). The driver starts the viewer in its own process group,
writes the group's id to ``<out-dir>/viewer.pgid`` and ends that group in a
``finally`` (SIGTERM, then SIGKILL): after a normal run, on an error and on
SIGTERM/SIGHUP to the driver, also when run by hand. The test runs the driver in
its own process group, SIGKILLs it on a timeout and always afterwards, ends the
viewer's group too and checks it is gone, so it can never hang or leave a viewer.
The driver opens the recording, puts the time cursor late in the run, saves a
screenshot of the whole viewer and one of each 3-D view, and reports every view's
errors. The comparison recording's three hull views are found side by side in the
whole viewer's screenshot.

Set ``AIRSHIP_SKIP_VIEWER=1`` to skip it on a machine without the packages.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from pipeline.recordings.live import end_group, group_alive  # the driver's too

REPO = Path(__file__).resolve().parents[1]
ARTIFACTS = REPO / "test-artifacts"
GUARD_S = 120
LIVE_GUARD_S = 600  # the live case: a cold numba cache compiles the segmented loop first
VULKAN_PACKAGES = ("mesa-vulkan-drivers", "libvulkan1")


# --------------------------------------------------------------------------------------------
# the driver (runs in a child process group)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _raise_exit(signum, frame):  # SIGTERM/SIGHUP to the driver: unwind, run the finally
    raise SystemExit(128 + signum)


def start_viewer(out: Path, port: int) -> subprocess.Popen:
    """The headless viewer in its own process group, its group id written to
    ``out/viewer.pgid`` (so that whoever kills the driver can end it too)."""
    exe = Path(sys.executable).parent / "rerun"
    subprocess.run([str(exe), "analytics", "disable"], check=False, capture_output=True,
                   timeout=30)
    with open(out / "viewer.log", "w") as log:
        viewer = subprocess.Popen([str(exe), "--headless", "--renderer", "vulkan", "--bind",
                                   "127.0.0.1", "--port", str(port), "--window-size",
                                   "1920x1080", "--hide-welcome-screen"],
                                  stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    (out / "viewer.pgid").write_text(str(viewer.pid))
    return viewer


def drive(rrd: Path | str, out: Path, t_late: float) -> dict:
    """Start a headless viewer, open ``rrd`` at ``t_late`` s, screenshot it, report; the
    viewer's process group is ended on the way out, whatever happens."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _raise_exit)
    viewer = start_viewer(out, port := _free_port())
    try:
        return _drive(viewer, port, rrd, out, t_late)
    finally:
        end_group(viewer.pid)
        viewer.wait(timeout=10)


def _drive(viewer: subprocess.Popen, port: int, rrd: Path | str, out: Path,
           t_late: float) -> dict:
    from rerun.experimental import ViewerClient

    url = f"rerun+http://127.0.0.1:{port}/proxy"
    client = None
    for _ in range(120):
        if viewer.poll() is not None:
            raise RuntimeError(f"the viewer exited with status {viewer.returncode}; "
                               f"see {out / 'viewer.log'}")
        try:
            client = ViewerClient(url)
            client.get_state()
            break
        except Exception:
            client = None
            time.sleep(0.5)
    if client is None:
        raise RuntimeError("the viewer did not answer within 60 s")
    client.open(str(rrd))
    for _ in range(120):
        st = client.get_state()
        if not st.loading and st.recordings and st.recordings[0].timelines:
            break
        time.sleep(0.5)
    client.set_time("sim_time", duration=t_late, play_state="paused")
    time.sleep(2.0)
    client.save_screenshot(str(out / "viewer.png"))
    st = client.get_state()
    views = [{"view_id": str(v.view_id), "class": v.view_class, "name": v.name,
              "origin": v.origin, "visible": v.visible,
              "reports": [{"severity": r.severity, "summary": r.summary, "details": r.details}
                          for r in v.reports]} for v in st.views]
    shots = {}
    for v in st.views:
        if v.view_class == "3D":
            slug = "".join(ch if ch.isalnum() else "_" for ch in v.name.lower())
            p = out / f"view_{slug}.png"
            p.write_bytes(client.take_screenshot(v.view_id))
            shots[v.name] = str(p)
    rec = st.recordings[0] if st.recordings else None
    errors = [e.message for e in client.get_logs() if e.level == "ERROR"]
    result = {"views": views, "view_shots": shots, "viewer_errors": errors,
              "viewer_version": st.viewer_version,
              "recordings": len(st.recordings),
              "timeline": rec.current_timeline if rec else None,
              "time": rec.current_time if rec else None}
    try:
        client.quit(wait=True, timeout=5.0)
    except Exception:
        pass
    return result


if __name__ == "__main__":
    src = sys.argv[1]  # a .rrd file, or a server's rerun+http:// address (kept as given)
    res = drive(src if "://" in src else Path(src), Path(sys.argv[2]), float(sys.argv[3]))
    (Path(sys.argv[2]) / "result.json").write_text(json.dumps(res, indent=1))
    sys.exit(0)


# --------------------------------------------------------------------------------------------
# the test

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from test_recordings import compared, recording  # noqa: E402, F401 - fixtures


def _missing_packages() -> list[str]:
    if shutil.which("dpkg-query") is None:
        return []  # not Debian: let the viewer itself tell
    out = []
    for p in VULKAN_PACKAGES:
        r = subprocess.run(["dpkg-query", "-W", "-f=${Status}", p], capture_output=True,
                           text=True)
        if "install ok installed" not in r.stdout:
            out.append(p)
    return out


def _run_guarded(cmd: list[str], timeout: float, out: Path) -> subprocess.CompletedProcess:
    """Run the driver ``cmd`` in its own process group; on timeout and always afterwards
    SIGKILL that group and end the viewer's (its own group: ``out/viewer.pgid``)."""
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    try:
        out_text, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out_text, _ = p.communicate()
        pytest.fail(f"the viewer driver did not finish within {timeout} s (killed); "
                    f"output:\n{out_text[-3000:]}")
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # the driver and anything left in its group
        except ProcessLookupError:
            pass
        pgid = out / "viewer.pgid"
        if pgid.is_file():
            end_group(int(pgid.read_text()), grace_s=1.0)  # the viewer and its launcher
    return subprocess.CompletedProcess(cmd, p.returncode, out_text, "")


def _shoot(rrd: Path, out: Path, t_late: float) -> dict:
    """Screenshots of ``rrd`` at ``t_late`` through the driver (guarded), the artifacts
    copied to test-artifacts/ with ``prefix``; the driver's result, after checking that
    no process it started is left."""
    r = _run_guarded([sys.executable, __file__, str(rrd), str(out), repr(t_late)], GUARD_S,
                     out)
    assert r.returncode == 0, f"viewer driver failed:\n{r.stdout[-3000:]}"
    pgid = int((out / "viewer.pgid").read_text())
    assert not group_alive(pgid), f"the viewer's process group {pgid} is still running"
    return json.loads((out / "result.json").read_text())


def _keep(out: Path, prefix: str = "") -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    for f in out.glob("*"):  # kept for a human to look at (git-ignored)
        name = f.name if f.name.startswith("view") else f"viewer_{f.name}"
        shutil.copy(f, ARTIFACTS / f"{prefix}{name}")


def _needs_viewer() -> None:
    if os.environ.get("AIRSHIP_SKIP_VIEWER") == "1":
        pytest.skip("AIRSHIP_SKIP_VIEWER=1")
    missing = _missing_packages()
    if missing:
        pytest.fail(f"Debian package(s) {missing} missing: the headless viewer needs a "
                    "software Vulkan renderer; run scripts/system-deps.sh (as root), or set "
                    "AIRSHIP_SKIP_VIEWER=1 to skip this test")


def _gray(png: Path, f: int = 1) -> np.ndarray:
    """The image as grey levels, averaged over f x f blocks."""
    from PIL import Image

    with Image.open(png) as im:
        a = np.asarray(im.convert("L"), dtype=float)
    h, w = (a.shape[0] // f) * f, (a.shape[1] // f) * f
    return a[:h, :w].reshape(h // f, f, w // f, f).mean(axis=(1, 3))


def _locate(view_png: Path, whole_png: Path, f: int = 4) -> tuple[int, int, float]:
    """Where one view's own screenshot sits in the whole viewer's: (x, y) of its top left
    corner in pixels and the normalised cross-correlation there (1: identical)."""
    from scipy.signal import fftconvolve

    t, img = _gray(view_png, f)[2:-2, 2:-2], _gray(whole_png, f)
    tz = t - t.mean()
    num = fftconvolve(img, tz[::-1, ::-1], mode="valid")
    ones = np.ones_like(t)
    s1, s2 = fftconvolve(img, ones, mode="valid"), fftconvolve(img ** 2, ones, mode="valid")
    ncc = num / (np.sqrt(np.maximum(s2 - s1 ** 2 / t.size, 1e-9)) * np.sqrt((tz ** 2).sum()))
    y, x = np.unravel_index(np.argmax(ncc), ncc.shape)
    return int(x * f) - 2 * f, int(y * f) - 2 * f, float(ncc[y, x])


def _content_fraction(png: Path) -> tuple[float, float]:
    """Fraction of pixels differing from the view's background, and the pixel std."""
    from PIL import Image

    with Image.open(png) as im:
        a = np.asarray(im.convert("RGB"), dtype=float)
    h, w, _ = a.shape
    inner = a[h // 10: -h // 10, w // 10: -w // 10]  # skip title bar and borders
    flat = inner.reshape(-1, 3)
    vals, counts = np.unique((flat // 8).astype(int), axis=0, return_counts=True)
    bg = vals[np.argmax(counts)] * 8 + 4
    differs = np.abs(flat - bg).max(axis=1) > 24
    return float(differs.mean()), float(flat.std())


def test_viewer_shows_the_recording_late_in_the_run(recording, tmp_path):  # noqa: F811
    _needs_viewer()
    summary = recording["summary"]
    t_late = summary.t_start + 0.9 * (summary.t_end - summary.t_start)
    out = tmp_path / "viewer"
    out.mkdir()
    try:
        res = _shoot(summary.path, out, t_late)
    finally:
        _keep(out)
    assert (out / "viewer.png").stat().st_size > 10_000
    # the cursor sits where we put it, on the recording's own timeline
    assert res["timeline"] == "sim_time"
    assert res["time"] == pytest.approx(t_late * 1e9, rel=1e-6, abs=1e6)
    # every view of the default blueprint is there and healthy
    names = {v["name"] for v in res["views"]}
    assert {"Hull in body axes", "Trajectory", "Position vs reference (m)",
            "Thrust f (N) and limits", "Observer D vs fault: forces (N)"} <= names
    assert len(res["views"]) == 12
    bad = [(v["name"], rep) for v in res["views"] for rep in v["reports"]
           if rep["severity"] == "error"]
    assert not bad, f"views report errors: {bad}"
    assert not res["viewer_errors"], f"viewer logged errors: {res['viewer_errors']}"
    # the 3-D views show something (hull, arrows, paths), not an empty background
    assert set(res["view_shots"]) == {"Hull in body axes", "Trajectory"}
    frac, std = _content_fraction(Path(res["view_shots"]["Hull in body axes"]))
    assert frac > 0.05 and std > 10, (frac, std)


def test_viewer_shows_the_comparison_side_by_side(compared, tmp_path):  # noqa: F811
    _needs_viewer()
    names = compared["names"]
    t_late = 0.9 * 30.0
    out = tmp_path / "comparison"
    out.mkdir()
    try:
        res = _shoot(compared["path"], out, t_late)
    finally:
        _keep(out, prefix="comparison_")
    assert res["recordings"] == 1  # one recording: the cases share the views and the cursor
    assert res["timeline"] == "sim_time"
    assert res["time"] == pytest.approx(t_late * 1e9, rel=1e-6, abs=1e6)
    bad = [(v["name"], rep) for v in res["views"] for rep in v["reports"]
           if rep["severity"] == "error"]
    assert not bad, f"views report errors: {bad}"
    assert not res["viewer_errors"], f"viewer logged errors: {res['viewer_errors']}"
    hulls = [f"Hull: {n}" for n in names]
    assert set(res["view_shots"]) == {*hulls, "Trajectories"}
    series = {v["name"] for v in res["views"] if v["class"] == "TimeSeries"}
    assert {"Position error |p - p_ref| (m)", "Pitch (deg)",
            "Modal coordinate q1y (m kg^1/2)", "Total thrust sum f (N)"} <= series
    # each hull view shows a hull (not a blank background), and not the same picture
    shots = {h: Path(res["view_shots"][h]) for h in hulls}
    for h, p in shots.items():
        frac, std = _content_fraction(p)
        assert frac > 0.05 and std > 10, (h, frac, std)
    g = {h: _gray(p) for h, p in shots.items()}
    hh, ww = min(a.shape[0] for a in g.values()), min(a.shape[1] for a in g.values())
    for i, a in enumerate(hulls):
        for b in hulls[i + 1:]:
            diff = float(np.abs(g[a][:hh, :ww] - g[b][:hh, :ww]).mean())
            assert diff > 0.5, (a, b, diff)  # three controllers, three states at 27 s
    # side by side in the whole viewer: each view's own screenshot found in it, on one row
    # at the top, left to right in the comparison's order, not overlapping
    whole = out / "viewer.png"
    H, W = _gray(whole).shape
    at = {h: _locate(p, whole) for h, p in shots.items()}
    for h, (_, _, score) in at.items():
        assert score > 0.8, (h, at)
    xs, ys = [at[h][0] for h in hulls], [at[h][1] for h in hulls]
    assert max(ys) - min(ys) <= 8, at
    assert max(ys) + g[hulls[0]].shape[0] <= 0.6 * H, at
    assert all(xs[i + 1] - xs[i] >= 0.9 * ww for i in range(len(xs) - 1)), at
    assert xs[0] >= -16 and xs[-1] + ww <= W + 16, at


def test_live_view_served_to_a_web_viewer_reaches_the_viewer(recording, tmp_path):  # noqa: F811
    """``sim --serve-web --keep-serving``: the web viewer's page is served on 127.0.0.1,
    the real viewer connected to the served stream shows the case's live recording, and
    SIGTERM ends the command and the server it started."""
    import re
    import urllib.request

    _needs_viewer()
    root = recording["root"]
    grpc, web = _free_port(), _free_port()
    case = {"controller": "sec", "duration_s": 12.0, "thrust_model": "paper",
            "mount_shapes": "axis"}
    log_path = tmp_path / "sim.log"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    sim = subprocess.Popen(
        [sys.executable, "-m", "pipeline", "sim", "--ingest-dir", str(root / "ingest"),
         "--fit-dir", str(root / "fit"), "--case", "sec", "--options", json.dumps(case),
         "--recordings", "{}", "--out", str(tmp_path / "sec.nc"), "--segment-s", "4",
         "--serve-web", "--grpc-port", str(grpc), "--web-port", str(web), "--keep-serving"],
        stdout=open(log_path, "w"), stderr=subprocess.STDOUT, start_new_session=True,
        env=env, cwd=REPO)
    server = None
    out = tmp_path / "live"
    out.mkdir()
    try:
        deadline = time.monotonic() + LIVE_GUARD_S
        while "serving until" not in log_path.read_text():
            assert sim.poll() is None, log_path.read_text()[-3000:]
            assert time.monotonic() < deadline, "the case did not finish within the guard"
            time.sleep(0.5)
        text = log_path.read_text()
        server = int(re.search(r"server pid (\d+)", text).group(1))
        with urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
        try:
            res = _shoot(f"rerun+http://127.0.0.1:{grpc}/proxy", out, 10.0)
        finally:
            _keep(out, prefix="live_")
        assert res["recordings"] == 1 and res["timeline"] == "sim_time"
        assert {"Hull in body axes", "Position vs reference (m)"} <= {v["name"] for v in
                                                                     res["views"]}
        frac, std = _content_fraction(Path(res["view_shots"]["Hull in body axes"]))
        assert frac > 0.05 and std > 10, (frac, std)
        # SIGTERM: the command ends, and with it the server it started
        os.killpg(sim.pid, signal.SIGTERM)
        assert sim.wait(timeout=30) == 0, log_path.read_text()[-3000:]
        t_end = time.monotonic() + 10
        while group_alive(server) and time.monotonic() < t_end:
            time.sleep(0.2)
        assert not group_alive(server), f"the server's process group {server} is still running"
    finally:
        end_group(sim.pid, grace_s=1.0)
        if server is not None:
            end_group(server, grace_s=1.0)
        try:
            sim.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
    import xarray as xr

    with xr.open_dataset(tmp_path / "sec.nc") as ds:  # written before serving on
        assert ds.attrs["status"] == "ok" and float(ds["time"][-1]) == 12.0
