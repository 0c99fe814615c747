"""Metrics and claims: computed on short cases, and the claim logic on crafted metrics.

The crafted runs are built from the claims' own thresholds (pipeline.claims: TRACK_M,
FACTOR, SATURATES, ...), never from numbers a run of this code produced: each test moves
one quantity across one edge of a tolerance or a precondition and checks the verdict.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline import claims as cl
from pipeline.claims import FAILS, HOLDS, NOT_TESTABLE, VERDICTS, claims_table
from pipeline.metrics import case_metrics, claims_markdown, comparison_table, mount_ratios
from pipeline.options import CaseOptions, ClaimsOptions, option_fields
from pipeline.sim.simulate import simulate

PROPS = ("T1", "T2", "T3")
MODES = ("q1y", "q2y", "q1z", "q2z")


@pytest.fixture(scope="module")
def short_cases(reference_data):
    m, table, basis = reference_data
    out = {}
    for name, ctrl in (("ttc", "ttc"), ("sec", "sec")):
        out[name] = simulate(m, table, basis,
                             CaseOptions.from_dict({"controller": ctrl, "duration_s": 30.0}),
                             name=name).to_xarray()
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
    t = ds["time"].values
    q = ds["q"].sel(mode="q1z").values[t >= t[-1] - 50.0]
    assert row["std_last50s_q1z"] == pytest.approx(q.std())
    sec = case_metrics(cases["sec"])  # the applied thrust's RMS, beside the fault's
    assert sec["applied_rms_force_N"] > 0 and np.isfinite(sec["applied_rms_moment_N_m"])
    # TTC has no observer: no observer error; its thrust and fault are scored all the same
    assert np.isnan(row["observer_rms_error_force_N"]) and row["applied_rms_force_N"] > 0
    assert row["fault_rms_moment_N_m"] > 0  # the plant's outrigger shapes against axis ones


# --------------------------------------------------------------------------------------------
# crafted runs
# --------------------------------------------------------------------------------------------


def run(case: str, **over) -> dict:
    """A run that completed 300 s and tracked (well inside TRACK_M), saturating half the
    time, every quantity a claim reads present."""
    r = {"case": case, "status": "ok", "completed": True, "simulated_s": 300.0,
         "stopped_at_s": math.nan, "rms_position_error_m": 0.1 * cl.TRACK_M,
         "rms_position_error_last100s_m": 0.1 * cl.TRACK_M, "final_yaw_error_rad": 0.0,
         "final_pitch_rad": 0.0, "initial_pitch_rad": 0.0, "altitude_change_m": 0.0,
         "max_altitude_change_m": 0.0,
         "saturation_fraction": 0.5, "rms_disp_mean_m": 0.01, "steady_pitch_rad": 0.0,
         "pitch_std_last50s_rad": 0.0, "observer_rms_error_force_N": math.nan,
         "observer_rms_error_moment_N_m": math.nan, "fault_rms_force_N": math.nan,
         "fault_rms_moment_N_m": math.nan, "applied_rms_force_N": math.nan,
         "applied_rms_moment_N_m": math.nan}
    for p in PROPS:
        r[f"rms_disp_{p}_m"] = 0.01
    for m in MODES:
        r.update({f"rms_{m}": 0.1, f"steady_{m}": 0.0, f"std_last50s_{m}": 0.0,
                  f"corr_yaw_{m}": 0.0, f"corr_pitch_{m}": 0.0})
    r.update(over)
    return r


LOST = {"rms_position_error_m": 90 * cl.TRACK_M, "rms_position_error_last100s_m": 90 * cl.TRACK_M}
"""A run that completed but lost the track."""
TUMBLED = {"completed": False, "status": "pitch within 1 deg of +-90 deg", "simulated_s": 83.0,
           "stopped_at_s": 83.0, "final_pitch_rad": 1.55}


def table(*runs: dict, basis=None, **kw) -> pd.DataFrame:
    return claims_table(pd.DataFrame(list(runs)), basis, **kw).set_index("claim")


def row(t: pd.DataFrame, text: str) -> pd.Series:
    hits = [c for c in t.index if text in c]
    assert len(hits) == 1, (text, hits)
    return t.loc[hits[0]]


def verdict(t, text) -> str:
    return row(t, text)["verdict"]


SEC_PITCH = "SEC pitch settles about -0.58 rad"


@pytest.mark.parametrize("pitch,expected", [
    (-0.58, HOLDS), (-0.58 * cl.FACTOR * 0.99, HOLDS), (-0.58 / cl.FACTOR * 1.01, HOLDS),
    (-0.58 * cl.FACTOR * 1.01, FAILS), (-0.58 / cl.FACTOR * 0.99, FAILS), (+0.58, FAILS),
    (0.0, FAILS)])
def test_sec_pitch_is_judged_against_its_band(pitch, expected):
    t = table(run("sec", final_pitch_rad=pitch), run("ttc"))
    assert verdict(t, SEC_PITCH) == expected
    assert "-0.29" in row(t, SEC_PITCH)["tolerance"]  # the band is stated in the table


@pytest.mark.parametrize("bad", [LOST, TUMBLED, {"rms_position_error_last100s_m":
                                                 cl.TRACK_M * 1.01}])
def test_a_claim_about_how_a_run_ends_needs_a_run_that_tracked(bad):
    # the review's case: a pitch in the band at the end of a run that lost the track
    t = table(run("sec", **{**bad, "final_pitch_rad": -0.40}), run("ttc"))
    r = row(t, SEC_PITCH)
    assert r["verdict"] == NOT_TESTABLE and not r["holds"]
    assert r["precondition_met"] == "no" and r["single_run_value"] == pytest.approx(-0.40)
    assert "sec" in r["note"]
    assert verdict(t, "SEC tracks the trajectory") == FAILS  # the failure is stated there


def test_opposite_pitch_signs_need_two_tracked_runs_with_a_sign():
    k = "opposite sign (sec vs ttc)"
    ok = table(run("sec", final_pitch_rad=-0.3), run("ttc", final_pitch_rad=0.2))
    assert verdict(ok, k) == HOLDS
    same = table(run("sec", final_pitch_rad=-0.3), run("ttc", final_pitch_rad=-0.2))
    assert verdict(same, k) == FAILS
    tiny = table(run("sec", final_pitch_rad=-0.3),
                 run("ttc", final_pitch_rad=0.5 * cl.PITCH_SIGN_RAD))
    assert verdict(tiny, k) == FAILS
    # the review's case: TTC tumbled to 89 deg, so its sign says nothing
    tumbled = table(run("sec", final_pitch_rad=-0.3), run("ttc", **TUMBLED))
    assert verdict(tumbled, k) == NOT_TESTABLE
    assert "ttc stopped at 83 s" in row(tumbled, k)["note"]


@pytest.mark.parametrize("who", ["ttc", "sec"])
def test_saturation_needs_more_than_a_nonzero_fraction(who):
    k = "Thrust saturates in TTC (ttc)" if who == "ttc" else "Thrust saturates in SEC"
    for frac, expected in ((1.0, HOLDS), (cl.SATURATES, HOLDS), (0.9 * cl.SATURATES, FAILS),
                           (1e-3, FAILS), (0.0, FAILS)):
        t = table(run("sec"), run("ttc"), run(who, saturation_fraction=frac))
        assert verdict(t, k) == expected, frac
    t = table(run("sec"), run("ttc"), run(who, saturation_fraction=1.0, **LOST))
    assert verdict(t, k) == NOT_TESTABLE  # a run that tumbles saturates trivially


def test_the_19_percent_has_a_band_and_a_zero_denominator():
    k = "RMS position error over TTC by 19 % (sec vs ttc)"
    e = cl.TRACK_M / 10

    def v(sec_e, ttc_e=e, **ttc):
        return row(table(run("sec", rms_position_error_m=sec_e),
                         run("ttc", **{"rms_position_error_m": ttc_e, **ttc})), k)

    assert v(0.81 * e)["verdict"] == HOLDS and "+19.0 %" in v(0.81 * e)["pipeline"]
    assert v(e * (1 - 0.19 * cl.FACTOR * 0.99))["verdict"] == HOLDS
    assert v(e * (1 - 0.19 * cl.FACTOR * 1.01))["verdict"] == FAILS  # far better than claimed
    assert v(e * (1 - 0.19 / cl.FACTOR * 0.99))["verdict"] == FAILS  # better, not by enough
    assert v(1.5 * e)["verdict"] == FAILS  # SEC worse
    zero = v(0.0, ttc_e=0.0)
    assert zero["verdict"] == NOT_TESTABLE and "below" in zero["note"]
    assert "undefined" in zero["definition"]  # the zero-denominator rule is in the table
    assert v(0.81 * e, rms_position_error_last100s_m=90 * cl.TRACK_M)["verdict"] == NOT_TESTABLE
    assert v(0.81 * e, **TUMBLED)["verdict"] == NOT_TESTABLE  # no reference run
    diverged = row(table(run("sec", **TUMBLED), run("ttc")), k)
    assert diverged["verdict"] == FAILS and "sec stopped" in diverged["pipeline"]


def test_mount_displacement_ratio_band_and_zero_reference():
    k = "about 10 % of TTC's (sec vs ttc)"
    for r, expected in ((0.10, HOLDS), (0.10 / cl.FACTOR * 1.01, HOLDS), (0.9, FAILS),
                        (0.10 / cl.FACTOR * 0.99, FAILS)):
        t = table(run("sec", rms_disp_mean_m=0.01 * r), run("ttc", rms_disp_mean_m=0.01))
        assert verdict(t, k) == expected, r
    zero = table(run("sec", rms_disp_mean_m=0.001), run("ttc", rms_disp_mean_m=0.0))
    assert verdict(zero, k) == NOT_TESTABLE and np.isnan(row(zero, k)["single_run_value"])
    lost = table(run("sec", rms_disp_mean_m=0.001, **LOST), run("ttc", rms_disp_mean_m=0.01))
    assert verdict(lost, k) == NOT_TESTABLE


def test_tracking_with_pitch_control_is_absolute_not_relative_to_a_failed_sec():
    # the review's case: two failed runs compared with each other made it "hold"
    both_lost = table(run("sec", **LOST), run("ttc"), run("sec_pitch", **LOST))
    assert verdict(both_lost, "tracking still fine") == FAILS
    fine = table(run("sec", **LOST), run("ttc"), run("sec_pitch"))
    assert verdict(fine, "tracking still fine") == HOLDS
    # the claims that need both tracked are not testable, not failed
    assert verdict(fine, "nearly ineffective") == NOT_TESTABLE


def test_pitch_control_ineffective_needs_saturation_and_a_pitch_to_remove():
    k = "nearly ineffective"
    sat = {"saturation_fraction": 1.0}
    t = table(run("sec", final_pitch_rad=-0.5), run("ttc"),
              run("sec_pitch", final_pitch_rad=-0.45, **sat))
    assert verdict(t, k) == HOLDS
    t = table(run("sec", final_pitch_rad=-0.5), run("ttc"),
              run("sec_pitch", final_pitch_rad=-0.05, **sat))
    assert verdict(t, k) == FAILS  # the pitch control removed it
    t = table(run("sec", final_pitch_rad=-0.5), run("ttc"),
              run("sec_pitch", final_pitch_rad=-0.45, saturation_fraction=0.0))
    assert verdict(t, k) == NOT_TESTABLE  # not "under saturation"
    t = table(run("sec", final_pitch_rad=0.0), run("ttc"),
              run("sec_pitch", final_pitch_rad=0.0, **sat))
    assert verdict(t, k) == NOT_TESTABLE and "below" in row(t, k)["note"]  # 0 / 0


def test_observer_is_scored_against_a_fault_that_exists():
    k = "observer estimate converges"
    base = {"applied_rms_force_N": 1000.0, "applied_rms_moment_N_m": 1e4,
            "observer_rms_error_moment_N_m": 0.0, "fault_rms_moment_N_m": 0.0}
    f = 100.0
    for err, expected in ((0.5 * cl.OBSERVER_TOL * f, HOLDS), (2 * cl.OBSERVER_TOL * f, FAILS)):
        t = table(run("sec", fault_rms_force_N=f, observer_rms_error_force_N=err, **base),
                  run("ttc"))
        assert verdict(t, k) == expected
    # the paper's thrust model: the theoretical fault is zero by construction
    t = table(run("sec", fault_rms_force_N=0.0, observer_rms_error_force_N=1.0, **base),
              run("ttc"))
    assert verdict(t, k) == NOT_TESTABLE and "no fault to estimate" in row(t, k)["note"]


def test_open_loop_claims():
    ok = {"final_yaw_error_rad": 2 * cl.YAW_DIVERGES_RAD, "pitch_std_last50s_rad": 0.0,
          "steady_pitch_rad": 0.02,
          "corr_yaw_q1y": 0.9, "corr_pitch_q1z": -0.9, "steady_q1z": 0.5,
          "std_last50s_q1z": 0.01}
    t = table(run("open_loop_low", **ok), run("ttc"), run("sec"))
    for k in ("(open_loop_low): yaw diverges", "(open_loop_low): pitch settles",
              "(open_loop_low): yaw correlates", "(open_loop_low): steady q_z"):
        assert verdict(t, k) == HOLDS, k
    assert verdict(t, "(open_loop_high): yaw diverges") == NOT_TESTABLE  # not run
    bad = dict(ok, final_yaw_error_rad=0.5 * cl.YAW_DIVERGES_RAD,
               pitch_std_last50s_rad=2 * cl.SETTLED_REL * 0.02, corr_yaw_q1y=0.1,
               std_last50s_q1z=0.5 / cl.OFFSET_SNR * 2)
    t = table(run("open_loop_low", **bad))
    for k in ("yaw diverges", "pitch settles", "yaw correlates", "steady q_z"):
        assert verdict(t, f"(open_loop_low): {k}") == FAILS, k
    # correlation with a constant signal is undefined, not zero
    t = table(run("open_loop_low", **dict(ok, corr_yaw_q1y=math.nan, corr_yaw_q2y=math.nan)))
    assert verdict(t, "(open_loop_low): yaw correlates") == NOT_TESTABLE


def test_absent_cases_are_not_testable_and_the_ttc_readings_appear_when_run():
    t = table(run("sec"), run("ttc"))
    r = row(t, "tracking still fine")
    assert r["verdict"] == NOT_TESTABLE and "not run on this dataset: sec_pitch" in r["note"]
    assert not [c for c in t.index if "ttc_rigid" in c]
    t2 = table(run("sec"), run("ttc", **TUMBLED), run("ttc_rigid"))
    assert verdict(t2, "TTC tracks the trajectory (ttc:") == FAILS
    assert verdict(t2, "TTC tracks the trajectory (ttc_rigid") == HOLDS
    assert verdict(t2, "19 % (sec vs ttc_rigid)") == FAILS  # equal errors: not 19 % better
    assert verdict(t2, "19 % (sec vs ttc)") == NOT_TESTABLE
    assert len(t2) == len(t) + 6  # the reading's three TTC claims and three comparisons


def test_every_row_states_tolerance_precondition_and_a_three_valued_verdict(short_cases):
    _, basis = short_cases
    t = claims_table(pd.DataFrame([run("sec"), run("ttc"), run("sec_pitch"),
                                   run("open_loop_low"), run("open_loop_high")]), basis)
    assert set(t["verdict"]) <= set(VERDICTS)
    assert (t["holds"] == (t["verdict"] == HOLDS)).all()
    assert t["holds"].map(type).eq(bool).all()  # pipeline.compare sums it
    for col in ("tolerance", "precondition", "definition", "quantity"):
        assert t[col].str.len().gt(5).all(), col
    assert {"claim", "paper", "pipeline", "holds", "note", "cases"} <= set(t.columns)
    assert any("ensemble" in c for c in t.columns)
    k = next(c for c in t["claim"] if "no control authority" in c)
    # the model's axis shapes have Fy, q1y, q2y zero by construction; the default plant's
    # outrigger mounts bend the hull laterally with differential x-thrust (u_x = -y w')
    assert t.set_index("claim").loc[k, "verdict"] == FAILS
    paper_plant = claims_table(pd.DataFrame([run("ttc", mount_shapes="axis")]), basis)
    assert paper_plant.set_index("claim").loc[k, "verdict"] == HOLDS
    md = claims_markdown(t, "reference")
    assert md.count("\n| ") == len(t) + 1
    n = t["verdict"].value_counts()
    assert f"{n.get(HOLDS, 0)} hold, {n.get(FAILS, 0)} fail" in md


# --------------------------------------------------------------------------------------------
# ensembles on crafted members
# --------------------------------------------------------------------------------------------


def _members(pitches, lost=0):
    out = [run("sec", final_pitch_rad=p) for p in pitches]
    out += [run("sec", final_pitch_rad=-0.58, **LOST) for _ in range(lost)]
    return pd.DataFrame([dict(r, kind="member", member=k, chaotic=True, chaos_rel=1.0)
                         for k, r in enumerate(out)])


def _ens(members, chaotic=True):
    nominal = pd.DataFrame([dict(run("sec"), kind="nominal", member=-1, chaotic=chaotic,
                                 chaos_rel=1.0 if chaotic else 1e-6),
                            dict(run("ttc"), kind="nominal", member=-1, chaotic=False,
                                 chaos_rel=1e-6)])
    return pd.concat([nominal, members], ignore_index=True)


def test_a_chaotic_claim_is_the_ensemble_fraction_not_the_single_run():
    # the single run is in the band; most perturbed starts are not
    single = run("sec", final_pitch_rad=-0.58)
    ens = _ens(_members([-0.58] * 10 + [+0.5] * 20))
    r = row(table(single, run("ttc"), ensembles=ens), SEC_PITCH)
    assert r["single_run_verdict"] == HOLDS and r["verdict"] == FAILS
    assert (r["ensemble_size"], r["ensemble_testable"], r["ensemble_holds"]) == (30, 30, 10)
    assert r["ensemble_fraction"] == pytest.approx(1 / 3)
    assert r["ensemble_p10"] < 0 < r["ensemble_p90"] and r["chaotic"].startswith("yes")
    assert r["judged_by"] == "ensemble of 30 starts"
    # and the other way round
    ens = _ens(_members([-0.6] * 29 + [0.5]))
    r = row(table(run("sec", final_pitch_rad=0.5), run("ttc"), ensembles=ens), SEC_PITCH)
    assert r["single_run_verdict"] == FAILS and r["verdict"] == HOLDS
    # the fraction counts only the starts whose precondition holds
    ens = _ens(_members([-0.6] * 12, lost=4))
    r = row(table(single, run("ttc"), ensembles=ens), SEC_PITCH)
    assert (r["ensemble_testable"], r["ensemble_fraction"], r["verdict"]) == (12, 1.0, HOLDS)


def test_an_ensemble_that_mostly_lost_the_track_is_not_testable():
    ens = _ens(_members([-0.6] * 3, lost=13))
    opts = ClaimsOptions(min_testable_fraction=0.5)
    r = row(table(run("sec", final_pitch_rad=-0.6), run("ttc"), ensembles=ens, options=opts),
            SEC_PITCH)
    assert r["verdict"] == NOT_TESTABLE and "3 of 16 starts" in r["note"]


def test_holds_fraction_is_the_threshold_and_marginal_fractions_are_flagged():
    ens = _ens(_members([-0.6] * 16 + [0.6] * 4))  # 80 %
    for thr, expected in ((0.8, HOLDS), (0.85, FAILS)):
        r = row(table(run("sec"), run("ttc"), ensembles=ens,
                      options=ClaimsOptions(holds_fraction=thr)), SEC_PITCH)
        assert r["verdict"] == expected and "marginal" in r["note"]
    ens = _ens(_members([-0.6] * 20))
    assert "marginal" not in row(table(run("sec"), run("ttc"), ensembles=ens), SEC_PITCH)["note"]


def test_the_observer_claim_of_a_chaotic_case_is_judged_over_its_ensemble():
    """The loop scores the fault and the observer's error at every sample, so the batch
    has them: the claim is the ensemble's, not the single run's."""
    base = {"applied_rms_force_N": 1000.0, "applied_rms_moment_N_m": 1e4,
            "observer_rms_error_moment_N_m": 0.0, "fault_rms_moment_N_m": 0.0,
            "fault_rms_force_N": 100.0, "observer_rms_error_force_N": 1.0}
    good = _members([-0.6] * 20)
    bad = good.assign(observer_rms_error_force_N=60.0)  # 60 % of the fault: fails
    for members, single, expected in ((good, base, HOLDS), (bad, base, FAILS)):
        for k, v in base.items():
            if k not in ("observer_rms_error_force_N",) or members is good:
                members[k] = v
        t = table(run("sec", **single), run("ttc"), ensembles=_ens(members))
        r = row(t, "observer estimate converges")
        assert r["single_run_verdict"] == HOLDS
        assert r["verdict"] == expected and r["judged_by"] == "ensemble of 20 starts", r


def test_history_claims_of_chaotic_cases_are_not_testable_and_others_single_run():
    ens = _ens(_members([-0.6] * 20))
    t = table(run("sec"), run("ttc"), ensembles=ens)
    r = row(t, "TTC tracks the trajectory (ttc")  # ttc probed, not chaotic
    assert r["chaotic"] == "no" and r["judged_by"] == "single run"
    r = row(table(run("sec"), run("ttc")), "TTC tracks the trajectory (ttc")
    assert r["chaotic"] == "not measured" and "chaos not measured" in r["note"]
    # a claim on SEC against TTC takes each member of SEC with TTC's single run
    r = row(t, "opposite sign (sec vs ttc)")
    assert r["judged_by"] == "ensemble of 20 starts"


# --------------------------------------------------------------------------------------------
# the comparison's ratios
# --------------------------------------------------------------------------------------------


def _variants(ttc_disp, best_disp):
    rows = []
    for case, disp in (("ttc", ttc_disp), ("sec", [0.01] * 3), ("sec_lqr", best_disp)):
        r = run(case, rms_disp_mean_m=float(np.sqrt(np.mean(np.square(disp)))))
        r.update({f"rms_disp_{p}_m": d for p, d in zip(PROPS, disp)},
                 observer_rms_error_rel=0.0)
        rows.append(r)
    return pd.DataFrame(rows)


def test_worst_mount_ratio_leaves_out_mounts_on_the_clamped_span():
    m = _variants([0.01, 0.0, 0.02], [0.005, 0.003, 0.004])
    r = mount_ratios(m.set_index("case"), "sec_lqr", "ttc", list(PROPS))
    assert r["excluded"] == ["T2"] and r["worst"] == pytest.approx(0.5)
    comp = comparison_table(m).set_index("metric")
    w = comp.loc["RMS mount displacement / TTC's, worst mount"]
    assert w["best_value"] == pytest.approx(0.5) and w["meets_target"]
    assert "left out: T2" in w["note"] and "clamped span" in w["note"]
    rms = comp.loc["RMS mount displacement / TTC's, RMS over the mounts"]
    assert np.isfinite(rms["best_value"]) and rms["meets_target"]
    # TTC's own column: its values where the row is a value, 1 where a ratio to it
    assert w["ttc"] == rms["ttc"] == 1.0
    m.loc[m.case == "ttc", ["rms_position_error_m", "saturation_fraction"]] = [1.25, 0.75]
    comp = comparison_table(m).set_index("metric")
    assert comp.loc["RMS position error, on-track start, 300 s (m)", "ttc"] == 1.25
    assert comp.loc["saturation fraction", "ttc"] == 0.75
    # a mount below 1 % of the largest is left out too; none left: undefined, not met
    r = mount_ratios(_variants([0.01, 1e-5, 0.02], [0.005] * 3).set_index("case"), "sec_lqr",
                     "ttc", list(PROPS))
    assert r["excluded"] == ["T2"]
    comp = comparison_table(_variants([0.0] * 3, [0.005] * 3)).set_index("metric")
    w = comp.loc["RMS mount displacement / TTC's, worst mount"]
    assert np.isnan(w["best_value"]) and not w["meets_target"]


def test_metrics_of_real_short_runs_make_a_claims_table(short_cases):
    cases, basis = short_cases
    m = pd.DataFrame([case_metrics(ds) for ds in cases.values()])
    c = claims_table(m, basis)
    assert {"claim", "paper", "pipeline", "holds", "note", "verdict", "tolerance",
            "precondition", "ensemble_fraction"} <= set(c.columns)
    assert len(c) >= 20
    assert isinstance(cases["sec"], xr.Dataset)
    assert set(c["verdict"]) <= set(VERDICTS)


def test_claims_options_agree_with_the_schema():
    from pipeline.config import schema

    s = schema()["properties"]["claims"]
    assert s["additionalProperties"] is False
    assert sorted(s["properties"]) == sorted(option_fields(ClaimsOptions))
    assert not [k for k, v in s["properties"].items() if "default" in v]  # one place
    assert ClaimsOptions.from_dict({"ensemble_size": 4}).ensemble_size == 4
    from pipeline.errors import ConfigError

    with pytest.raises(ConfigError):
        ClaimsOptions.from_dict({"ensemble_sise": 4})


def test_the_report_page_shows_verdict_tolerance_and_ensemble(reference_processed, tmp_path,
                                                              short_cases):
    from pipeline.report import write_tables

    from conftest import REPO

    _, basis = short_cases
    metrics = tmp_path / "metrics"
    metrics.mkdir()
    m = pd.DataFrame([run("sec"), run("ttc")])
    m.to_parquet(metrics / "metrics.parquet")
    claims_table(m, basis).to_parquet(metrics / "claims.parquet")
    pd.DataFrame({"metric": ["x"]}).to_parquet(metrics / "comparison.parquet")
    out = write_tables(REPO / "data" / "raw" / "reference", reference_processed / "ingest",
                       metrics, tmp_path / "report")
    page = out["claims"].read_text()
    for col in ("verdict", "tolerance", "precondition", "ensemble_fraction"):
        assert f"<th>{col}</th>" in page, col
    assert "not testable" in page and "<th>definition</th>" not in page
