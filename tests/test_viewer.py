"""The real Rerun viewer opens a recording, headless (issue 6 §1).

The viewer (``rerun --headless --renderer vulkan``, Mesa's software Vulkan from
Debian's ``mesa-vulkan-drivers`` and ``libvulkan1``; ``scripts/system-deps.sh``)
is started and driven by this file run as a script (``python tests/test_viewer.py
<rrd> <out-dir> <time>``) in its own process group; the test SIGKILLs the group
on a timeout and always afterwards, so it can never hang. The driver opens the
recording, puts the time cursor late in the run, saves a screenshot of the
whole viewer and one of the 3-D view, and reports every view's errors.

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

REPO = Path(__file__).resolve().parents[1]
ARTIFACTS = REPO / "test-artifacts"
GUARD_S = 120
VULKAN_PACKAGES = ("mesa-vulkan-drivers", "libvulkan1")


# --------------------------------------------------------------------------------------------
# the driver (runs in a child process group)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def drive(rrd: Path, out: Path, t_late: float) -> dict:
    """Start a headless viewer, open ``rrd`` at ``t_late`` s, screenshot it, report."""
    from rerun.experimental import ViewerClient

    exe = Path(sys.executable).parent / "rerun"
    subprocess.run([str(exe), "analytics", "disable"], check=False, capture_output=True,
                   timeout=30)
    port = _free_port()
    log = open(out / "viewer.log", "w")
    viewer = subprocess.Popen([str(exe), "--headless", "--renderer", "vulkan", "--bind",
                               "127.0.0.1", "--port", str(port), "--window-size", "1920x1080",
                               "--hide-welcome-screen"],
                              stdout=log, stderr=subprocess.STDOUT)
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
              "timeline": rec.current_timeline if rec else None,
              "time": rec.current_time if rec else None}
    try:
        client.quit(wait=True, timeout=5.0)
    except Exception:
        pass
    if viewer.poll() is None:
        viewer.terminate()
    return result


if __name__ == "__main__":
    res = drive(Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3]))
    (Path(sys.argv[2]) / "result.json").write_text(json.dumps(res, indent=1))
    sys.exit(0)


# --------------------------------------------------------------------------------------------
# the test

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from test_recordings import recording  # noqa: E402, F401 - fixture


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


def _run_guarded(cmd: list[str], timeout: float) -> subprocess.CompletedProcess:
    """Run ``cmd`` in its own process group; SIGKILL the group on timeout and afterwards."""
    p = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        pytest.fail(f"the viewer driver did not finish within {timeout} s (killed); "
                    f"output:\n{out[-3000:]}")
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # the viewer and its launcher, always
        except ProcessLookupError:
            pass
    return subprocess.CompletedProcess(cmd, p.returncode, out, "")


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
    if os.environ.get("AIRSHIP_SKIP_VIEWER") == "1":
        pytest.skip("AIRSHIP_SKIP_VIEWER=1")
    missing = _missing_packages()
    if missing:
        pytest.fail(f"Debian package(s) {missing} missing: the headless viewer needs a "
                    "software Vulkan renderer; run scripts/system-deps.sh (as root), or set "
                    "AIRSHIP_SKIP_VIEWER=1 to skip this test")
    summary = recording["summary"]
    t_late = summary.t_start + 0.9 * (summary.t_end - summary.t_start)
    out = tmp_path / "viewer"
    out.mkdir()
    r = _run_guarded([sys.executable, __file__, str(summary.path), str(out), repr(t_late)],
                     GUARD_S)
    ARTIFACTS.mkdir(exist_ok=True)
    for f in out.glob("*"):  # kept for a human to look at (git-ignored)
        shutil.copy(f, ARTIFACTS / (f.name if f.name.startswith("view") else f"viewer_{f.name}"))
    assert r.returncode == 0, f"viewer driver failed:\n{r.stdout[-3000:]}"
    res = json.loads((out / "result.json").read_text())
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
