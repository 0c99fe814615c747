"""Metrics and claims: computed on short cases, and the claim logic on crafted metrics."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.metrics import case_metrics, claims_markdown, claims_table
from pipeline.options import CaseOptions
from pipeline.sim.simulate import simulate


@pytest.fixture(scope="module")
def short_cases(reference_data):
    m, table, basis = reference_data
    out = {}
    for name, ctrl in (("ttc", "ttc"), ("sec", "sec")):
        out[name] = simulate(m, table, basis,
                             CaseOptions.from_dict({"controller": ctrl, "duration_s": 30.0}),
                             name=name)
    return out, basis


def test_case_metrics_follow_the_data(short_cases):
    cases, _ = short_cases
    ds = cases["ttc"]
    row = case_metrics(ds)
    e = (ds["X_ref"] - ds["X"]).sel(channel=["x", "y", "z"]).values
    np.testing.assert_allclose(row["rms_position_error_m"],
                               np.sqrt(np.mean(np.sum(e**2, axis=1))))
    d = np.linalg.norm(ds["mount_displacement"].values, axis=2)
    np.testing.assert_allclose(row["rms_disp_T1_m"], np.sqrt(np.mean(d[:, 0] ** 2)))
    assert 0.0 <= row["saturation_fraction"] <= 1.0
    assert row["final_pitch_rad"] == pytest.approx(float(ds["X"].sel(channel="theta")[-1]))


def _crafted(ratio, sec_rms, ttc_rms):
    base = {"completed": True, "status": "ok", "simulated_s": 300.0, "saturation_fraction": 0.5,
            "final_pitch_rad": 0.1, "altitude_change_m": 3.0, "observer_rms_error_rel": 0.01,
            "observer_rms_error_force_N": 1.0, "observer_rms_error_moment_N_m": 1.0,
            "fault_rms_force_N": 1.0, "fault_rms_moment_N_m": 1.0}
    ttc = dict(base, case="ttc", rms_disp_mean_m=0.1, rms_position_error_m=ttc_rms)
    sec = dict(base, case="sec", rms_disp_mean_m=0.1 * ratio, rms_position_error_m=sec_rms,
               final_pitch_rad=-0.58)
    return pd.DataFrame([ttc, sec])


def test_claims_hold_and_fail_as_the_numbers_say(short_cases):
    _, basis = short_cases
    good = claims_table(_crafted(0.1, 0.81, 1.0), basis).set_index("claim")
    bad = claims_table(_crafted(0.9, 1.5, 1.0), basis).set_index("claim")
    k_disp = next(c for c in good.index if "mount displacement" in c)
    k_rms = next(c for c in good.index if "RMS position error over TTC" in c)
    assert good.loc[k_disp, "holds"] and not bad.loc[k_disp, "holds"]
    assert good.loc[k_rms, "holds"] and not bad.loc[k_rms, "holds"]
    assert "+19.0 %" in good.loc[k_rms, "pipeline"]
    k_unc = next(c for c in good.index if "no control authority" in c)
    assert good.loc[k_unc, "holds"]  # the paper's basis on the reference: Fy, q1y, q2y
    md = claims_markdown(good.reset_index(), "reference")
    assert md.count("\n| ") == len(good) + 1


def test_metrics_of_real_short_runs_make_a_claims_table(short_cases):
    cases, basis = short_cases
    m = pd.DataFrame([case_metrics(ds) for ds in cases.values()])
    c = claims_table(m, basis)
    assert {"claim", "paper", "pipeline", "holds", "note"} <= set(c.columns)
    assert len(c) >= 8
    assert isinstance(cases["sec"], xr.Dataset)
