"""Sweeps: deterministic expansion, chunk coverage, gather checks, a tiny sweep via Snakemake."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.errors import ConfigError, PipelineError
from pipeline.io import read_parquet_meta
from pipeline.sweeps import expand, gather, n_chunks, resolve

CASES = {"ttc": {"controller": "ttc"},
         "sec_lqr": {"controller": "lqr", "allocation": "constrained",
                     "feedforward": "keep_restoring"}}


def _spec(**sweep):
    return resolve({"cases": CASES, "sweeps": {"s": sweep}}, "s")


def test_grid_is_the_cartesian_product_times_the_bases():
    s = _spec(bases=["ttc", "sec_lqr"], parameters={"wind.amplitude_m_s": [0.5, 1, 2],
                                                    "wind.azimuth_deg": [0, 90],
                                                    "heaviness_N": [0.0, 10.0, 20.0, 30.0]},
              overrides={"wind": {"type": "gust"}}, chunk_size=7)
    df = expand(s)
    assert len(df) == 3 * 2 * 4 * 2
    assert df["point"].nunique() == 24
    # every point runs every base, with the same parameter values
    pairs = df.groupby("point")[["wind.amplitude_m_s", "wind.azimuth_deg", "heaviness_N"]]
    assert (pairs.nunique() == 1).all().all()
    assert set(map(tuple, df.drop_duplicates("point")[["wind.amplitude_m_s", "wind.azimuth_deg",
                                                       "heaviness_N"]].values)) == \
        {(a, z, h) for a in (0.5, 1, 2) for z in (0, 90) for h in (0.0, 10.0, 20.0, 30.0)}
    assert df["case"].is_unique
    assert expand(s).equals(df)  # deterministic
    import json
    o = json.loads(df.loc[df.base == "sec_lqr", "options"].iloc[-1])
    assert o["controller"] == "lqr" and o["wind"] == {"type": "gust", "amplitude_m_s": 2,
                                                      "azimuth_deg": 90}
    assert o["heaviness_N"] == 30.0


def test_chunks_cover_every_case_exactly_once():
    for n_pts, size in ((5, 3), (6, 4), (1, 10), (12, 1)):
        s = _spec(bases=["ttc", "sec_lqr"], parameters={"zeta": list(np.linspace(0, 0.1, n_pts))},
                  chunk_size=size)
        df = expand(s)
        k = n_chunks(s)
        assert k == -(-2 * n_pts // size)
        got = [c for i in range(k) for c in df[df.chunk == i].case]
        assert sorted(got) == sorted(df.case) and len(got) == len(set(got))
        assert df.groupby("chunk").size().max() <= size


def test_random_sampling_is_seeded_and_within_its_ranges():
    # (a gust's keys: the sweep must describe cases that run, which planning checks)
    kw = {"bases": ["ttc"], "sampling": "random", "samples": 200,
          "overrides": {"wind": {"type": "gust"}},
          "parameters": {"wind.amplitude_m_s": {"uniform": [0.5, 3.0]},
                         "wind.azimuth_deg": {"integers": [1, 4]},
                         "thrust_model": ["paper", "full"]}}
    a, b = expand(_spec(seed=7, **kw)), expand(_spec(seed=7, **kw))
    c = expand(_spec(seed=8, **kw))
    assert a.equals(b)
    assert not a["wind.amplitude_m_s"].equals(c["wind.amplitude_m_s"])
    amp = a["wind.amplitude_m_s"]
    assert amp.between(0.5, 3.0).all() and amp.std() > 0.5
    assert set(a["wind.azimuth_deg"]) == {1, 2, 3, 4}
    assert set(a["thrust_model"]) == {"paper", "full"}


def test_gain_scales_multiply_the_preset_gains():
    from pipeline.options import GAINS, Controller

    s = _spec(bases=["ttc"], parameters={"KP_scale": [2.0], "KD_scale": [0.5]})
    import json
    o = json.loads(expand(s).options[0])
    assert o["KP"] == [2.0 * v for v in GAINS[Controller.TTC][0]]
    assert o["KD"] == [0.5 * v for v in GAINS[Controller.TTC][1]]
    with pytest.raises(ConfigError, match="PD controllers"):
        expand(_spec(bases=["sec_lqr"], parameters={"gain_scale": [2.0]}))


def test_unknown_base_case_is_a_config_error():
    with pytest.raises(ConfigError, match="nope"):
        resolve({"cases": CASES, "sweeps": {"s": {"bases": ["nope"], "parameters": {"zeta": [0]}}}},
                "s")


def test_gather_refuses_missing_or_duplicated_cases(tmp_path):
    s = _spec(bases=["ttc"], parameters={"zeta": [0.01, 0.02, 0.03]}, chunk_size=2)
    df = expand(s)
    t = df.drop(columns="options").assign(rms_position_error_m=1.0, rms_disp_mean_m=1.0,
                                          completed=True, simulated_s=1.0)
    p0, p1 = tmp_path / "0.parquet", tmp_path / "1.parquet"
    t[t.chunk == 0].to_parquet(p0)
    t[t.chunk == 1].to_parquet(p1)
    with pytest.raises(PipelineError, match="missing"):
        gather([p0], s, tmp_path / "out")
    with pytest.raises(PipelineError, match="duplicated"):
        gather([p0, p0, p1], s, tmp_path / "out")
    assert not (tmp_path / "out" / "metrics.parquet").exists()
    gather([p1, p0], s, tmp_path / "out")  # order of the chunks does not matter
    got = pd.read_parquet(tmp_path / "out" / "metrics.parquet")
    assert list(got.case) == list(df.case)
    assert (tmp_path / "out" / "summary.png").stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.xdist_group("workflow")
def test_tiny_sweep_through_snakemake(workflow_run):
    """The tiny sweep of the shared README run (tests/workflow_run.py TINY_SWEEP): 2 bases x
    2 gust amplitudes, 5 s each, chunks of at most 3 cases, through Snakemake."""
    from workflow_run import TINY, TINY_SWEEP, TINY_TABLE

    assert workflow_run.resume_rc == 0, workflow_run.resume_output[-3000:]
    assert TINY_SWEEP["chunk_size"] == 3 and TINY_SWEEP["bases"] == ["ttc", "sec_lqr"]
    root = workflow_run.repo
    target = root / TINY_TABLE
    m = pd.read_parquet(target)
    assert len(m) == 4 and m["case"].is_unique
    assert sorted(m["wind.amplitude_m_s"]) == [0.5, 0.5, 2.0, 2.0]
    assert set(m.base) == {"ttc", "sec_lqr"}
    assert m["simulated_s"].max() == pytest.approx(5.0)
    # two chunks of at most three cases, each case in one of them
    chunks = sorted((target.parent / "chunks").glob("*.parquet"))
    assert [p.name for p in chunks] == ["0.parquet", "1.parquet"]
    assert sum(len(pd.read_parquet(p)) for p in chunks) == 4
    assert max(len(pd.read_parquet(p)) for p in chunks) == 3
    meta = read_parquet_meta(target)
    assert meta["stage"] == "sweep" and meta["n_cases"] == 4
    # provenance: dataset hash, options, code, and the chunks' hashes (issue 8 §3)
    assert meta["dataset"] == "reference" and len(meta["dataset_sha256"]) == 64
    assert meta["options"]["name"] == TINY and meta["source_hash"]
    assert set(meta["inputs"]) == {"0.parquet", "1.parquet"}
    chunk_meta = read_parquet_meta(chunks[0])
    assert {"aero_table.nc", "modal_basis.nc", "vehicle.json"} <= set(chunk_meta["inputs"])
    # the stronger gust moves the tightly tracking LQR further off the track (TTC's own
    # transient, the lateral modes its yaw thrust rings on the outriggers, is larger than
    # a 2 m/s gust's push at 20 km, where the dynamic pressure is about 1 Pa)
    g = m.set_index(["base", "wind.amplitude_m_s"])["max_position_error_m"]
    assert g[("sec_lqr", 2.0)] > 1.2 * g[("sec_lqr", 0.5)]
    assert np.isfinite(g.to_numpy(float)).all()
    assert (target.parent / "summary.png").is_file()


STUDY = {"name": "study", "bases": ["a", "b"], "sampling": "grid",
         "parameters": {"reference_speed_m_s": [5.0, 10.0], "stiffness_scale": [0.1, 1.0]},
         "summary": {"x": "reference_speed_m_s", "hue": "stiffness_scale",
                     "panels": [{"metric": "m_N", "base": "b"},
                                {"metric": "m_N", "ratio": ["b", "a"]},
                                {"metric": "m_N"}]}}


def _study_table() -> pd.DataFrame:
    """Two bases on a 2 x 2 grid: b's metric is 3 times a's at every point (speed times
    the inverse stiffness), one case of b failed."""
    rows = []
    for p, (V, s) in enumerate([(5.0, 0.1), (5.0, 1.0), (10.0, 0.1), (10.0, 1.0)]):
        for base, k in (("a", 1.0), ("b", 3.0)):
            failed = base == "b" and p == 3
            rows.append({"case": f"p{p}_{base}", "point": p, "base": base,
                         "reference_speed_m_s": V, "stiffness_scale": s,
                         "completed": not failed, "m_N": (999.0 if failed else k * V / s)})
    return pd.DataFrame(rows)


def test_a_study_panel_is_a_base_a_ratio_or_every_base():
    from pipeline.sweeps import _panel_series

    df = _study_table()
    series, failed = _panel_series(df, STUDY["summary"]["panels"][0], "reference_speed_m_s",
                                   "stiffness_scale")
    assert failed == 1 and list(series) == ["b"]
    assert series["b"][0.1].to_dict() == {5.0: 150.0, 10.0: 300.0}
    assert series["b"][1.0].to_dict() == {5.0: 15.0}  # the failed case is left out
    ratio, failed = _panel_series(df, STUDY["summary"]["panels"][1], "reference_speed_m_s",
                                  "stiffness_scale")
    assert failed == 1  # counted among the panel's bases
    for per_x in ratio["b / a"].values():
        np.testing.assert_allclose(per_x.values, 3.0)  # paired at the same point
    every, _ = _panel_series(df, STUDY["summary"]["panels"][2], "reference_speed_m_s",
                             "stiffness_scale")
    assert set(every) == {"a", "b"}


def test_a_study_figure_is_drawn_and_its_names_are_checked(tmp_path):
    from pipeline.sweeps import summary_figure

    cfg = {"cases": {"a": {"controller": "ttc"}, "b": {"controller": "sec"}},
           "sweeps": {"study": {k: v for k, v in STUDY.items() if k != "name"}}}
    spec = resolve(cfg, "study")
    out = summary_figure(_study_table(), spec, tmp_path / "s.png")
    assert out.stat().st_size > 10_000
    for bad, col in ((dict(hue="zeta"), "summary.hue"),
                     (dict(panels=[{"metric": "m_N", "ratio": ["b", "c"]}]), "panels[0]")):
        c = yaml.safe_load(yaml.safe_dump(cfg))
        c["sweeps"]["study"]["summary"].update(bad)
        with pytest.raises(ConfigError) as e:
            resolve(c, "study")
        assert col in str(e.value)
    spec["summary"]["panels"] = [{"metric": "not_a_metric"}]
    with pytest.raises(ConfigError, match="not_a_metric"):
        summary_figure(_study_table(), spec, tmp_path / "t.png")
