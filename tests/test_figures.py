"""The figures stage draws every figure from real artifacts, and says when cases are missing."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from PIL import Image

from pipeline.figures.fit import COEFS, aero_fit_errors, aero_fit_quality
from pipeline.figures.stage import FIGURES, run_figures
from pipeline.io import write_netcdf
from pipeline.options import CaseOptions
from pipeline.sim.simulate import simulate


@pytest.fixture(scope="module")
def sim_dir(reference_data, tmp_path_factory):
    m, table, basis = reference_data
    d = tmp_path_factory.mktemp("sim")
    for name, ctrl in (("ttc", "ttc"), ("sec", "sec"), ("open_loop_low", "open_loop")):
        ds = simulate(m, table, basis, CaseOptions.from_dict(
            {"controller": ctrl, "duration_s": 10.0}), name=name).to_xarray()
        write_netcdf(ds, d / f"{name}.nc", {"stage": "test"})
    return d


def test_every_figure_is_drawn(sim_dir, reference_processed, tmp_path):
    ingest, fit = reference_processed / "ingest", reference_processed / "fit"
    out = run_figures(ingest, fit, sim_dir, tmp_path / "figures")
    assert sorted(p.name for p in out) == sorted(FIGURES)
    assert "aero_fit_quality.png" in FIGURES  # drawn here, no longer by the fit stage
    # ... from the fit artifacts, outlining the method the table says the simulation uses
    q = pd.read_parquet(fit / "aero_fit_quality.parquet")
    pts = pd.read_parquet(fit / "aero_fit_points.parquet")
    with xr.open_dataset(fit / "aero_table.nc") as t:
        method = str(t.attrs["method"])
    drawn = (tmp_path / "figures" / "aero_fit_quality.png").read_bytes()
    assert drawn == aero_fit_quality(q, pts, method, tmp_path / "a.png").read_bytes()
    other = next(m for m in q["method"] if m != method)
    assert drawn != aero_fit_quality(q, pts, other, tmp_path / "b.png").read_bytes()
    for p in out:
        with Image.open(p) as im:
            w, h = im.size
        assert w >= 400 and h >= 150
    # with no simulated case at all, the case figures are placeholders saying so
    empty = tmp_path / "nosim"
    empty.mkdir()
    out2 = {p.name: p for p in run_figures(ingest, fit, empty, tmp_path / "figs2")}
    full = {p.name: p.stat().st_size for p in out}
    assert out2["tracking.png"].stat().st_size < full["tracking.png"] / 3
    assert out2["aero_table.png"].stat().st_size > full["tracking.png"] / 10


def test_aero_fit_quality_bars_agree_with_the_quality_table(reference_processed):
    """The bars come from the pointwise errors; the quality table, computed by the fit from
    the same points per left-out axis, gives them independently: rbf's are its
    leave-one-condition-out rows, a grid method's pool its alpha and beta rows (V slices,
    which cubic and pchip cannot leave out, are not in the bars)."""
    fit = reference_processed / "fit"
    q = pd.read_parquet(fit / "aero_fit_quality.parquet")
    bars = aero_fit_errors(q, pd.read_parquet(fit / "aero_fit_points.parquet"))
    assert set(bars["method"]) == {"linear", "cubic", "pchip", "rbf"}
    for m in bars["method"].unique():
        for c in COEFS:
            rows = q[(q["method"] == m) & (q["coefficient"] == c)].set_index("left_out")
            parts = rows.loc[["condition"] if m == "rbf" else ["alpha", "beta"]]
            n = parts["n_points"].to_numpy()
            rms = np.sqrt((n * parts["rms_error"].to_numpy() ** 2).sum() / n.sum())
            rng = float(rows["range"].iloc[0])
            got = bars[(bars["method"] == m)].set_index("stat")[c]
            assert got["RMS"] == pytest.approx(100 * rms / rng, rel=1e-9), (m, c)
            assert got["max"] == pytest.approx(100 * parts["max_error"].max() / rng,
                                               rel=1e-12), (m, c)
