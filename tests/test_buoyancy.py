"""Buoyancy from the manifest and the vehicle's heaviness (issue 16 §3).

The buoyancy is the displaced air rho g V (manifest ``vehicle.buoyancy_source: volume``,
the default) or the weight (``weight``: the reference, MODEL.md §1); the heaviness
W - B is reported by ingest and by every case, a case's ``heaviness_N`` overrides it, and
the trim holds whatever heaviness the plant has.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pipeline.core.layout import MODES
from pipeline.core.parts import sizes
from pipeline.manifest import load_manifest
from pipeline.options import PlantOptions
from pipeline.sim.build import build_plant
from pipeline.sim.trim import thrust_map, trim
from pipeline.vehicle import vehicle_from_manifest

from conftest import REPO

PSI = math.atan2(4.0, 3.0)


def _vehicle(name: str):
    return vehicle_from_manifest(load_manifest(REPO / "data" / "raw" / name))


def test_the_sources_of_the_buoyancy():
    ref = _vehicle("reference")
    assert ref.buoyancy_source == "weight"
    assert ref.buoyancy_N() == ref.weight_N and ref.heaviness_N() == 0.0
    # what the paper's numbers give by volume, the inconsistency MODEL.md §1 names
    assert ref.displaced_air_N == pytest.approx(0.08891 * 9.80665 * 5219.0, rel=1e-12)
    assert 4.5e3 < ref.displaced_air_N < 4.6e3 and 2.6e4 < ref.weight_N < 2.65e4
    by_volume = dataclasses.replace(ref, buoyancy_source="volume")
    assert by_volume.buoyancy_N() == ref.displaced_air_N
    assert by_volume.heaviness_N() == pytest.approx(ref.weight_N - ref.displaced_air_N)
    # the weight a plant passes (its mass source's) is what "weight" equals
    assert ref.buoyancy_N(1234.5) == 1234.5
    assert by_volume.buoyancy_N(1234.5) == ref.displaced_air_N


def test_skyship_b_is_neutral_by_its_volume():
    """skyship_b's mass is rho V by construction (docs/second_dataset.md): buoyancy from
    the volume gives a heaviness within the manifest's rounding of the mass (1 g)."""
    b = _vehicle("skyship_b")
    assert b.buoyancy_source == "volume"
    assert abs(b.heaviness_N()) < 1e-3 * b.atmosphere.gravity_m_s2


def test_a_manifest_without_the_key_takes_the_volume(tmp_path):
    import shutil

    src = REPO / "data" / "raw" / "reference"
    dst = tmp_path / "ref"
    shutil.copytree(src, dst)
    text = (dst / "manifest.yaml").read_text()
    assert "  buoyancy_source: weight\n" in text
    (dst / "manifest.yaml").write_text(text.replace("  buoyancy_source: weight\n", ""))
    v = vehicle_from_manifest(load_manifest(dst))
    assert v.buoyancy_source == "volume"
    assert v.heaviness_N() == pytest.approx(v.weight_N - v.displaced_air_N)


def test_ingest_reports_the_statics(reference_processed):
    doc = json.loads((reference_processed / "ingest" / "vehicle.json").read_text())
    st = doc["statics"]
    assert st["buoyancy_source"] == "weight"
    assert st["weight_N"] == pytest.approx(2682.0 * 9.80665)
    assert st["buoyancy_N"] == st["weight_N"] and st["heaviness_N"] == 0.0
    assert st["displaced_air_N"] == pytest.approx(0.08891 * 9.80665 * 5219.0)


def _light(v, heaviness_N: float):
    """The vehicle with buoyancy from a volume that leaves it ``heaviness_N`` heavy."""
    g, rho = v.atmosphere.gravity_m_s2, v.atmosphere.density_kg_m3
    return dataclasses.replace(v, buoyancy_source="volume",
                               volume_m3=(v.weight_N - heaviness_N) / (rho * g))


def test_the_plant_takes_the_vehicles_buoyancy_and_a_case_overrides_it(reference_data):
    v, table, basis = reference_data
    P, _ = build_plant(v, table, basis)
    assert P.gravity.B == P.gravity.W  # weight source: neutral
    vv = _light(v, 200.0)
    P, _ = build_plant(vv, table, basis)
    assert P.gravity.B == pytest.approx(vv.displaced_air_N, rel=1e-12)
    # the plant's weight is its mass source's (fe), so its heaviness is W_fe - rho g V
    assert P.gravity.W - P.gravity.B == pytest.approx(
        P.gravity.W - vv.displaced_air_N, rel=1e-12)
    P, _ = build_plant(vv, table, basis, PlantOptions(heaviness_N=-75.0))
    assert P.gravity.W - P.gravity.B == pytest.approx(-75.0, abs=1e-9)


@pytest.mark.parametrize("heaviness", [250.0, -120.0])
def test_the_trim_holds_the_vehicles_own_heaviness(reference_data, heaviness):
    """A vehicle heavy or light by its volume: the trim's thrust carries W - B (less the
    aerodynamic lift at the trim), as it carries a case's heaviness_N."""
    v, table, basis = reference_data
    P, _ = build_plant(_light(v, heaviness), table, basis)
    h = P.gravity.W - P.gravity.B
    nq, _ = sizes(P)
    t = trim(P, 5.0, PSI, 0.0)
    assert t.converged
    B = thrust_map(P, t.x[MODES:MODES + nq])
    T = np.concatenate([t.Tv[:, 0], t.Tv[:, 1]])
    up_thrust = -(B[:3] @ T)[2]
    # level: the thrust's upward force plus the aerodynamic lift balance the heaviness
    P0, _ = build_plant(v, table, basis, PlantOptions(heaviness_N=0.0))
    t0 = trim(P0, 5.0, PSI, 0.0)
    up0 = -(thrust_map(P0, t0.x[MODES:MODES + nq])[:3]
            @ np.concatenate([t0.Tv[:, 0], t0.Tv[:, 1]]))[2]
    # the lift barely changes with the small static deflection change; the thrust takes
    # the heaviness
    assert up_thrust - up0 == pytest.approx(h, rel=2e-3)
    assert abs(h - (heaviness + P.gravity.W - v.weight_N)) < 1e-6 * v.weight_N


def test_skyship_b_case_records_its_statics(skyship_b_data):
    from pipeline.options import CaseOptions
    from pipeline.sim.simulate import simulate

    v, table, basis = skyship_b_data
    # at 8 m/s, inside skyship_b's table (6 to 16 m/s): the default 5 m/s is refused
    ds = simulate(v, table, basis, CaseOptions.from_dict({"controller": "sec",
                                                         "reference_speed_m_s": 8.0,
                                                         "duration_s": 1.0}),
                  name="b").to_xarray()
    assert ds.attrs["buoyancy_source"] == "volume"
    assert ds.attrs["buoyancy_N"] == pytest.approx(v.displaced_air_N, rel=1e-12)
    assert ds.attrs["heaviness_N"] == pytest.approx(ds.attrs["weight_N"] - ds.attrs["buoyancy_N"])
    # the plant's weight is the FE mass model's, within the fit's mass tolerance (2 %)
    assert abs(ds.attrs["heaviness_N"]) < 0.02 * v.weight_N
