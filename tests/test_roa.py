"""The region of attraction (pipeline/roa.py, docs/roa.md): the Latin hypercube covers
its box, the same seed gives the same starts, a start without perturbation is the case's
own run, a failing start is a row and not a crash, a bad roa section is refused naming
its key (tests/test_config_roa.py), and the physics: an open loop holds no perturbed start,
a designed law does."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.config import dataset_config, load_config
from pipeline.io import read_parquet_meta
from pipeline.options import CaseOptions, RoaBox, RoaOptions
from pipeline.roa import (
    COLUMNS,
    PERTURBATIONS,
    draw_starts,
    run_roa,
    run_stage,
    start_case,
    tracked_fractions,
)

from conftest import REPO

ZERO = RoaBox(*[(0.0, 0.0)] * 5)
SMALL = RoaBox(heading_deg=(-1.0, 1.0), lateral_m=(-0.3, 0.3), vertical_m=(0.0, 0.0),
               sideslip_deg=(0.0, 0.0), speed_error_m_s=(0.0, 0.0))
"""Starts a designed law recovers from (measured: sec_lqr below 2 mm from all four)."""
UNSTABLE_OBSERVER = {"controller": "sec", "observer_gain": 1000.0}
"""Lambda Ts = 10: the observer's estimate overflows after about 3 s (tests/test_failures.py)."""


def _cfg() -> dict:
    return load_config(REPO / "config.yaml")


# --- the starts ---------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 7, 64])
def test_the_latin_hypercube_puts_one_start_in_each_bin_of_every_range(n):
    box = RoaBox()
    s = draw_starts(box, n, seed=3)
    assert list(s["start"]) == list(range(n))
    for key, col in PERTURBATIONS.items():
        lo, hi = getattr(box, key)
        x = s[col].to_numpy()
        assert ((x >= lo) & (x <= hi)).all(), col
        if hi > lo:
            bins = np.floor((x - lo) / (hi - lo) * n).astype(int)
            assert sorted(bins) == list(range(n)), f"{col}: bins {sorted(bins)}"
        else:
            assert (x == lo).all(), col  # a fixed perturbation


def test_the_same_seed_gives_the_same_starts_and_another_seed_others():
    a = draw_starts(RoaBox(), 16, seed=20261224)
    pd.testing.assert_frame_equal(a, draw_starts(RoaBox(), 16, seed=20261224))
    b = draw_starts(RoaBox(), 16, seed=20261225)
    assert not np.allclose(a["heading_offset_deg"], b["heading_offset_deg"])


def test_a_start_moves_the_case_square_to_its_track():
    case = CaseOptions.from_dict({"controller": "sec"})  # the track at atan2(4, 3) = 53 deg
    row = {"heading_offset_deg": 2.0, "lateral_offset_m": 3.0, "vertical_offset_m": -1.5,
           "sideslip_deg": 4.0, "speed_error_m_s": 0.5}
    c = start_case(case, row, 42.0)
    d = np.array(c.initial_offset_m)
    track = np.array(case.reference_velocity_m_s) / np.linalg.norm(case.reference_velocity_m_s)
    assert d[:2] @ track[:2] == pytest.approx(0.0, abs=1e-12)  # square to the track
    assert track[0] * d[1] - track[1] * d[0] == pytest.approx(3.0)  # starboard (z down): +
    assert d[2] == -1.5
    assert c.initial_rotation_rad[2] == pytest.approx(math.radians(2.0))
    assert c.initial_sideslip_rad == pytest.approx(math.radians(4.0))
    assert c.initial_speed_error_m_s == 0.5 and c.duration_s == 42.0
    rest = start_case(case.replace(initial="rest"), row, 42.0)
    assert rest.initial_sideslip_rad == 0.0 and rest.initial_speed_error_m_s == 0.0


# --- the runs -----------------------------------------------------------------------


@pytest.mark.numeric
def test_a_start_without_perturbation_is_the_cases_own_run(reference_data):
    from pipeline.sim.simulate import simulate

    v, t, b = reference_data
    case = CaseOptions.from_dict({"controller": "lqr", "allocation": "constrained",
                                  "feedforward": "keep_restoring"})
    o = RoaOptions(n_starts=1, box=ZERO, duration_s=40.0)
    row = run_roa(v, t, b, {"sec_lqr": case}, o, threads=1).iloc[0]
    ds = simulate(v, t, b, case.replace(duration_s=40.0), name="sec_lqr").to_xarray()
    nominal = dict(zip(ds["metric"].values, ds["loop_metrics"].values))
    assert row["status"] == "ok" and ds.attrs["status"] == "ok"
    for k in ("rms_position_error_last100s_m", "rms_position_error_m",
              "final_position_error_m"):
        assert row[k] == nominal[k], k  # bit for bit: the same compiled loop
    # and a perturbed start is not the nominal run
    moved = run_roa(v, t, b, {"sec_lqr": case}, RoaOptions(n_starts=1, box=SMALL,
                                                           duration_s=40.0), threads=1)
    assert moved["rms_position_error_last100s_m"].iloc[0] != nominal[
        "rms_position_error_last100s_m"]


def test_a_failing_start_is_a_row_not_a_crash(reference_data):
    v, t, b = reference_data
    cases = {"sec": CaseOptions.from_dict({"controller": "sec"}),
             "bad": CaseOptions.from_dict(UNSTABLE_OBSERVER)}
    df = run_roa(v, t, b, cases, RoaOptions(n_starts=2, box=SMALL, duration_s=6.0),
                 threads=2)
    assert list(df.columns) == COLUMNS and len(df) == 4
    bad = df[df["case"] == "bad"]
    assert (bad["status"] != "ok").all() and not bad["tracked"].any()
    assert bad["status"].str.startswith("numerical failure").all()
    assert bad["stop_reason"].str.contains("observer_gain").all()
    good = df[df["case"] == "sec"]
    assert (good["status"] == "ok").all() and good["completed"].all()
    frac = tracked_fractions(df)
    assert frac.loc["bad", "roa_tracked_fraction"] == 0.0
    assert frac.loc["bad", "roa_starts"] == 2


def test_an_open_loop_holds_no_perturbed_start_and_the_designed_law_holds_them(
        reference_data):
    """Physics: without feedback nothing brings a start 2 to 5 m off the track back (over
    60 s; on the track itself the open loop stays within 6 mm, measured, so the fraction 0
    is the perturbations' doing); the designed LQR recovers over 300 s from heading offsets
    up to 1 deg and 0.3 m (the issue measured that 1 deg recovers)."""
    v, t, b = reference_data
    cfg = dataset_config(_cfg(), "reference")["cases"]
    ol = {"open_loop_low": CaseOptions.from_dict(cfg["open_loop_low"])}
    off = RoaBox(heading_deg=(-1.0, 1.0), lateral_m=(2.0, 5.0), vertical_m=(0.0, 0.0),
                 sideslip_deg=(0.0, 0.0), speed_error_m_s=(0.0, 0.0))
    df = run_roa(v, t, b, ol, RoaOptions(n_starts=4, box=off, duration_s=60.0), threads=2)
    assert tracked_fractions(df).loc["open_loop_low", "roa_tracked_fraction"] == 0.0
    assert (df["status"] == "ok").all() and (df["rms_position_error_last100s_m"] > 1.0).all()
    on = run_roa(v, t, b, ol, RoaOptions(n_starts=1, box=ZERO, duration_s=60.0), threads=1)
    assert on["tracked"].all()
    lqr = {"sec_lqr": CaseOptions.from_dict(cfg["sec_lqr"])}
    df = run_roa(v, t, b, lqr, RoaOptions(n_starts=4, box=SMALL, duration_s=300.0),
                 threads=2)
    assert tracked_fractions(df).loc["sec_lqr", "roa_tracked_fraction"] >= 0.75


def test_the_stage_writes_the_table_and_the_figure_whole_or_not_at_all(
        reference_processed, tmp_path, monkeypatch):
    ingest, fit = reference_processed / "ingest", reference_processed / "fit"
    cases = {"sec": {"controller": "sec"}, "sec_rest": {"controller": "sec", "initial": "rest"}}
    opts = {"n_starts": 3, "duration_s": 4.0, "seed": 5}
    out, fig = tmp_path / "metrics" / "roa.parquet", tmp_path / "figures" / "roa.png"
    run_stage(ingest, fit, cases, opts, out, fig, threads=2)
    df = pd.read_parquet(out)
    assert list(df.columns) == COLUMNS and len(df) == 6
    assert df.groupby("case").size().to_dict() == {"sec": 3, "sec_rest": 3}
    rest = df[df["case"] == "sec_rest"]
    assert rest["sideslip_deg"].isna().all() and rest["speed_error_m_s"].isna().all()
    pd.testing.assert_series_equal(  # every case from the same starts (paired)
        df[df["case"] == "sec"]["heading_offset_deg"].reset_index(drop=True),
        rest["heading_offset_deg"].reset_index(drop=True))
    meta = read_parquet_meta(out)
    assert meta["stage"] == "roa" and meta["options"]["roa"]["n_starts"] == 3
    assert set(meta["options"]["cases"]) == set(cases)
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    import pipeline.roa as roa

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    out2, fig2 = tmp_path / "b" / "roa.parquet", tmp_path / "b" / "roa.png"
    monkeypatch.setattr(roa, "write_parquet", broken)
    with pytest.raises(OSError):
        run_stage(ingest, fit, {"sec": cases["sec"]}, opts, out2, fig2, threads=1)
    assert not out2.exists() and not fig2.exists()
    assert list((tmp_path / "b").iterdir()) == []  # no temporary file left either


def test_the_metrics_stage_adds_each_cases_tracked_fraction(reference_processed, tmp_path):
    from pipeline.metrics import run_metrics
    from pipeline.sim.stage import run_case

    ingest, fit = reference_processed / "ingest", reference_processed / "fit"
    cases = {"sec": {"controller": "sec", "duration_s": 4.0},
             "ttc": {"controller": "ttc", "duration_s": 4.0}}
    sims = [run_case(ingest, fit, n, d, tmp_path / "sim" / f"{n}.nc") for n, d in cases.items()]
    roa = pd.DataFrame({"case": ["sec"] * 4, "tracked": [True, False, True, True]})
    roa.to_parquet(tmp_path / "roa.parquet")
    m = pd.read_parquet(run_metrics(REPO / "data/raw/reference", fit, sims, tmp_path / "m",
                                    roa=tmp_path / "roa.parquet")[0]).set_index("case")
    assert m.loc["sec", "roa_starts"] == 4 and m.loc["sec", "roa_tracked"] == 3
    assert m.loc["sec", "roa_tracked_fraction"] == 0.75
    assert m.loc["ttc", "roa_starts"] == 0 and np.isnan(m.loc["ttc", "roa_tracked_fraction"])
    assert "roa.parquet" in read_parquet_meta(tmp_path / "m" / "metrics.parquet")["inputs"]
