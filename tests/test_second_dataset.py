"""The second shipped dataset (data/raw/skyship_b) and the cross-dataset comparison.

The dataset goes through ingest and the fit stage with the configuration of
config.yaml (its dataset_overrides): the conditions are scattered, so the
table is fitted by the rbf interpolant and a grid method refuses it. Its
vehicle is checked by physics the pipeline computes independently of the
manifest (the nodal mass and the mesh volume), and the renamed, sign-flipped
Fluent columns by the sign of the normal force.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.compare import DatasetArtifacts, run_compare
from pipeline.config import dataset_config, load_config
from pipeline.errors import InputError
from pipeline.fit.aero_table import AeroInterpolant
from pipeline.io import read_parquet_meta
from pipeline.manifest import load_manifest

from conftest import REPO, assert_same_dataset

RAW = REPO / "data/raw/skyship_b"


@pytest.fixture(scope="module")
def processed(skyship_b_processed):
    """ingest + fit of skyship_b with the options config.yaml gives this dataset."""
    return skyship_b_processed


@pytest.mark.slow
@pytest.mark.numeric
def test_regenerated_dataset_equals_committed(tmp_path):
    """The committed data/raw/skyship_b equals what airship_datasets/second.py writes
    today (issue 16 §5; the reference has the same test), numbers to their printed
    precision."""
    from airship_datasets.second import generate

    assert_same_dataset(RAW, generate(tmp_path / "skyship_b"))


def test_config_lists_it_with_a_scattered_fit_and_fewer_cases():
    cfg = load_config(REPO / "config.yaml")
    assert "skyship_b" in cfg["datasets"]
    b = dataset_config(cfg, "skyship_b")
    assert b["fit"]["aero"]["method"] == "rbf"
    assert {"ttc", "sec"} <= set(b["run_cases"]) < set(b["cases"])


def test_ingest_reads_another_teams_export_layout(processed):
    c = pd.read_parquet(processed / "ingest/conditions.parquet")
    levels = [c[k].nunique() for k in ("V", "alpha_deg", "beta_deg")]
    assert len(c) < np.prod(levels)  # not a full grid
    assert (c["restarts"] > 0).any()  # restarted runs: steps rewound and rewritten
    assert (c["n_rows"] == c["last_step"] - c["first_step"] + 1).all()
    h = pd.read_parquet(processed / "ingest/coefficient_histories.parquet")
    for _, g in h[h["coefficient"] == "cx"].groupby("condition", observed=True):
        assert np.all(np.diff(g["step"].to_numpy()) == 1)
    mon = pd.read_parquet(processed / "ingest/monitor_histories.parquet")
    legacy = [f for f in c["monitor_file"] if not (RAW / f).read_text().startswith(
        '"') or "(" not in (RAW / f).read_text().splitlines()[2]]
    assert legacy, "some monitor files are in the older two-line format"
    # every condition's monitors, steps recovered from the flow time of the older files
    per = mon.groupby("condition", observed=True)["step"].agg(["min", "max", "count"])
    assert len(per) == len(c) and (per["min"] == 0).all() and (per["max"] == 160).all()
    # mesh: another size and non-contiguous node numbers
    nodes = np.unique(pd.read_parquet(processed / "ingest/mode_shapes.parquet")["node"])
    assert 500 < nodes.size < 1500 and nodes.max() - nodes.min() + 1 > 2 * nodes.size
    # the manifest maps cfz-up (positive up) with scale -1: cz (body z, down) must fall with
    # alpha, as the normal force of a hull at positive incidence points up
    steady = pd.read_parquet(processed / "fit/steady_coefficients.parquet")
    cz = steady[(steady["coefficient"] == "cz") & (steady["beta"] == 0)]
    assert np.corrcoef(cz["alpha"], cz["value"])[0, 1] < -0.95


def test_fit_uses_the_scattered_path(processed):
    with xr.open_dataset(processed / "fit/aero_table.nc") as t:
        table = t.load()
    assert table.attrs["method"] == "rbf"
    assert table.attrs["n_missing"] > 0
    with pytest.raises(InputError, match="full"):
        AeroInterpolant(table, method="cubic")
    rbf = AeroInterpolant(table, method="rbf")
    # lateral symmetry survives the scattered fit: cy, cl, cn vanish at beta = 0
    V, a = np.meshgrid(np.linspace(6, 16, 5), np.deg2rad(np.linspace(-15, 15, 7)))
    c = rbf(V.ravel(), a.ravel(), np.zeros(V.size))
    span = np.ptp(np.stack([table[k].values for k in ("cy", "cl", "cn")], -1).reshape(-1, 3)[
        ~np.isnan(table["cy"].values.ravel())], axis=0)
    assert np.all(np.abs(c[:, [1, 3, 5]]).max(axis=0) < 1e-3 * span)
    q = pd.read_parquet(processed / "fit/aero_fit_quality.parquet")
    assert "rbf" in set(q["method"])


def test_vehicle_is_physically_consistent(processed):
    m = load_manifest(RAW).data
    v, atm = m["vehicle"], m["atmosphere"]
    # neutral buoyancy at the stated altitude (helium included in the mass)
    assert v["mass_kg"] == pytest.approx(atm["density_kg_m3"] * v["volume_m3"], rel=1e-4)
    with xr.open_dataset(processed / "fit/modal_basis.nc") as b:
        nodal_mass = float(b.attrs["nodal_mass_kg"])
        mesh_volume = float(b.attrs["hull_volume_mesh_m3"])
    assert nodal_mass == pytest.approx(v["mass_kg"], rel=0.01)  # the FE mass model's mass
    assert mesh_volume == pytest.approx(v["volume_m3"], rel=0.01)  # the hull's volume
    # the paper's vehicle is different: another length, volume, mass and mounts
    ref = load_manifest(REPO / "data/raw/reference").data["vehicle"]
    assert v["length_m"] != ref["length_m"] and v["mass_kg"] != ref["mass_kg"]
    assert [p["position_m"] for p in v["propellers"]] != [
        p["position_m"] for p in ref["propellers"]]


def _fake_metrics(d, cases, offset):
    d.mkdir(parents=True, exist_ok=True)
    rows = [{"case": c, "status": "ok", "rms_position_error_m": 1.0 + offset + k,
             "rms_disp_mean_m": 0.01 * (k + 1), "saturation_fraction": 0.1 * k,
             "simulated_s": 300.0} for k, c in enumerate(cases)]
    pd.DataFrame(rows).to_parquet(d / "metrics.parquet")
    pd.DataFrame({"claim": ["x", "y", "z"], "holds": [True, offset > 0, False]}).to_parquet(
        d / "claims.parquet")


def test_comparison_has_a_row_per_dataset(processed, tmp_path):
    # two datasets from the same artifacts under two names, with different cases run
    dirs = {}
    for name, cases, off in (("one", ["sec", "sec_lqr", "ttc"], 0.0), ("two", ["sec", "ttc"], 5.0)):
        d = tmp_path / name
        for sub in ("ingest", "fit"):
            shutil.copytree(processed / sub, d / sub)
        _fake_metrics(d / "metrics", cases, off)
        dirs[name] = d
    # the vehicle columns come from ingest/vehicle.json (not the manifest): change one copy
    veh = json.loads((dirs["two"] / "ingest/vehicle.json").read_text())
    veh["vehicle"]["thrust_limits"]["f_max_N"] = 123.0
    (dirs["two"] / "ingest/vehicle.json").write_text(json.dumps(veh))
    out = run_compare([DatasetArtifacts(n, RAW, d) for n, d in dirs.items()], tmp_path / "cmp")
    t = pd.read_parquet(out[0])
    assert list(t["dataset"]) == ["one", "two"]
    assert (t["common_cases"] == "sec,ttc").all()
    assert "sec_lqr_rms_position_error_m" not in t
    assert list(t["ttc_rms_position_error_m"]) == [3.0, 7.0]
    assert list(t["n_claims_hold"]) == [1, 2]
    man = load_manifest(RAW).data["vehicle"]
    assert (t["volume_m3"] == man["volume_m3"]).all() and (t["n_propellers"] == 6).all()
    assert list(t["f_max_N"]) == [man["thrust_limits"]["f_max_N"], 123.0]
    assert (t["altitude_m"] == load_manifest(RAW).data["atmosphere"]["altitude_m"]).all()
    assert not t["full_grid"].any() and (t["aero_method"] == "rbf").all()
    assert (t["n_restarted_files"] > 0).all() and (t["n_legacy_format_files"] > 0).all()
    assert (t["f_q1z_Hz"] > 0).all()
    assert out[1].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    meta = read_parquet_meta(out[0])
    assert set(json.loads(json.dumps(meta["datasets_sha256"]))) == {"one", "two"}
