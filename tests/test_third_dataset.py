"""The third shipped dataset (data/raw/lowalt_a): a low-altitude vehicle, 5-30 m/s.

What makes it the dataset it claims to be is checked by physics computed here, not read
back from the generator: the ISA density at its altitude, neutral buoyancy there, the
dynamic pressure its FSI conditions reach, an envelope pressurised above the nose's
stagnation pressure and a laminate no more stressed than the reference's, and the
pipeline's own nodal mass and mesh volume against the manifest. The regenerated folder
equals the committed one, as for the other two datasets.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.config import dataset_config, load_config
from pipeline.manifest import load_manifest

from conftest import REPO, assert_same_dataset

NAME = "lowalt_a"
RAW = REPO / "data/raw" / NAME
CFG = load_config(REPO / "config.yaml")


@pytest.fixture(scope="module")
def manifest():
    return load_manifest(RAW).data


def isa_density(h_m: float) -> float:
    """ISA troposphere (ISO 2533): T = 288.15 - 0.0065 h, p = p0 (T / T0)^(g / (L R))."""
    g, lapse, r = 9.80665, 0.0065, 287.05287
    t = 288.15 - lapse * h_m
    p = 101325.0 * (t / 288.15) ** (g / (lapse * r))
    return p / (r * t)


@pytest.mark.slow
@pytest.mark.numeric
def test_regenerated_dataset_equals_committed(tmp_path):
    """The committed data/raw/lowalt_a equals what airship_datasets/third.py writes today,
    numbers to their printed precision."""
    from airship_datasets.third import generate

    assert_same_dataset(RAW, generate(tmp_path / NAME))


def test_config_runs_it_with_the_reduced_cases_inside_its_table(manifest):
    assert NAME in CFG["datasets"]
    d = dataset_config(CFG, NAME)
    assert {"ttc", "sec", "sec_lqr"} <= set(d["run_cases"]) < set(d["cases"])
    # a full grid: the default cubic fit, no scattered-data interpolant
    assert d["fit"]["aero"]["method"] == "cubic"
    # every case it runs flies inside the FSI speeds without an outside_table override
    speeds = [c["V_m_s"] for c in manifest["aero"]["conditions"]]
    for name in d["run_cases"]:
        case = d["cases"][name]
        assert case.get("outside_table", "refuse") == "refuse", name
        v = case.get("initial_speed_m_s") or case.get("reference_speed_m_s") or math.hypot(
            *case.get("reference_velocity_m_s", (3.0, 4.0, 0.0)))
        assert min(speeds) < v < max(speeds), (name, v)
    # its region of attraction stays cheap: at most 8 starts of any case it runs but the
    # recommended controller's and the MPC's, which get the issues' 64 on the track and 32
    # from rest
    roa = d["roa"]
    by_case = roa.get("n_starts_by_case", {})
    robust = {"sec_robust": 64, "sec_robust_rest": 32, "sec_mpc": 64}
    assert {c: by_case.get(c) for c in robust} == robust
    assert max(by_case.get(c, roa["n_starts"]) for c in d["run_cases"]
               if c not in robust) <= 8


def test_it_floats_at_its_altitude(manifest):
    """ISA density at the stated altitude, and mass = rho Vol there (helium included)."""
    atm, v = manifest["atmosphere"], manifest["vehicle"]
    assert atm["altitude_m"] <= 3000.0  # a low-altitude vehicle
    rho = isa_density(atm["altitude_m"])
    assert atm["density_kg_m3"] == pytest.approx(rho, rel=1e-5)
    # the FE mass model closes on rho Vol; the manifest rounds mass and volume (1e-6)
    assert v["mass_kg"] == pytest.approx(rho * v["volume_m3"], rel=1e-4)
    assert v["buoyancy_source"] == "volume"
    assert len(v["propellers"]) == 6
    assert 20.0 <= v["length_m"] <= 100.0  # the paper's class: tens of metres


def test_its_conditions_reach_the_low_altitude_dynamic_pressure(manifest):
    rho = manifest["atmosphere"]["density_kg_m3"]
    c = pd.DataFrame(manifest["aero"]["conditions"])
    q = 0.5 * rho * c["V_m_s"] ** 2
    assert q.max() >= 500.0  # 30 m/s at 1 km
    assert c["V_m_s"].min() <= 5.0 and c["V_m_s"].max() >= 30.0
    # a full grid: every (V, alpha, beta) level combination is a run
    levels = [c[k].nunique() for k in ("V_m_s", "alpha_deg", "beta_deg")]
    assert len(c) == np.prod(levels) and min(levels[:2]) >= 4


def test_its_envelope_is_sized_for_that_pressure(manifest):
    """Overpressure above the top speed's q (the nose's stagnation pressure, below which it
    dimples); hoop stress dp R / t of its laminate no higher than the reference's."""
    rho = manifest["atmosphere"]["density_kg_m3"]
    v = manifest["vehicle"]
    env = v["envelope"]
    q_max = max(0.5 * rho * c["V_m_s"] ** 2 for c in manifest["aero"]["conditions"])
    assert env["pressure_differential_Pa"] > q_max
    ref = load_manifest(REPO / "data/raw/reference").data["vehicle"]
    laminate = 1400.0  # kg/m^3, both (airship_datasets.structure.StructureParameters)

    def hoop(veh):
        e = veh["envelope"]
        return e["pressure_differential_Pa"] * veh["max_diameter_m"] / 2 / (
            e["areal_density_kg_m2"] / laminate)

    assert hoop(v) <= hoop(ref) * (1 + 1e-3)  # the areal density rounded to 0.1 g/m^2
    assert env["areal_density_kg_m2"] > ref["envelope"]["areal_density_kg_m2"]


def test_its_transient_divergence_pressure_is_the_static_solvers():
    """The FSI transient's q_D (the manifest's generator.transient) is where the static
    aeroelastic equilibrium stops converging: it converges at 0.9 q_D and not at 1.1 q_D;
    and q_D lies far above the conditions' q (the data are not near divergence)."""
    from airship_datasets.aero import AeroParams, _model
    from airship_datasets.third import spec
    from airship_datasets.vehicles import _fins, build

    m = load_manifest(RAW).data
    q_d = m["generator"]["transient"]["divergence_q_pa"]
    s = spec()
    model = build(s)
    fins = _fins(s.hull)
    rho = m["atmosphere"]["density_kg_m3"]
    params = AeroParams(hull=s.hull, volume_m3=s.hull.volume_m3, density_kg_m3=rho,
                        temperature_kelvin=m["atmosphere"]["temperature_K"], fins=fins,
                        potential_cutoff_x_m=fins[0].x_root_le_m)
    aero = _model(model.static_deflection, params)
    assert aero.divergence_q_pa() == pytest.approx(q_d, rel=1e-4)
    speed = [math.sqrt(2 * f * q_d / rho) for f in (0.9, 1.1)]
    st = aero.solve(np.array([speed[0]]), np.array([2.0]), np.array([0.0]), max_iter=2000)
    assert np.isfinite(st.coefficients["cm"]).all()
    with pytest.raises(RuntimeError, match="divergence"):
        aero.solve(np.array([speed[1]]), np.array([2.0]), np.array([0.0]), max_iter=2000)
    q_max = max(0.5 * rho * c["V_m_s"] ** 2 for c in m["aero"]["conditions"])
    assert q_d > 10 * q_max


def test_the_pipeline_finds_its_mass_and_volume(lowalt_a_processed, manifest):
    """The fit stage's nodal mass (participation factors and shapes) and mesh volume
    against the manifest (measured: 1.4e-4 and 3.1e-4 relative)."""
    v = manifest["vehicle"]
    with xr.open_dataset(lowalt_a_processed / "fit/modal_basis.nc") as b:
        nodal_mass = float(b.attrs["nodal_mass_kg"])
        mesh_volume = float(b.attrs["hull_volume_mesh_m3"])
        freqs = dict(zip(b["mode"].values, b["frequency_hz"].values))
    assert nodal_mass == pytest.approx(v["mass_kg"], rel=0.005)
    assert mesh_volume == pytest.approx(v["volume_m3"], rel=0.005)
    assert set(freqs) == {"q1y", "q2y", "q1z", "q2z"}
    with xr.open_dataset(lowalt_a_processed / "fit/aero_table.nc") as t:
        assert t.attrs["method"] == "cubic"
        assert float(t["V"].min()) < 5.0 and float(t["V"].max()) >= 30.0


def test_the_comparison_shows_the_three_datasets_side_by_side(
        reference_processed, skyship_b_processed, lowalt_a_processed, tmp_path):
    """compare/datasets.parquet of the three shipped datasets' ingest and fit (the metrics
    made up: only the per-dataset columns are checked): one row each, the low-altitude
    one at about 12.5 x the density and 20-40 x the dynamic pressure of the other two."""
    import shutil

    from pipeline.compare import DatasetArtifacts, run_compare

    arts = []
    for name, root in (("reference", reference_processed), ("skyship_b", skyship_b_processed),
                       (NAME, lowalt_a_processed)):
        d = tmp_path / name
        for sub in ("ingest", "fit"):
            shutil.copytree(root / sub, d / sub)
        (d / "metrics").mkdir()
        pd.DataFrame([{"case": "ttc", "status": "ok", "rms_position_error_m": 1.0,
                       "rms_disp_mean_m": 0.01, "saturation_fraction": 0.0,
                       "simulated_s": 300.0}]).to_parquet(d / "metrics/metrics.parquet")
        pd.DataFrame({"claim": ["x"], "holds": [True]}).to_parquet(d / "metrics/claims.parquet")
        arts.append(DatasetArtifacts(name, REPO / "data/raw" / name, d))
    table_path, png = run_compare(arts, tmp_path / "cmp")
    t = pd.read_parquet(table_path).set_index("dataset")
    assert list(t.index) == ["reference", "skyship_b", NAME]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    low, high = t.loc[NAME], t.drop(index=NAME)
    assert low["altitude_m"] == 1000.0 and (high["altitude_m"] == 20000.0).all()
    # the density ratio of ISA at 1 km and at 20 km: 1.1117 / 0.08891
    assert (low["density_kg_m3"] / high["density_kg_m3"]).to_numpy() == pytest.approx(
        isa_density(1000.0) / 0.08891, rel=1e-4)
    q = 0.5 * t["density_kg_m3"] * t["V_max_m_s"] ** 2
    assert t["q_max_Pa"].to_numpy() == pytest.approx(q.to_numpy(), rel=1e-12)
    assert low["q_max_Pa"] >= 500.0 and (high["q_max_Pa"] < 20.0).all()
    assert low["full_grid"] and low["aero_method"] == "cubic"
    assert low["n_propellers"] == 6 and low["buoyancy_over_weight"] == pytest.approx(1, abs=1e-3)
