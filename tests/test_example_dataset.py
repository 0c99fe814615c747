"""The documented example of a user's own dataset (docs/example_dataset/) stays valid.

It is ingested and its modal basis and steady coefficients are fitted here, and
what its README and the manifest claim is checked against what the pipeline
makes of the files: a unit conversion from the millimetre headers, a mass model
that matches the mass-normalised exports, the steady values of the README's
table. The checks are physical, not the pipeline's own output copied back.
"""

from __future__ import annotations

import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from pipeline.errors import InputError
from pipeline.fit.modal import ModalBasisWarning
from pipeline.fit.stage import run_aero, run_modal
from pipeline.fit.steady import steady_table
from pipeline.ingest.stage import run as run_ingest
from pipeline.options import AeroOptions, ModalBasisOptions, SteadyOptions

from conftest import REPO

EXAMPLE = REPO / "docs" / "example_dataset"
COEFS = ("cx", "cy", "cz", "cl", "cm", "cn")


@pytest.fixture(scope="module")
def processed(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("example")
    run_ingest(EXAMPLE, root / "ingest")
    return root


@pytest.fixture(scope="module")
def manifest() -> dict:
    return yaml.safe_load((EXAMPLE / "manifest.yaml").read_text())


def test_it_is_small_and_only_what_the_manifest_names(manifest):
    files = {p.relative_to(EXAMPLE).as_posix() for p in EXAMPLE.rglob("*") if p.is_file()}
    size = sum((EXAMPLE / f).stat().st_size for f in files)
    assert size < 1_000_000
    named = {"manifest.yaml", "README.md", manifest["structure"]["frequencies_file"],
             manifest["structure"]["participation_file"]}
    named |= {c[k] for c in manifest["aero"]["conditions"] for k in ("file", "monitor_file")}
    named |= {f for md in manifest["structure"]["modes"] for f in md["files"].values()}
    assert files == named


def test_ingest_reads_the_windows_exports_into_si(processed, manifest):
    ing = processed / "ingest"
    cond = pd.read_parquet(ing / "conditions.parquet").set_index("condition")
    assert list(cond.index) == [c["id"] for c in manifest["aero"]["conditions"]]
    assert (cond["n_rows"] == 121).all() and (cond["restarts"] == 0).all()
    # the Windows-1252 title is read and kept
    assert cond.loc["v09_a+06_b+00", "header_encoding"] == "cp1252"
    assert "alpha 6\u00b0" in cond.loc["v09_a+06_b+00", "title"]
    # the millimetre headers convert to metres: the mesh spans the hull of the manifest
    shapes = pd.read_parquet(ing / "mode_shapes.parquet")
    veh = manifest["vehicle"]
    x = shapes["x"].to_numpy()
    assert np.ptp(x) == pytest.approx(veh["length_m"], abs=0.02)
    r = np.hypot(shapes["y"], shapes["z"]).max()
    assert 2 * r == pytest.approx(veh["max_diameter_m"], abs=0.02)
    nose = next(m for m in manifest["monitors"] if m["name"] == "nose")["position_m"]
    assert x.max() == pytest.approx(nose[0], abs=0.01)
    # the frequency table (a Tabular Data copy) and the modes listed
    modes = pd.read_parquet(ing / "modes.parquet")
    assert list(modes["mode"]) == [m["mode"] for m in manifest["structure"]["modes"]]
    assert modes["frequency_hz"].is_monotonic_increasing and (modes["frequency_hz"] > 0).all()
    h = pd.read_parquet(ing / "coefficient_histories.parquet")
    assert set(h["coefficient"]) == set(COEFS)
    assert np.isfinite(h["value"]).all()


def _readme_truth() -> dict[str, dict[str, float]]:
    text = (EXAMPLE / "README.md").read_text()
    block = text.split("<!-- truth:begin -->")[1].split("<!-- truth:end -->")[0]
    rows = [ln for ln in block.strip().splitlines()[2:]]
    out = {}
    for ln in rows:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        out[cells[0].strip("`")] = dict(zip(COEFS, map(float, cells[1:])))
    return out


def test_the_fit_recovers_the_readme_s_steady_coefficients(processed):
    """Each history converges, to the steady value the README documents (within 1 % of
    that coefficient's largest magnitude over the runs, or 5e-4)."""
    truth = _readme_truth()
    assert len(truth) == 18
    h = pd.read_parquet(processed / "ingest" / "coefficient_histories.parquet")
    st = steady_table(h)
    assert st["converged"].all()
    for c in COEFS:
        scale = max(abs(t[c]) for t in truth.values())
        for cid, t in truth.items():
            got = float(st[(st.condition == cid) & (st.coefficient == c)]["value"].iloc[0])
            assert got == pytest.approx(t[c], abs=max(0.01 * scale, 5e-4)), (cid, c)


def test_its_grid_is_a_linear_table_and_cubic_says_what_it_needs(processed, tmp_path):
    """3 x 3 x 2 runs (sideslip mirrored: 3): the linear table the README configures, over
    4 to 16 m/s (the configured cases' 5 and 15 m/s inside); the default cubic is refused
    naming the manifest's aero.conditions and the configuration key, writing nothing."""
    with pytest.raises(InputError, match=r"3 distinct V value\(s\); method 'cubic' needs at "
                                         r"least 4") as e:
        run_aero(processed / "ingest", tmp_path / "fit", SteadyOptions(), AeroOptions(),
                 dataset_dir=EXAMPLE)
    assert e.value.path == str(EXAMPLE / "manifest.yaml") and e.value.column == "aero.conditions"
    assert "fit.aero.method" in str(e.value)
    assert not (tmp_path / "fit").exists() or not any((tmp_path / "fit").iterdir())
    out = run_aero(processed / "ingest", tmp_path / "fit2", SteadyOptions(),
                   AeroOptions(method="linear", cv_methods=("linear",)), dataset_dir=EXAMPLE)
    with xr.open_dataset(out["table"]) as t:
        assert (float(t["V"].min()), float(t["V"].max())) == (4.0, 16.0)
        assert dict(t["cx"].sizes) == {"V": 3, "alpha": 3, "beta": 3}


def test_the_mass_model_matches_the_mass_normalised_exports(processed, manifest, tmp_path):
    """With full shapes, Phi^T M Phi of the manifest's mass model is about the identity
    (the exports are normalised by the FE mass: the fit's lumping of 178 nodes is good to
    a few percent), its rigid mass is the vehicle's, and M_re from the participation
    factors agrees with the nodal recomputation for the bending modes (to 5 % of each
    mode's largest entry; the reference's 1990-node mesh does 0.21 %)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModalBasisWarning)
        p = run_modal(processed / "ingest", tmp_path / "fit",
                      ModalBasisOptions(selection="modes", modes=(1, 2, 3, 4, 5, 6)))
    with xr.open_dataset(p) as b:
        g = b["generalized_mass_nodal"].values
        mre, mre_nodal = b["M_re"].values, b["M_re_nodal"].values
        nodal_mass = float(b.attrs["nodal_mass_kg"])
    np.testing.assert_allclose(np.diag(g), 1.0, atol=0.06)
    assert np.abs(g - np.diag(np.diag(g))).max() < 0.03
    assert nodal_mass == pytest.approx(manifest["vehicle"]["mass_kg"], rel=0.01)
    # the four bending modes, each within 5 % of its largest coupling (mode 6, the aft
    # body's 2nd cantilever mode, couples little: its entries cancel along the hull and
    # the coarse mesh's recomputation is no check of them)
    col = np.abs(mre[:, :4]).max(axis=0)
    err = np.abs(mre_nodal[:, :4] - mre[:, :4]) / col
    assert (err <= 0.05).all(), err


def test_the_paper_s_basis_finds_the_bending_modes(processed, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModalBasisWarning)
        p = run_modal(processed / "ingest", tmp_path / "fit", ModalBasisOptions())
    with xr.open_dataset(p) as b:
        assert [str(m) for m in b["mode"].values] == ["q1y", "q2y", "q1z", "q2z"]
        assert list(b["source_mode"].values) == [1, 3, 2, 4]
        assert np.isfinite(b["B0"].values).all()


def test_a_copy_is_a_dataset_of_its_own(tmp_path):
    """What the README tells a user to do: copy the folder under another name."""
    dst = tmp_path / "my_airship"
    shutil.copytree(EXAMPLE, dst)
    out = run_ingest(dst, tmp_path / "ingest")
    assert set(out) >= {"conditions", "mode_shapes", "vehicle"}
    assert re.fullmatch(r"[A-Za-z0-9_.-]+", yaml.safe_load(
        (dst / "manifest.yaml").read_text())["name"])
