"""One volume (issue 28): the manifest's vehicle.volume_m3 against the hull on the mesh.

pipeline.fit.modal.volume refuses a manifest volume that sets the buoyancy
(buoyancy_source: volume) and differs from the mesh's by more than VOLUME_RTOL, and
reports one that only scales the coefficients (buoyancy_source: weight). The mesh volume
is checked against the closed form of the generator's two half-ellipsoids,
V = 2/3 pi r^2 (a_nose + a_tail), under refinement.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from airship_datasets.hull import Hull, surface_mesh
from pipeline.errors import InputError
from pipeline.fit.modal import build_modal_basis
from pipeline.fit.modal.axis_fit import AxisFit
from pipeline.fit.modal.mass import resolve_mass_model
from pipeline.fit.modal.volume import ROLE_BUOYANCY, ROLE_REFERENCE, VOLUME_RTOL, check_volume
from pipeline.manifest import load_manifest
from pipeline.vehicle import vehicle_from_manifest

REPO = Path(__file__).resolve().parents[1]
RAW = REPO / "data" / "raw"


def _vehicle(name: str):
    return vehicle_from_manifest(load_manifest(RAW / name))


def _closed_form(hull: Hull) -> float:
    return 2.0 / 3.0 * math.pi * hull.radius_m**2 * (hull.nose_semi_axis_m
                                                       + hull.tail_semi_axis_m)


def _line_of(path: Path, needle: str) -> int:
    return next(i for i, ln in enumerate(path.read_text().splitlines(), 1) if needle in ln)


# --- the check on its own -------------------------------------------------------------


def test_a_buoyancy_volume_unlike_the_hulls_is_refused():
    """The reference's 5219 m3 against its 2618 m3 hull, had its buoyancy come from the
    volume: refused, naming the manifest, the line, the key and both numbers."""
    v = dataclasses.replace(_vehicle("reference"), buoyancy_source="volume")
    with pytest.raises(InputError) as e:
        check_volume(v, 2618.0)
    err = e.value
    assert Path(err.path) == RAW / "reference" / "manifest.yaml"
    assert err.line == _line_of(RAW / "reference" / "manifest.yaml", "  volume_m3: 5219")
    assert err.column == "vehicle.volume_m3"
    assert "5219" in err.message and "2618" in err.message
    assert "buoyancy_source" in err.hint and "volume_m3" in err.hint


@pytest.mark.parametrize("off", [1.5 * VOLUME_RTOL, -1.5 * VOLUME_RTOL])
def test_a_buoyancy_volume_just_past_the_tolerance_is_refused(off):
    b = _vehicle("skyship_b")
    assert b.buoyancy_source == "volume"
    with pytest.raises(InputError, match=r"vehicle\.volume_m3"):
        check_volume(b, b.volume_m3 / (1.0 + off))


def test_a_buoyancy_volume_within_the_tolerance_is_accepted():
    b = _vehicle("skyship_b")
    vc = check_volume(b, b.volume_m3 / (1.0 + 0.5 * VOLUME_RTOL))
    assert vc.within and vc.role == ROLE_BUOYANCY
    assert vc.ratio == pytest.approx(1.0 + 0.5 * VOLUME_RTOL, rel=1e-12)
    # skyship_b's manifest volume is its generator hull's
    assert check_volume(b, _closed_form(Hull(32.0, 48.0, 8.0))).ratio == pytest.approx(
        1.0, abs=1e-6)


def test_a_reference_only_volume_is_reported_not_refused(caplog):
    """buoyancy_source: weight (the reference): the factor 2 of Table 1's volume over the
    hull's is kept, reported in a warning and in the attributes."""
    v = _vehicle("reference")
    assert v.buoyancy_source == "weight"
    hull = _closed_form(Hull())
    with caplog.at_level(logging.WARNING, logger="pipeline.fit.modal.volume"):
        vc = check_volume(v, hull)
    assert not vc.within and vc.role == ROLE_REFERENCE
    assert vc.ratio == pytest.approx(5219.0 / 2617.994, rel=1e-6)
    assert any("5219" in r.getMessage() and "ratio 1.99" in r.getMessage()
               for r in caplog.records)
    a = vc.attrs()
    assert a["volume_manifest_over_mesh"] == vc.ratio and a["volume_rtol"] == VOLUME_RTOL
    # S_ref = Vol^(2/3) of the manifest's volume: the coefficients are referred to it
    assert a["aero_area_over_volume_two_thirds"] == pytest.approx(1.0, abs=1e-9)


def test_a_mesh_without_volume_is_refused():
    with pytest.raises(InputError, match="closed hull"):
        check_volume(_vehicle("skyship_b"), 0.0)


# --- the mesh's volume against the closed form ------------------------------------------


def test_mesh_volume_converges_to_the_half_ellipsoids_closed_form():
    """The pipeline's mesh volume (the slices of the axis fit's section radii, what Lamb's
    added mass and the tolerance use) on the generator's surface mesh, refined: the error
    falls, and stays inside VOLUME_RTOL on the coarsest mesh (82 nodes)."""
    hull = Hull()
    exact = _closed_form(hull)
    v = _vehicle("reference")  # its mass model: only the slices' volume is used
    errs = []
    for rings, around in ((10, 8), (20, 8), (40, 12), (80, 20)):
        xyz = surface_mesh(hull, rings, around).xyz
        vol = resolve_mass_model(v, AxisFit(xyz), xyz, 400).volume
        errs.append(abs(vol / exact - 1.0))
    # measured: 1.24 %, 0.42 %, 0.087 %, 0.004 %
    assert errs[0] < VOLUME_RTOL
    assert all(b < a for a, b in itertools.pairwise(errs))
    assert errs[-1] < 1e-3


# --- in the fit ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def ref_tables(reference_processed):
    ing = reference_processed / "ingest"
    return (pd.read_parquet(ing / "mode_shapes.parquet"), pd.read_parquet(ing / "modes.parquet"))


def test_the_basis_records_both_volumes(reference_data):
    _, _, basis = reference_data
    a = basis.attrs
    # the mesh's hull is the generator's to its discretisation (0.003 % measured)
    assert a["hull_volume_mesh_m3"] == pytest.approx(_closed_form(Hull()), rel=2e-3)
    assert a["vehicle_volume_m3"] == 5219.0
    assert a["volume_manifest_over_mesh"] == pytest.approx(5219.0 / _closed_form(Hull()),
                                                           rel=2e-3)
    assert a["volume_role"] == ROLE_REFERENCE and "5219" in a["volume_check"]


def test_the_fit_refuses_a_buoyancy_volume_unlike_the_mesh(ref_tables, reference_data):
    v, _, _ = reference_data
    bad = dataclasses.replace(v, buoyancy_source="volume")
    with pytest.raises(InputError, match=r"vehicle\.volume_m3"):
        build_modal_basis(*ref_tables, bad)
    # the same vehicle with its hull's volume passes the check (and builds)
    good = dataclasses.replace(bad, volume_m3=float(np.float64(2618.0)))
    ds = build_modal_basis(*ref_tables, good)
    assert ds.attrs["volume_role"] == ROLE_BUOYANCY
    assert abs(ds.attrs["volume_manifest_over_mesh"] - 1.0) < VOLUME_RTOL
