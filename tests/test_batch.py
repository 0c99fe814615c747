"""The batched simulator (pipeline.sim.batch) against the single-case path.

The batch runs each case through the very compiled function a single case runs
(pipeline.sim.loop.drive, without histories), so its rows equal the single case's loop
metrics exactly. And those metrics, accumulated sample by sample inside the loop
(pipeline.sim.run_metrics), must equal an independent NumPy computation from the single
case's histories (:func:`history_metrics`, here): anything beyond summation order
(1e-15 relative) is a bug: a sample counted twice or missed, a state one step late, the
rejected state of a diverged run counted, the wrong window for the last 100 s.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pipeline.metrics import case_metrics
from pipeline.options import CaseOptions
from pipeline.sim.batch import run_batch
from pipeline.sim.run_metrics import TRANSIENT_S
from pipeline.sim.simulate import simulate

CASES = {
    # PD, undeformed allocation, saturating
    "ttc": {"controller": "ttc", "duration_s": 20.0},
    # deformed pseudo-inverse, paper observer, from a 1-cos gust across the track
    "sec_gust": {"controller": "sec", "duration_s": 20.0,
                 "wind": {"type": "gust", "amplitude_m_s": 2.0, "start_s": 2.0,
                          "length_m": 20.0, "azimuth_deg": 90.0}},
    # designed gains, constrained allocation, turbulence, full thrust model, heavy
    "lqr_turb": {"controller": "lqr", "allocation": "constrained",
                 "feedforward": "keep_restoring", "duration_s": 20.0, "heaviness_N": 50.0,
                 "thrust_model": "full", "wind": {"type": "turbulence", "sigma_m_s": 0.5,
                                                  "seed": 3}},
    # diverges: a 5 cm position bound is left within the first second
    "diverges": {"controller": "sec", "duration_s": 20.0, "bounds": [0.05, 100.0, 10.0, 1e4]},
    # long enough at a coarse rate for the last-100 s window to exclude samples
    "window": {"controller": "sec_pitch", "allocation": "prioritized",
               "feedforward": "keep_restoring", "duration_s": 130.0, "Ts_s": 0.05,
               "zeta": 0.05},
}
@pytest.fixture(scope="module")
def data(reference_data):
    return reference_data


def history_metrics(ds: xr.Dataset) -> dict:
    """The loop's metrics computed again from the histories with NumPy."""
    t = ds["time"].values
    e = (ds["X_ref"] - ds["X"]).values
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    pos = np.linalg.norm(e[:, :3], axis=1)
    theta = ds["X"].sel(channel="theta").values
    z = ds["position"].sel(axis="z").values
    d = np.linalg.norm(ds["mount_displacement"].values, axis=2)
    sat = ds["saturated"].values
    f = ds["f"].values
    out = {
        "rms_position_error_m": np.sqrt(np.mean(pos**2)),
        "rms_position_error_last100s_m": np.sqrt(np.mean(pos[t >= t[-1] - 100] ** 2)),
        "final_position_error_m": pos[-1], "max_position_error_m": pos.max(),
        "rms_yaw_error_rad": np.sqrt(np.mean(e[:, 5] ** 2)), "final_yaw_error_rad": e[-1, 5],
        "final_pitch_rad": theta[-1], "max_abs_pitch_rad": np.abs(theta).max(),
        "altitude_change_m": -(z[-1] - z[0]), "max_altitude_change_m": np.abs(z - z[0]).max(),
        "saturation_fraction": sat.any(axis=1).mean(),
        "saturation_fraction_per_propeller": sat.mean(),
        "thrust_effort_N": f.sum(axis=1).mean(), "rms_disp_mean_m": np.sqrt(np.mean(d**2)),
        "final_disp_mean_m": d[-1].mean(), "max_disp_m": d.max(),
    }
    for i, p in enumerate(map(str, ds["propeller"].values)):
        out[f"rms_disp_{p}_m"] = np.sqrt(np.mean(d[:, i] ** 2))
        out[f"max_disp_{p}_m"] = d[:, i].max()
    for m in map(str, ds["mode"].values):
        q = ds["q"].sel(mode=m).values
        out[f"rms_{m}"] = np.sqrt(np.mean(q**2))
        out[f"max_abs_{m}"] = np.abs(q).max()
    # the wrench metrics' window: after the transient, or the second half of a short run
    after = t >= min(TRANSIENT_S, 0.5 * ds.attrs["duration_requested_s"])
    fault = ds["fault_theory"].values[after]
    parts = {"force_N": slice(0, 3), "moment_N_m": slice(3, 6), "modal": slice(6, None)}
    for name, w in (("applied", ds["applied_wrench"].values[after]), ("fault", fault),
                    ("observer_rms_error", ds["D"].values[after] - fault)):
        for part, cols in parts.items():
            key = f"{name}_{part}" if name.startswith("observer") else f"{name}_rms_{part}"
            if not after.any():
                out[key] = np.nan
            elif w[:, cols].size == 0:  # a rigid plant has no modal forces
                out[key] = 0.0
            else:
                out[key] = np.sqrt(np.mean(w[:, cols] ** 2))
    return out


@pytest.fixture(scope="module")
def both(data):
    m, table, basis = data
    opts = [CaseOptions.from_dict(d) for d in CASES.values()]
    batch = run_batch(m, table, basis, opts, list(CASES), threads=2).set_index("case")
    single = {n: simulate(m, table, basis, o, name=n).to_xarray() for n, o in zip(CASES, opts)}
    return batch, single


@pytest.mark.parametrize("name", list(CASES))
def test_batch_metrics_equal_the_single_case_path(both, name):
    batch, single = both
    ds = single[name]
    ref = case_metrics(ds)
    row = batch.loc[name]
    assert row["status"] == ref["status"]
    assert bool(row["completed"]) == ref["completed"]
    loop = dict(zip(map(str, ds["metric"].values), ds["loop_metrics"].values))
    hist = history_metrics(ds)
    for c, want in hist.items():
        assert row[c] == loop[c] or (np.isnan(row[c]) and np.isnan(loop[c])), c
        if not (c.startswith("observer_") and not ds.attrs["observer"]):
            # the same compiled code, the same numbers (without an observer the metrics
            # table leaves its error NaN; the loop scores D = 0)
            assert row[c] == ref[c] or (np.isnan(row[c]) and np.isnan(ref[c])), c
        assert row[c] == pytest.approx(want, rel=1e-10, abs=1e-13, nan_ok=True), c
    assert row["simulated_s"] == ref["simulated_s"]
    if ds.attrs["completed"]:
        assert np.isnan(row["stopped_at_s"])
        assert row["stop_reason"] == ref["stop_reason"] == "ok"
    else:
        assert row["stopped_at_s"] == pytest.approx(ds.attrs["stopped_at_s"])
        assert row["stop_reason"] == ref["stop_reason"] == ds.attrs["stop_reason"]


def test_the_cases_exercise_what_they_are_meant_to(both):
    """Guards the test itself: a divergence, saturation, a last-100 s window that is not
    the whole run."""
    batch, _ = both
    assert not batch.loc["diverges", "completed"]
    assert batch.loc["diverges", "simulated_s"] < 2.0
    assert batch.loc["ttc", "saturation_fraction"] > 0
    w = batch.loc["window"]
    assert w["simulated_s"] > 100 + 5 and w["completed"]
    assert w["rms_position_error_last100s_m"] != pytest.approx(w["rms_position_error_m"])
    # the plant's full thrust model against the controller's paper model: a real fault
    assert w["fault_rms_moment_N_m"] > 1e-3 * w["applied_rms_moment_N_m"] > 0
    assert np.isnan(batch.loc["diverges", "fault_rms_force_N"])  # stopped before 20 s
    assert batch["completed"].sum() >= 3


def test_batch_result_does_not_depend_on_order_or_threads(data, both):
    m, table, basis = data
    batch, _ = both
    names = ["lqr_turb", "diverges", "ttc"]
    opts = [CaseOptions.from_dict(CASES[n]) for n in names]
    again = run_batch(m, table, basis, opts, names, threads=1).set_index("case")
    num = [c for c in again.columns if again[c].dtype.kind == "f"]
    for n in names:
        a, b = again.loc[n, num].to_numpy(float), batch.loc[n, num].to_numpy(float)
        assert np.array_equal(a, b, equal_nan=True), n


def test_threads_run_every_case_once_and_log_progress(data, caplog):
    """The thread pool hands out cases a few at a time: every row is filled by its own
    case (identical cases give identical rows; a skipped case would leave zeros, a row
    written by two threads would still match, so the count in the log is checked too),
    and progress is logged with counts that rise to the total."""
    import logging
    import re

    m, table, basis = data
    n = 24
    opts = [CaseOptions.from_dict({"controller": "ttc", "duration_s": 1.0}) for _ in range(n)]
    with caplog.at_level(logging.INFO, logger="pipeline.sim.batch"):
        df = run_batch(m, table, basis, opts, threads=2)
    num = [c for c in df.columns if df[c].dtype.kind == "f"]
    rows = df[num].to_numpy(float)
    assert (rows[:, num.index("simulated_s")] == 1.0).all()
    assert np.array_equal(rows, np.repeat(rows[:1], n, axis=0), equal_nan=True)
    done = [int(g) for g in re.findall(r"batch: (\d+)/24 cases", caplog.text)]
    assert done == sorted(done) and done[-1] == n and len(done) >= 5


def test_a_failing_thread_stops_the_batch():
    """The scheduler on its own (a stand-in for the case runner): when one thread's
    cases fail, the error reaches the caller and the other thread takes no more cases,
    instead of running the rest of a 1,000-case batch first."""
    import time

    import pipeline.sim.batch as batch

    taken = []
    out = np.zeros(400)

    def run(i):
        taken.append(i)
        if i == 8:
            raise RuntimeError("case 8 failed")
        time.sleep(0.0025)
        out[i] = 1.0

    with pytest.raises(RuntimeError, match="case 8 failed"):
        batch._run_parallel(run, 400, 2)  # 50 chunks of 8 on 2 threads
    assert 9 <= len(taken) <= 32
    assert out.sum() < 400 / 10
