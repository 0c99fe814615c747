"""Reading modal results straight from MAPDL .rst files (optional 'mapdl' extra)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml

from pipeline.errors import InputError
from pipeline.ingest.stage import ingest

from conftest import missing_real_export

pytest.importorskip("ansys.mapdl.reader", reason="needs the 'mapdl' extra")
pytestmark = pytest.mark.mapdl

from pipeline.ingest.mapdl import read_rst  # noqa: E402


@pytest.fixture
def cantilever(real_exports):
    p = real_exports / "mapdl" / "beam_modal_cantilever.rst"
    if not p.is_file():
        missing_real_export(str(p))
    return p


def test_package_example_file():
    from ansys.mapdl.reader import examples

    r = read_rst(examples.rstfile)
    assert r.shapes.shape == (6, 321, 3)
    np.testing.assert_allclose(r.frequency_hz[0], 7366.5, rtol=1e-4)
    assert np.all(np.diff(r.frequency_hz) >= -1e-6)


def test_cantilever_against_beam_theory(cantilever):
    """Euler-Bernoulli: f1 = 1.8751^2 / (2 pi L^2) sqrt(EI / (rho A)), tip of the
    mass-normalised first mode 2 / sqrt(rho A L)."""
    r = read_rst(cantilever)
    E, rho, a, L = 200e9, 7800.0, 1.0, 5.0
    A, I = a * a, a**4 / 12
    f1 = 1.8751**2 / (2 * np.pi * L**2) * np.sqrt(E * I / (rho * A))
    # a 1 m x 1 m x 5 m beam is stubby: shear and rotary inertia lower f1 a little
    assert 0.95 * f1 < r.frequency_hz[0] < f1
    np.testing.assert_allclose(r.frequency_hz[0], r.frequency_hz[1], rtol=1e-6)  # square section
    tip = np.isclose(r.xyz[:, 2], L)
    assert tip.any()
    lateral = np.hypot(r.shapes[0, tip, 0], r.shapes[0, tip, 1]).mean()
    np.testing.assert_allclose(lateral, 2 / np.sqrt(rho * A * L), rtol=0.05)
    base = np.isclose(r.xyz[:, 2], 0.0)
    assert np.abs(r.shapes[:, base, :]).max() < 1e-12  # clamped end does not move


def test_ingest_from_rst(tiny, cantilever):
    shutil.copy(cantilever, tiny / "mechanical" / "beam.rst")
    p = tiny / "manifest.yaml"
    m = yaml.safe_load(p.read_text())
    # the sample beam is modelled along its z axis: the manifest maps it onto body x
    # (ingest refuses a model whose longest extent is not along the hull, issue 26)
    m["structure"] = {"rst_file": "mechanical/beam.rst", "units": {"length": "m", "mass": "kg"},
                      "to_body": {"rotation": [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
                                  "origin_m": [-2.5, 0.0, 0.0]}}
    m["vehicle"]["length_m"] = 5.0  # the beam's length: the hull the modes describe
    p.write_text(yaml.safe_dump(m))
    res = ingest(tiny)
    assert res.modes["mode"].tolist() == [1, 2, 3, 4, 5, 6]
    np.testing.assert_allclose(res.modes.frequency_hz.iloc[0], 32.1395, rtol=1e-5)
    assert len(res.mode_shapes) == 6 * 321
    assert res.modes.gamma_x.isna().all()  # no participation file given


def test_not_a_result_file(tmp_path):
    p = tmp_path / "x.rst"
    p.write_bytes(b"\x00" * 1000)
    with pytest.raises(InputError, match="not a readable MAPDL result file"):
        read_rst(p)
