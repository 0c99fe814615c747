"""The figures stage draws every figure from real artifacts, and says when cases are missing."""

from __future__ import annotations

import pytest
from PIL import Image

from pipeline.figures.stage import FIGURES, run_figures
from pipeline.io import write_netcdf
from pipeline.options import CaseOptions
from pipeline.sim.simulate import simulate

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"


@pytest.fixture(scope="module")
def sim_dir(reference_data, tmp_path_factory):
    m, table, basis = reference_data
    d = tmp_path_factory.mktemp("sim")
    for name, ctrl in (("ttc", "ttc"), ("sec", "sec"), ("open_loop_low", "open_loop")):
        ds = simulate(m, table, basis,
                      CaseOptions.from_dict({"controller": ctrl, "duration_s": 10.0}), name=name)
        write_netcdf(ds, d / f"{name}.nc", {"stage": "test"})
    return d


def test_every_figure_is_drawn(sim_dir, tmp_path):
    root = sim_dir.parent
    # the artifacts fixture wrote ingest/ and fit/ next to its tmp folder
    ingest = next(root.glob("ref*/ingest"))
    fit = ingest.parent / "fit"
    out = run_figures(REF, ingest, fit, sim_dir, tmp_path / "figures")
    assert sorted(p.name for p in out) == sorted(FIGURES)
    for p in out:
        with Image.open(p) as im:
            w, h = im.size
        assert w >= 400 and h >= 150
    # with no simulated case at all, the case figures are placeholders saying so
    empty = tmp_path / "nosim"
    empty.mkdir()
    out2 = {p.name: p for p in run_figures(REF, ingest, fit, empty, tmp_path / "figs2")}
    full = {p.name: p.stat().st_size for p in out}
    assert out2["tracking.png"].stat().st_size < full["tracking.png"] / 3
    assert out2["aero_table.png"].stat().st_size > full["tracking.png"] / 10
