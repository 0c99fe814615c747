"""Fit stage on the reference dataset against the generator's truth, and its bad inputs.

The fit reads only ingest's artifacts (the tables and ``ingest/vehicle.json``): a run
with the dataset folder gone works and gives the same artifacts.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from airship_datasets import aero
from airship_datasets.structure import build_model
from pipeline.errors import InputError
from pipeline.fit.stage import run_aero, run_modal
from pipeline.ingest.stage import run as run_ingest
from pipeline.options import AeroOptions, ModalBasisOptions, SteadyOptions
from pipeline.provenance import read_record

from conftest import REPO, make_tiny, write_fluent

REF = REPO / "data" / "raw" / "reference"


@pytest.fixture(scope="module")
def ref_ingest(reference_processed):
    return reference_processed / "ingest"


@pytest.fixture(scope="module")
def ref_fit(reference_processed):
    """run_aero(SteadyOptions(), AeroOptions()) of the session fixture."""
    return reference_processed / "fit"


def test_steady_values_match_the_generator_truth(ref_fit, ref_ingest):
    st = pd.read_parquet(ref_fit / "steady_coefficients.parquet")
    cond = pd.read_parquet(ref_ingest / "conditions.parquet").set_index("condition")
    truth = aero.steady_coefficients(cond.V.to_numpy(), cond.alpha_deg.to_numpy(),
                                     cond.beta_deg.to_numpy(),
                                     static_deflection=build_model().static_deflection)
    truth = pd.DataFrame(truth, index=cond.index)
    st["truth"] = [truth.loc[r.condition, r.coefficient] for r in st.itertuples()]
    rng = st.groupby("coefficient")["truth"].agg(lambda v: v.max() - v.min())
    err = (st["value"] - st["truth"]).abs() / st["coefficient"].map(rng)
    assert err.max() < 0.01, st.loc[err.idxmax()]
    assert st["converged"].all()
    # the paper's estimator alone on these short records is measurably worse
    err_paper = (st["last_period_mean"] - st["truth"]).abs() / st["coefficient"].map(rng)
    assert err_paper.max() > err.max()


def test_table_attributes_and_fit_quality(ref_fit):
    t = xr.open_dataset(ref_fit / "aero_table.nc")
    assert set(t.dims) == {"V", "alpha", "beta", "V_tab", "alpha_tab", "beta_tab",
                           "coefficient"}
    # the simulation's look-up grid is the table's interpolant sampled on a refined grid
    # that holds the FSI grid (scipy's cubic spline, an iterative sparse solve by default,
    # meets the nodes to 5.9e-5 of a coefficient's range, measured on cx: not to rounding)
    from pipeline.fit.aero_table import AeroInterpolant

    interp = AeroInterpolant(t, method=t.attrs["method"])
    tab = t["tabulated"].transpose("V_tab", "alpha_tab", "beta_tab", "coefficient")
    rng = np.random.default_rng(3)
    for _ in range(20):
        i, j, k = (int(rng.integers(tab.sizes[d])) for d in tab.dims[:3])
        got = tab.values[i, j, k]
        want = interp(t["V_tab"].values[i], t["alpha_tab"].values[j], t["beta_tab"].values[k])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    on_grid = tab.sel(V_tab=t["V"].values, alpha_tab=t["alpha"].values,
                      beta_tab=t["beta"].values)
    for c in ("cx", "cz", "cm"):
        np.testing.assert_allclose(on_grid.sel(coefficient=c).values, t[c].values, rtol=0,
                                   atol=1e-4 * float(np.ptp(t[c].values)))
    assert t["cy"].attrs["units"] == "1" and t["alpha"].attrs["units"] == "rad"
    assert t.attrs["fast_path_tabulation_error"] < 1e-3
    np.testing.assert_allclose(t.attrs["reference_area_m2"], 5219.0 ** (2 / 3))
    # the vehicle's reference quantities (ingest/vehicle.json): S_ref = Vol^2/3, l_ref = Vol^1/3
    np.testing.assert_allclose(t.attrs["reference_length_m"], 5219.0 ** (1 / 3), rtol=1e-3)
    q = pd.read_parquet(ref_fit / "aero_fit_quality.parquet")
    assert set(q["method"]) == {"linear", "cubic", "pchip", "rbf"}
    # the fit draws no figure (the figures stage draws aero_fit_quality.png)
    assert not (ref_fit.parent / "figures").exists()


def test_pointwise_errors_are_the_quality_table_in_detail(ref_fit):
    """fit/aero_fit_points.parquet holds every left-out point; its RMS and max per method,
    axis and coefficient are the rows of aero_fit_quality.parquet."""
    q = pd.read_parquet(ref_fit / "aero_fit_quality.parquet")
    pts = pd.read_parquet(ref_fit / "aero_fit_points.parquet")
    assert {"method", "left_out", "V", "alpha", "beta", "cx", "cn"} <= set(pts.columns)
    assert set(pts["method"]) == set(q["method"])
    for r in q[q["left_out"] != "all"].itertuples():
        e = pts.loc[(pts["method"] == r.method) & (pts["left_out"] == r.left_out),
                    r.coefficient].abs()
        assert len(e) == r.n_points
        assert np.sqrt((e**2).mean()) == pytest.approx(r.rms_error, rel=1e-12)
        assert e.max() == pytest.approx(r.max_error, rel=1e-12)
    # the rbf points are FSI conditions; a grid method's left-out points are FSI points too
    cond = pd.read_parquet(ref_fit.parent / "ingest" / "conditions.parquet")
    fsi = set(zip(cond["V"].round(9), cond["alpha"].round(9), cond["beta"].round(9)))
    assert set(zip(pts["V"].round(9), pts["alpha"].round(9), pts["beta"].round(9))) <= fsi


def test_fit_runs_on_ingest_artifacts_alone(reference_processed, tmp_path):
    """Ingest a copy of the reference, delete the dataset (manifest and all), then fit: the
    aero table and the modal basis equal the session's, and no fit artifact records a
    manifest among its inputs."""
    raw = shutil.copytree(REF, tmp_path / "raw" / "reference")
    ingest = tmp_path / "processed" / "reference" / "ingest"
    run_ingest(raw, ingest)
    shutil.rmtree(tmp_path / "raw")
    fit = ingest.parent / "fit"
    out = run_aero(ingest, fit, SteadyOptions(), AeroOptions(cv_methods=("linear",)))
    out["basis"] = run_modal(ingest, fit, ModalBasisOptions())
    with xr.open_dataset(out["table"]) as a, \
            xr.open_dataset(reference_processed / "fit" / "aero_table.nc") as b:
        for ds in (a, b):
            ds.attrs.pop("pipeline_provenance")
        xr.testing.assert_identical(a.load(), b.load())
    with xr.open_dataset(out["basis"]) as a, \
            xr.open_dataset(reference_processed / "fit" / "modal_basis.nc") as b:
        for ds in (a, b):
            ds.attrs.pop("pipeline_provenance")
            ds.attrs.pop("manifest")  # where the manifest was when ingest ran
        xr.testing.assert_identical(a.load(), b.load())
    for p in out.values():
        rec = read_record(p)
        assert "vehicle.json" in rec["inputs"] and "manifest.yaml" not in rec["inputs"], p
        assert rec["dataset"] == "reference"


def test_cli_fit_takes_the_options_of_the_dataset_ingest_recorded(skyship_b_processed,
                                                                 tmp_path):
    """``fit-aero`` with neither --dataset-dir nor --options, on a copy of skyship_b's ingest
    folder in a folder of another name: config.yaml's overrides of skyship_b apply (rbf)."""
    ingest = shutil.copytree(skyship_b_processed / "ingest", tmp_path / "elsewhere" / "ingest")
    r = subprocess.run([sys.executable, "-m", "pipeline", "fit-aero", "--ingest-dir",
                        str(ingest), "--out-dir", str(tmp_path / "fit")], capture_output=True,
                       text=True, timeout=300, cwd=REPO)
    assert r.returncode == 0, r.stderr
    rec = read_record(tmp_path / "fit" / "aero_table.nc")
    assert rec["options"]["aero"]["method"] == "rbf" and rec["dataset"] == "skyship_b"
    with xr.open_dataset(tmp_path / "fit" / "aero_table.nc") as a, \
            xr.open_dataset(skyship_b_processed / "fit" / "aero_table.nc") as b:
        assert a.attrs["method"] == "rbf"
        np.testing.assert_array_equal(a["cx"].values, b["cx"].values)


def _growing(tmp_path):
    root = make_tiny(tmp_path / "tiny")
    t = np.arange(121) * 0.02
    y = 0.05 + 0.01 * np.exp(t / 0.8) * np.cos(2 * np.pi * t / 0.5)
    rows = [[k, *([y[k]] * 6), t[k]] for k in range(121)]
    write_fluent(root / "fluent" / "c1.out", ["cx", "cy", "cz", "cl", "cm", "cn"], rows)
    run_ingest(root, tmp_path / "ingest")
    return root


def test_non_converged_stops_with_the_condition_and_file(tmp_path):
    root = _growing(tmp_path)
    stop = SteadyOptions(non_converged="stop")
    with pytest.raises(InputError, match=r"not converged.*c1") as e:
        run_aero(tmp_path / "ingest", tmp_path / "fit", stop, AeroOptions(method="linear"),
                 dataset_dir=root)
    assert "c1.out" in str(e.value)
    assert e.value.path == str(root / "fluent" / "c1.out")
    assert not (tmp_path / "fit").exists()
    # without the dataset folder the message names the report where ingest read it
    with pytest.raises(InputError, match=r"not converged.*c1") as e:
        run_aero(tmp_path / "ingest", tmp_path / "fit", stop, AeroOptions(method="linear"))
    assert Path(e.value.path).resolve() == (root / "fluent" / "c1.out").resolve()
    assert not (tmp_path / "fit").exists()
