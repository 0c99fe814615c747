"""One failing case never takes a job, a sweep chunk or a batch down (issue 14).

A numerical failure inside the compiled loop (a non-finite observer estimate,
control demand, thrust command or allocation matrix) ends that case as a flagged
stop: the last good sample, its time and a reason, in the Dataset's attributes and
in the metrics row. A case whose setup fails numerically (an LQR design that does
not exist) gets its initial state alone and the reason. Nothing raises, nothing NaN
is written, and the other cases of a batch are the ones they would be alone.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.metrics import case_metrics
from pipeline.options import CaseOptions
from pipeline.sim import simulate as sim_mod
from pipeline.sim.batch import run_batch
from pipeline.sim.run_metrics import TRANSIENT_S
from pipeline.sim.simulate import SETUP_FAILED, simulate

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"
UNSTABLE_OBSERVER = {"controller": "sec", "observer_gain": 1000.0, "duration_s": 6.0}
"""Lambda Ts = 10: the paper observer's explicit update multiplies its error by -9 every
sample, so its estimate overflows after about 3 s and the thrust command becomes NaN."""


@pytest.fixture(scope="module")
def data(reference_data):
    return reference_data


WRENCH = ("applied_rms_", "fault_rms_", "observer_rms_error_")


def _assert_clean(ds: xr.Dataset) -> None:
    """Every value finite, but the wrench metrics of a run that stopped before their window
    (they are NaN: nothing was scored, pipeline.sim.run_metrics)."""
    window = min(TRANSIENT_S, 0.5 * ds.attrs["duration_requested_s"])
    early = ds.attrs.get("stopped_at_s", np.inf) <= window
    for name, v in ds.data_vars.items():
        if name == "loop_metrics":
            names = [str(m) for m in ds["metric"].values]
            wrench = np.array([n.startswith(WRENCH) for n in names])
            assert np.isfinite(v.values[~wrench]).all(), name
            assert np.isnan(v.values[wrench]).all() if early else \
                np.isfinite(v.values[wrench]).all(), name
            continue
        assert np.isfinite(v.values).all(), name


def test_an_unstable_observer_is_a_flagged_stop_with_a_hint(data):
    m, table, basis = data
    ds = simulate(m, table, basis, CaseOptions.from_dict(UNSTABLE_OBSERVER), name="bad").to_xarray()
    assert ds.attrs["completed"] == 0
    assert ds.attrs["status"].startswith("numerical failure")
    t_stop = ds.attrs["stopped_at_s"]
    assert 1.0 < t_stop < 6.0
    assert float(ds.time[-1]) == pytest.approx(t_stop - 0.01)  # the last good sample
    reason = ds.attrs["stop_reason"]
    assert f"at t = {t_stop:.2f} s" in reason
    assert "Lambda Ts = 10" in reason and "observer_gain" in reason
    _assert_clean(ds)
    row = case_metrics(ds)
    assert row["stop_reason"] == reason and row["stopped_at_s"] == t_stop
    assert not row["completed"]


@pytest.mark.parametrize("inject,status", [
    ("aero_nan", "the case's setup"),  # the trim meets the NaN forces first
    ("mount_nan", "the allocation's pseudo-inverse did not converge or B is not finite"),
    ("gain_inf", "non-finite control demand F_c"),
    ("fault_huge", "non-finite state"),
])
def test_injected_numerical_failures_end_the_case_flagged(data, monkeypatch, inject, status):
    """Garbage put into the plant or the controller by hand, each where a different
    check meets it first: the case stops, flagged; the Dataset holds only finite
    numbers (at least the initial state); the metrics row says why."""
    m, table, basis = data
    build_plant, build_controller = sim_mod.build_plant, sim_mod.build_controller

    def plant(*a, **k):
        P, fast = build_plant(*a, **k)
        if inject == "aero_nan":
            t = P.aero.table.copy()
            t[..., 2] = np.nan
            P = P._replace(aero=P.aero._replace(table=t))
        elif inject == "fault_huge":
            P = P._replace(fault=P.fault._replace(F=np.full_like(P.fault.F, 1e308)))
        return P, fast

    def controller(*a, **k):
        C = build_controller(*a, **k)
        if inject == "gain_inf":
            C = C._replace(law=C.law._replace(KP=np.full_like(C.law.KP, np.inf)))
        elif inject == "mount_nan":  # the controller's model of the mounts: its deformed B
            mt = C.model.mounts
            C = C._replace(model=C.model._replace(
                mounts=mt._replace(slope=np.full_like(mt.slope, np.nan))))
        return C

    monkeypatch.setattr(sim_mod, "build_plant", plant)
    monkeypatch.setattr(sim_mod, "build_controller", controller)
    ds = simulate(m, table, basis, CaseOptions.from_dict({"controller": "sec", "duration_s": 2.0}),
                  name=inject).to_xarray()
    assert ds.attrs["completed"] == 0
    assert status in ds.attrs["status"], ds.attrs["stop_reason"]
    assert ds.sizes["time"] >= 1
    _assert_clean(ds)
    assert case_metrics(ds)["stop_reason"] == ds.attrs["stop_reason"]


def _fail_lqr_design_when_thrust_n_is(monkeypatch, value: float) -> None:
    """Make the LQR design raise numpy's LinAlgError for weights with thrust_N == value
    (a Riccati equation without a stabilising solution, at one sweep point)."""
    import pipeline.sim.lqr as lqr

    design = lqr.design

    def failing(P, speed, psi, w=lqr.DEFAULT_WEIGHTS, *limits):
        if w.thrust_N == value:
            raise np.linalg.LinAlgError("Failed to find a finite solution.")
        return design(P, speed, psi, w, *limits)

    monkeypatch.setattr(lqr, "design", failing)


LQR = {"controller": "lqr", "allocation": "constrained", "feedforward": "keep_restoring",
       "duration_s": 6.0}


def test_a_setup_failure_gives_the_initial_state_and_the_reason(data, monkeypatch):
    m, table, basis = data
    _fail_lqr_design_when_thrust_n_is(monkeypatch, 151.0)
    case = CaseOptions.from_dict({**LQR, "lqr": {"thrust_N": 151.0}})
    ds = simulate(m, table, basis, case, name="no_design").to_xarray()
    assert ds.attrs["status"] == SETUP_FAILED and ds.attrs["completed"] == 0
    assert "LQR design at 5.0 m/s failed" in ds.attrs["stop_reason"]
    assert ds.sizes["time"] == 1
    np.testing.assert_allclose(ds["position"].values[0], [5.0, 7.0, 0.0])
    _assert_clean(ds)
    assert case_metrics(ds)["stopped_at_s"] == 0.0


def test_one_failing_case_does_not_take_the_batch_down(data, monkeypatch):
    """A batch of five: one case fails inside the loop, one in its setup. Five rows;
    the three others equal their single-case runs; the two failing ones flagged with
    their reasons."""
    m, table, basis = data
    _fail_lqr_design_when_thrust_n_is(monkeypatch, 151.0)
    good = {"ttc": {"controller": "ttc", "duration_s": 6.0},
            "sec": {"controller": "sec", "duration_s": 6.0},
            "lqr": LQR}
    bad = {"observer": UNSTABLE_OBSERVER, "no_design": {**LQR, "lqr": {"thrust_N": 151.0}}}
    names = ["ttc", "observer", "sec", "no_design", "lqr"]
    cases = {**good, **bad}
    opts = [CaseOptions.from_dict(cases[n]) for n in names]
    df = run_batch(m, table, basis, opts, names, threads=2).set_index("case")
    assert list(df.index) == names
    for n in good:
        ref = case_metrics(simulate(m, table, basis, CaseOptions.from_dict(good[n]),
                                    name=n).to_xarray())
        row = df.loc[n]
        assert row["completed"] and row["stop_reason"] == "ok"
        for c in ("simulated_s", "rms_position_error_m", "final_position_error_m",
                  "rms_yaw_error_rad", "saturation_fraction", "thrust_effort_N",
                  "rms_disp_mean_m"):
            assert row[c] == pytest.approx(ref[c], rel=1e-10, abs=1e-13), (n, c)
    alone = run_batch(m, table, basis, [opts[2]], ["sec"], threads=1).set_index("case")
    num = [c for c in alone.columns if alone[c].dtype.kind == "f"]
    assert np.array_equal(alone.loc["sec", num].to_numpy(float),
                          df.loc["sec", num].to_numpy(float), equal_nan=True)
    obs = df.loc["observer"]
    single = simulate(m, table, basis, opts[1], name="observer").to_xarray()
    assert not obs["completed"] and obs["status"].startswith("numerical failure")
    assert obs["stopped_at_s"] == pytest.approx(single.attrs["stopped_at_s"])
    assert obs["stop_reason"] == single.attrs["stop_reason"]
    nd = df.loc["no_design"]
    assert nd["status"] == SETUP_FAILED and "LQR design" in nd["stop_reason"]
    assert nd["simulated_s"] == 0.0


def test_one_failing_case_does_not_take_a_sweep_chunk_down(data, reference_processed,
                                                           tmp_path):
    from pipeline.sweeps import run_chunk

    spec = {"name": "fragile", "bases": ["sec"], "cases": {"sec": {"controller": "sec"}},
            "overrides": {"duration_s": 6.0}, "sampling": "grid",
            "parameters": {"observer_gain": [1.0, 1000.0]}, "chunk_size": 10}
    out = run_chunk(reference_processed / "ingest", reference_processed / "fit", spec, 0,
                    tmp_path / "chunk.parquet", threads=2)
    df = pd.read_parquet(out).set_index("observer_gain")
    assert len(df) == 2
    assert df.loc[1.0, "completed"] and df.loc[1.0, "stop_reason"] == "ok"
    assert not df.loc[1000.0, "completed"]
    assert "Lambda Ts = 10" in df.loc[1000.0, "stop_reason"]


@pytest.mark.slow
def test_a_failing_case_is_a_successful_sim_job(reference_processed, tmp_path):
    """The sim stage's command line, as a rule runs it: exit 0, the flagged artifact
    written, the reason in the log."""
    out = tmp_path / "sim" / "bad.nc"
    log = tmp_path / "bad.log"
    r = subprocess.run([sys.executable, "-m", "pipeline", "--log", str(log), "sim",
                        "--ingest-dir", str(reference_processed / "ingest"), "--fit-dir",
                        str(reference_processed / "fit"), "--case", "bad", "--options",
                        json.dumps(UNSTABLE_OBSERVER), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=REPO)
    assert r.returncode == 0, r.stderr[-2000:]
    with xr.open_dataset(out) as ds:
        assert ds.attrs["completed"] == 0 and "Lambda Ts = 10" in ds.attrs["stop_reason"]
    assert "numerical failure" in log.read_text()
