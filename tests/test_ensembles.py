"""Ensembles of perturbed starts on small real batches (pipeline.ensembles, pipeline.claims).

Short runs of the reference dataset: the paper's SEC, whose pinv allocation of the
deformed B under saturation makes it chaotic within seconds, and a TTC that never
saturates (its rigid rows only, on the paper's plant: the thrust model and the axis
shapes the controller assumes), which is not. Nothing here is a number of this code's own runs: the
checks are the defining properties (a linear response scales with the perturbation, a
chaotic one does not; two ensembles with different seeds agree within the binomial
error of their fractions).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.claims import NOT_TESTABLE, VERDICTS, claims_table
from pipeline.ensembles import (
    CHAOS_METRICS,
    SMALL,
    chaos_measure,
    perturbations,
    perturbed,
    run_ensembles,
    run_stage,
)
from pipeline.io import read_parquet_meta
from pipeline.options import CaseOptions, ClaimsOptions
from pipeline.sim.batch import run_batch

from conftest import REPO

REF_RAW = REPO / "data" / "raw" / "reference"

SHORT = {"sec": {"controller": "sec", "duration_s": 30.0},
         "ttc": {"controller": "ttc", "allocation_rows": "rigid", "thrust_model": "paper",
                 "mount_shapes": "axis", "duration_s": 30.0}}
N = 16


def test_perturbations_have_the_stated_size_and_are_seeded():
    dp, dr = perturbations(8, 1e-3, 2e-3, seed=7)
    np.testing.assert_allclose(np.linalg.norm(dp, axis=1), 1e-3)
    np.testing.assert_allclose(np.linalg.norm(dr, axis=1), 2e-3)
    dp2, dr2 = perturbations(20, 1e-3, 2e-3, seed=7)
    np.testing.assert_array_equal(dp2[:8], dp)  # member k does not depend on the size
    np.testing.assert_array_equal(dr2[:8], dr)
    assert not np.allclose(perturbations(8, 1e-3, 2e-3, seed=8)[0], dp)
    case = CaseOptions.from_dict({"controller": "ttc", "initial_offset_m": [1.0, 0.0, 0.0]})
    p = perturbed(case, dp[0], dr[0])
    np.testing.assert_allclose(np.subtract(p.initial_offset_m, (1.0, 0.0, 0.0)), dp[0])
    np.testing.assert_allclose(p.initial_rotation_rad, dr[0])


def test_chaos_measure_on_crafted_probes():
    nom = {m: 1.0 for m in CHAOS_METRICS} | {"status": "ok"}
    lin = [(1.0, nom | {"final_pitch_rad": 1.02}), (SMALL, nom | {"final_pitch_rad": 1.00002})]
    c = chaos_measure(nom, lin)
    assert c["chaos_rel"] == pytest.approx(0.02) and c["chaos_metric"] == "final_pitch_rad"
    assert c["chaos_rel_small"] == pytest.approx(2e-5) and not c["status_changed"]
    sat = [(1.0, nom | {"final_pitch_rad": 1.02}), (SMALL, nom | {"final_pitch_rad": 0.99})]
    assert chaos_measure(nom, sat)["chaos_rel_small"] == pytest.approx(0.01)
    # a value below its floor is compared with the floor (0.01 rad), not with itself
    tiny = nom | {"final_pitch_rad": 1e-9}
    assert chaos_measure(tiny, [(1.0, tiny | {"final_pitch_rad": 2e-9})])["chaos_rel"] < 1e-6
    assert chaos_measure(nom, [(1.0, nom | {"status": "diverged"})])["status_changed"]


@pytest.fixture(scope="module")
def probed(reference_data):
    vehicle, table, basis = reference_data
    cases = {n: CaseOptions.from_dict(d) for n, d in SHORT.items()}
    df = run_ensembles(vehicle, table, basis, cases, ClaimsOptions(ensemble_size=N), threads=2)
    return df, cases


def test_the_probe_finds_sec_chaotic_and_ttc_not(probed):
    df, _ = probed
    c = df.drop_duplicates("case").set_index("case")
    o = ClaimsOptions()
    assert c.loc["sec", "chaotic"] and not c.loc["ttc", "chaotic"]
    assert c.loc["sec", "chaos_rel"] > o.chaos_threshold
    # TTC's response is linear: a thousandth of the probe, about a thousandth of the change
    assert c.loc["ttc", "linear"] and not c.loc["sec", "linear"]
    assert c.loc["ttc", "chaos_rel_small"] < 10 * SMALL * c.loc["ttc", "chaos_rel"]
    # SEC's saturates: the thousandth probe moves it by far more than a thousandth
    assert c.loc["sec", "chaos_rel_small"] > 100 * SMALL * c.loc["sec", "chaos_rel"]
    kinds = df.groupby(["case", "kind"]).size()
    assert kinds[("sec", "member")] == N and ("ttc", "member") not in kinds
    assert kinds[("ttc", "probe")] == kinds[("sec", "probe")] == 4
    nominal = df[df.kind == "nominal"].set_index("case")
    assert (nominal[["offset_x_m", "rotation_yaw_rad"]] == 0).all().all()


def _spread(g: pd.DataFrame, m: str) -> float:
    lo, hi = np.percentile(g[m].to_numpy(float), [10, 90])
    return float(hi - lo)


def test_spread_scales_with_the_perturbation_only_when_the_case_is_not_chaotic(
        reference_data, probed):
    """The same N directions at 1 mm / 1 mrad and at 1 um / 1 urad: TTC's spread shrinks a
    thousandfold with the perturbation (tiny at 1 um), SEC's hardly shrinks."""
    vehicle, table, basis = reference_data
    _, cases = probed
    runs, names = [], []
    for size in (1e-3, 1e-6):
        dp, dr = perturbations(N, size, size, seed=11)
        for n, c in cases.items():
            runs += [perturbed(c, dp[k], dr[k]) for k in range(N)]
            names += [f"{n}/{size:g}/{k}" for k in range(N)]
    df = run_batch(vehicle, table, basis, runs, names, threads=2)
    df["base"] = df.case.str.split("/").str[0]
    df["size"] = df.case.str.split("/").str[1].astype(float)
    mets = ("rms_position_error_m", "final_position_error_m", "final_pitch_rad",
            "altitude_change_m")

    def spreads(case, size):
        g = df[(df.base == case) & (df["size"] == size)]
        return {m: _spread(g, m) / max(abs(g[m].median()), CHAOS_METRICS[m]) for m in mets}

    ttc_big, ttc_small = spreads("ttc", 1e-3), spreads("ttc", 1e-6)
    sec_big, sec_small = spreads("sec", 1e-3), spreads("sec", 1e-6)
    for m in mets:
        # linear: the 1 um ensemble is a thousandth of the 1 mm one (within a factor 10)
        assert 1e-4 * ttc_big[m] <= ttc_small[m] <= 1e-2 * ttc_big[m], m
    # chaotic: shrinking the perturbation a thousandfold leaves the spread about as it was
    assert max(sec_small[m] / sec_big[m] for m in mets) > 0.1
    # and at 1 um the chaotic case is spread, the other not
    assert max(sec_small.values()) > 10 * max(ttc_small.values())


def test_two_seeds_give_fractions_within_the_binomial_error(reference_data):
    """A chaotic case's verdict is a fraction of starts, the same for any set of them (any
    machine's last bits) within the sampling error, even when its single trajectory is
    not reproducible."""
    vehicle, table, basis = reference_data
    cases = {"sec": CaseOptions.from_dict({"controller": "sec", "duration_s": 120.0}),
             "ttc": CaseOptions.from_dict({"controller": "ttc", "duration_s": 120.0})}
    n = 32
    out = []
    for seed in (101, 202):
        df = run_ensembles(vehicle, table, basis, cases,
                           ClaimsOptions(ensemble_size=n, seed=seed), threads=2)
        assert df[df.case == "sec"]["chaotic"].all()
        out.append(df)

    def close(k1, k2, n1, n2):
        p = (k1 + k2) / (n1 + n2)
        return abs(k1 / n1 - k2 / n2) <= 3 * math.sqrt(p * (1 - p) * (1 / n1 + 1 / n2)) \
            + 1 / min(n1, n2)

    # properties of how the chaotic runs end: their fractions agree between the seeds
    mem = [d[(d.case == "sec") & (d.kind == "member")] for d in out]
    for prop in (lambda g: g.final_yaw_error_rad > 0, lambda g: g.final_pitch_rad > 0,
                 lambda g: g.altitude_change_m > 0):
        k1, k2 = (int(prop(g).sum()) for g in mem)
        assert close(k1, k2, n, n), (k1, k2)
    # and so do the claims' ensemble fractions (the single SEC run is the same in both)
    nominal = pd.DataFrame([r for r in out[0][out[0].kind == "nominal"].to_dict("records")])
    tabs = [claims_table(nominal, basis, d).set_index("claim") for d in out]
    ens = tabs[0].index[tabs[0]["ensemble_size"] > 0]
    assert len(ens) >= 5
    for k in ens:
        a, b = tabs[0].loc[k], tabs[1].loc[k]
        assert a["ensemble_size"] == b["ensemble_size"] == n
        if a["ensemble_testable"] and b["ensemble_testable"]:
            assert close(a["ensemble_holds"], b["ensemble_holds"], a["ensemble_testable"],
                         b["ensemble_testable"]), k
            if "marginal" not in a["note"] and "marginal" not in b["note"]:
                assert a["verdict"] == b["verdict"], k
        assert {a["verdict"], b["verdict"]} <= set(VERDICTS)


def test_the_stage_writes_the_claim_cases_with_provenance(reference_processed, tmp_path):
    cases = {**{n: dict(d, duration_s=5.0) for n, d in SHORT.items()},
             "sec_lqr": {"controller": "lqr", "duration_s": 5.0}}  # not a claim case
    out = run_stage(reference_processed / "ingest", reference_processed / "fit", cases,
                    {"ensemble_size": 3}, tmp_path / "ensembles.parquet", threads=2)
    df = pd.read_parquet(out)
    assert set(df.case) == {"sec", "ttc"}
    assert set(df.kind) <= {"nominal", "probe", "member"}
    meta = read_parquet_meta(out)
    assert meta["stage"] == "ensembles" and meta["options"]["claims"]["ensemble_size"] == 3
    assert "cpu_model" in meta["machine"] and "modal_basis.nc" in meta["inputs"]
    # no claim case: an empty artifact, and the claims are all not testable or single-run
    empty = run_stage(reference_processed / "ingest", reference_processed / "fit",
                      {"sec_lqr": cases["sec_lqr"]}, {}, tmp_path / "none.parquet")
    e = pd.read_parquet(empty)
    assert e.empty and {"case", "kind", "chaotic"} <= set(e.columns)
    t = claims_table(pd.DataFrame([{"case": "sec_lqr", "completed": True}]), None, e)
    assert (t["verdict"][t["cases"] != "fit"] == NOT_TESTABLE).all()


def test_the_metrics_stage_judges_chaotic_claims_over_the_ensemble(reference_processed,
                                                                    tmp_path):
    """The two rules end to end (short cases): the chaos columns in metrics.parquet, the
    ensemble columns in claims.parquet and claims.md, with provenance of the ensembles."""
    from pipeline.metrics import run_metrics
    from pipeline.sim.stage import run_case

    ingest, fit = reference_processed / "ingest", reference_processed / "fit"
    cases = {n: dict(d, duration_s=20.0) for n, d in SHORT.items()}
    sims = [run_case(ingest, fit, n, d, tmp_path / "sim" / f"{n}.nc") for n, d in cases.items()]
    ens = run_stage(ingest, fit, cases, {"ensemble_size": 4}, tmp_path / "m" / "ensembles.parquet")
    paths = run_metrics(REF_RAW, fit, sims, tmp_path / "m", ensembles=ens,
                        options={"ensemble_size": 4})
    m = pd.read_parquet(paths[0]).set_index("case")
    probe = pd.read_parquet(ens).drop_duplicates("case").set_index("case")
    for c in ("sec", "ttc"):
        assert m.loc[c, "chaotic"] == ("yes" if probe.loc[c, "chaotic"] else "no")
        assert m.loc[c, "chaos_rel"] == pytest.approx(probe.loc[c, "chaos_rel"])
    t = pd.read_parquet(paths[1])
    judged = t[t["judged_by"].str.startswith("ensemble")]
    assert (len(judged) > 0) == bool(probe["chaotic"].any())
    assert (judged["ensemble_size"] == 4).all()
    assert "ensembles.parquet" in read_parquet_meta(paths[1])["inputs"]
    md = (tmp_path / "m" / "claims.md").read_text()
    assert "testable" in md and "Quantities" in md and "Chaos probe of the claim cases" in md
    assert all(f"| {c} |" in md for c in ("sec", "ttc"))
