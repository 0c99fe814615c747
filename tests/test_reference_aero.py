"""Physics and format checks of the reference aerodynamic generator (airship_datasets/aero.py)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from airship_datasets import aero
from airship_datasets.hull import Hull

GRID_V = (5.0, 10.0, 15.0, 20.0)
GRID_A = (-20.0, -10.0, -5.0, 0.0, 5.0, 10.0, 20.0)
GRID_B = (0.0, 10.0, 20.0, 30.0)
COLS = ["Time Step", *aero.COEFFICIENTS, "flow-time"]


def _grid():
    v, a, b = np.meshgrid(GRID_V, GRID_A, GRID_B, indexing="ij")
    return v.ravel(), a.ravel(), b.ravel()


def _munk_params(hull: Hull | None = None) -> aero.AeroParams:
    """Fins off, no viscous cross-flow, potential flow over the whole hull."""
    return aero.AeroParams(hull=hull or Hull(), fins=(), potential_cutoff_x_m=None,
                           crossflow_efficiency=0.0, hull_efficiency=1.0)


def _read(path: Path, columns: list[str]) -> pd.DataFrame:
    return pd.read_csv(path, sep=" ", skiprows=3, header=None, names=columns)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("aero")
    manifest = aero.generate_fluent(out)
    return out, manifest


# ---- steady model ----------------------------------------------------------------------------


def test_lamb_k_factors_match_lambs_table():
    # Lamb, Hydrodynamics §373 table (a/b, k1, k2, k'), to its printed precision
    for ratio, k1, k2, kp in [(3.99, 0.082, 0.860, 0.608), (4.99, 0.059, 0.895, 0.701),
                              (9.97, 0.021, 0.960, 0.883)]:
        np.testing.assert_allclose(aero.lamb_k_factors(ratio), (k1, k2, kp), atol=3e-3)
    # the spheroid's shape factors alpha0 + 2 beta0 = 2, with k = alpha0 / (2 - alpha0) etc.
    for ratio in (1.5, 5.0, 12.0):
        k1, k2, _ = aero.lamb_k_factors(ratio)
        assert 2 * k1 / (1 + k1) + 2 * (2 * k2 / (1 + k2)) == pytest.approx(2.0, abs=1e-12)
    k1, k2, _ = aero.lamb_k_factors(1.0001)
    assert k1 == pytest.approx(0.5, abs=1e-3) and k2 == pytest.approx(0.5, abs=1e-3)
    with pytest.raises(ValueError):
        aero.lamb_k_factors(1.0)


def test_reference_quantities():
    p = aero.AeroParams()
    assert p.s_ref_m2 == pytest.approx(5219.0 ** (2 / 3)) == pytest.approx(300.88, abs=0.01)
    assert p.l_ref_m == pytest.approx(17.346, abs=1e-3)
    assert aero.sutherland_viscosity(216.65) == pytest.approx(1.4216e-5, rel=1e-4)
    fin = aero.default_fins()[0]
    assert fin.area_m2 == 18.0 and fin.aspect_ratio == pytest.approx(1.778, abs=1e-3)
    assert 2.0 < fin.lift_slope_per_rad < 2.8  # low-aspect-ratio slope, well below 2 pi


@pytest.mark.parametrize("static_deflection", [None, "asymmetric"])
def test_lateral_symmetry_is_exact(static_deflection):
    if static_deflection == "asymmetric":
        base = aero.CantileverDeflection()

        def static_deflection(p, f, x):  # lateral-vertical cross-coupling, not mirror symmetric
            u = base(p, f, x).copy()
            u[:, 1] += 0.3 * u[:, 2] + 1e-4 * f[2] / 1000.0
            return u

    v, a, b = _grid()
    b = b + 2.5  # include non-grid values
    plus = aero.steady_coefficients(v, a, b, static_deflection)
    minus = aero.steady_coefficients(v, a, -b, static_deflection)
    for c in aero.COEFFICIENTS:
        expected = -plus[c] if c in aero.ODD_IN_BETA else plus[c]
        assert np.array_equal(minus[c], expected), c
    zero = aero.steady_coefficients(v, a, np.zeros_like(b), static_deflection)
    for c in aero.ODD_IN_BETA:
        assert np.all(zero[c] == 0.0), c


def test_zero_incidence_has_drag_only():
    for V in GRID_V:
        c = aero.steady_coefficients(V, 0.0, 0.0)
        for k in ("cy", "cz", "cl", "cm", "cn"):
            assert abs(c[k]) < 1e-14, (V, k, c[k])
        assert c["cx"] < 0.0
        assert -c["cx"] == pytest.approx(aero.AeroParams().cd0_breakdown(V)["total"], rel=1e-12)
        assert 0.015 < -c["cx"] < 0.035  # airship CD0 on Vol^(2/3)


def test_signs_at_positive_incidence():
    munk = _munk_params()
    hull_only = dataclasses.replace(aero.AeroParams(), fins=())
    for V in GRID_V:
        for alpha in (5.0, 10.0, 20.0):
            c = aero.steady_coefficients(V, alpha, 0.0)
            assert c["cz"] < 0.0  # lift up is -z
            assert c["cm"] > 0.0  # unstable hull: nose-up moment remains
            bare = aero.steady_coefficients(V, alpha, 0.0, params=hull_only)
            assert c["cm"] < bare["cm"]  # the fins stabilise ...
            m = aero.steady_coefficients(V, alpha, 0.0, aero.zero_deflection, params=munk)
            assert c["cm"] < m["cm"]  # ... and compensate part of the Munk moment
            assert c["cm"] > 0.3 * m["cm"]
        for beta in (10.0, 20.0, 30.0):
            c = aero.steady_coefficients(V, 0.0, beta)
            assert c["cy"] < 0.0  # side force opposes v
            assert c["cn"] < 0.0  # destabilising Munk yaw moment, as in pitch
            bare = aero.steady_coefficients(V, 0.0, beta, params=hull_only)
            assert c["cn"] > bare["cn"]  # the fins weathercock
            assert c["cl"] < 0.0  # taller upper fin: side force above the axis


def test_rigid_longitudinal_coefficients_are_odd_in_alpha():
    for alpha in (5.0, 12.0, 20.0):
        p = aero.steady_coefficients(10.0, alpha, 0.0, aero.zero_deflection)
        m = aero.steady_coefficients(10.0, -alpha, 0.0, aero.zero_deflection)
        assert m["cz"] == pytest.approx(-p["cz"], abs=1e-14)
        assert m["cm"] == pytest.approx(-p["cm"], abs=1e-14)
        assert m["cx"] == pytest.approx(p["cx"], abs=1e-14)


@pytest.mark.parametrize("hull", [Hull(), Hull(25.0, 25.0, 5.0)])
def test_munk_moment_fins_off_limit(hull):
    """Slender-body potential flow: no net force, couple q (k2 - k1) Vol sin(2 alpha_t)."""
    p = _munk_params(hull)
    k1, k2, _ = aero.lamb_k_factors(hull.length_m / (2.0 * hull.radius_m))
    coef = (k2 - k1) * hull.volume_m3 / aero.VOLUME_M3
    for alpha in (-20.0, 5.0, 10.0, 20.0):
        c = aero.steady_coefficients(10.0, alpha, 0.0, aero.zero_deflection, params=p)
        assert c["cm"] == pytest.approx(coef * math.sin(math.radians(2 * alpha)), rel=1e-10)
        assert abs(c["cz"]) < 1e-12 and abs(c["cy"]) < 1e-12 and abs(c["cn"]) < 1e-12
    for beta in (10.0, 30.0):
        c = aero.steady_coefficients(10.0, 0.0, beta, aero.zero_deflection, params=p)
        assert c["cn"] == pytest.approx(-coef * math.sin(math.radians(2 * beta)), rel=1e-10)
        assert abs(c["cy"]) < 1e-12 and abs(c["cm"]) < 1e-12
    # combined incidence: the couple is normal to the cross-flow plane
    a, b = math.radians(10.0), math.radians(20.0)
    d = np.array([math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b)])
    at = math.acos(d[0])
    ec = d[1:] / np.hypot(*d[1:])
    c = aero.steady_coefficients(10.0, 10.0, 20.0, aero.zero_deflection, params=p)
    assert c["cm"] == pytest.approx(coef * math.sin(2 * at) * ec[1], rel=1e-10)
    assert c["cn"] == pytest.approx(-coef * math.sin(2 * at) * ec[0], rel=1e-10)
    assert abs(c["cl"]) < 1e-14


def test_deformation_effect_vanishes_at_low_speed_and_grows_with_q():
    a, b = 20.0, 10.0
    rigid = aero.steady_coefficients(10.0, a, b, aero.zero_deflection)

    def effect(V):
        c = aero.steady_coefficients(V, a, b)
        r = aero.steady_coefficients(V, a, b, aero.zero_deflection)
        return np.array([c[k] - r[k] for k in ("cy", "cz", "cm", "cn")])

    assert np.all(np.abs(effect(1e-3)) < 1e-10)
    e1, e2 = effect(1.0), effect(2.0)
    np.testing.assert_allclose(e2 / e1, 4.0, rtol=0.02)  # linear in q at low q
    mags = [np.abs(effect(V)) for V in GRID_V]
    for lo, hi in itertools.pairwise(mags):
        assert np.all(hi > lo)
    # modest: a few % to ~15 % of the rigid value at 20 m/s
    rel = mags[-1] / np.abs([rigid[k] for k in ("cy", "cz", "cm", "cn")])
    assert np.all(rel > 0.01) and np.all(rel < 0.15), rel


def test_deformation_makes_the_tables_speed_dependent():
    v, a, b = _grid()
    c = aero.steady_coefficients(v, a, b)
    for k in ("cx", "cy", "cz", "cm", "cn"):
        t = c[k].reshape(len(GRID_V), -1)
        assert np.max(np.abs(t[-1] - t[0])) > 0.005 * np.ptp(t), k


def test_vectorised_equals_scalar():
    v, a, b = _grid()
    vec = aero.steady_coefficients(v, a, b)
    for i in range(0, v.size, 7):
        s = aero.steady_coefficients(float(v[i]), float(a[i]), float(b[i]))
        for k in aero.COEFFICIENTS:
            assert s[k] == vec[k][i]


def test_cantilever_closed_form():
    ei, p, L = 1.0e7, 1000.0, 20.0
    beam = aero.CantileverDeflection(bending_stiffness_nm2=ei,
                                     support_stiffness_nm_per_rad=1e300)
    pts = np.array([[-L, 0.0, 0.0], [-L / 2, 0.0, 0.0], [10.0, 0.0, 0.0], [-L, 0.0, -1.0]])
    u = beam(pts, np.array([0.0, 0.0, p]), -L)
    assert u[0, 2] == pytest.approx(p * L**3 / (3 * ei), rel=1e-12)
    assert u[1, 2] == pytest.approx(p * (L / 2) ** 2 * (3 * L - L / 2) / (6 * ei), rel=1e-12)
    assert abs(u[2, 2]) < 1e-100  # unloaded side (only the support's rigid rotation)
    theta_y = p * L**2 / (2 * ei)  # tip section rotation, -dw_z/dx (tail tip pushed down)
    assert u[3, 0] == pytest.approx(theta_y * -1.0, rel=1e-12)  # u_x = theta_y z, z = -1 m
    assert u[3, 2] == u[0, 2]
    soft = aero.CantileverDeflection(support_stiffness_nm_per_rad=1e8)
    u2 = soft(pts, np.array([0.0, p, 0.0]), -L)
    assert u2[2, 1] == pytest.approx(p * (-L) * 10.0 / 1e8, rel=1e-12)  # rigid rotation


def test_too_flexible_structure_diverges_loudly():
    floppy = aero.CantileverDeflection(bending_stiffness_nm2=1e4,
                                       support_stiffness_nm_per_rad=1e5)
    with pytest.raises(RuntimeError, match="divergence"):
        aero.steady_coefficients(20.0, 20.0, 30.0, floppy)


# ---- transient histories and files -----------------------------------------------------------


def test_transient_time_scales():
    for V in GRID_V:
        T, zeta = aero.transient_period_s(V), aero.transient_damping_ratio(V)
        assert 0.3 < T < 1.0 and 0.1 < zeta < 0.5
        sigma, wd = aero._mode(V)
        assert wd == pytest.approx(2 * math.pi / T)
        assert math.exp(-sigma * 2.4) < 0.01  # decayed well within the 2.4 s run
        assert 2.4 / T > 2.5  # a few cycles visible
        # a single cycle does not decay the oscillation away
        assert math.exp(-sigma * T) > 0.1


def test_condition_ids():
    assert aero.condition_id(10.0, 0.0, 30.0) == "v10_a+00_b+30"
    assert aero.condition_id(5.0, -5.0, 0.0) == "v05_a-05_b+00"
    assert aero.condition_id(20.0, 20.0, 10.0) == "v20_a+20_b+10"
    assert aero.condition_id(7.5, -2.5, 0.0) == "v07p5_a-02p5_b+00"


def test_manifest_fragment(dataset):
    out, manifest = dataset
    yaml = pytest.importorskip("yaml")
    assert yaml.safe_load(yaml.safe_dump(manifest)) == manifest
    a = manifest["aero"]
    assert set(a) == {"reference", "coefficients", "time_step_s", "conditions"}
    assert a["reference"]["area_m2"] == pytest.approx(300.88, abs=0.01)
    assert a["reference"]["length_m"] == pytest.approx(17.346, abs=1e-3)
    assert a["reference"]["moment_center_m"] == [0.0, 0.0, 0.0]
    assert a["coefficients"] == {c: {"column": c, "scale": 1.0} for c in aero.COEFFICIENTS}
    assert a["time_step_s"] == 0.02
    conds = a["conditions"]
    assert len(conds) == len(GRID_V) * len(GRID_A) * len(GRID_B)
    assert len({c["id"] for c in conds}) == len(conds)
    for c in conds:
        assert re.fullmatch(r"v\d\d_a[+-]\d\d_b[+-]\d\d", c["id"])
        assert c["id"] == aero.condition_id(c["V_m_s"], c["alpha_deg"], c["beta_deg"])
        assert c["file"] == f"fluent/{c['id']}.out"
        assert c["monitor_file"] == f"monitors/{c['id']}.out"
        assert (out / c["file"]).is_file() and (out / c["monitor_file"]).is_file()
        assert all(type(c[k]) is float for k in ("V_m_s", "alpha_deg", "beta_deg"))
    schema_path = Path(aero.__file__).parents[1] / "schemas" / "manifest.schema.yaml"
    jsonschema = pytest.importorskip("jsonschema")
    if schema_path.is_file():
        schema = yaml.safe_load(schema_path.read_text())
        sub = dict(schema["properties"]["aero"])
        sub["$defs"] = schema.get("$defs", {})
        jsonschema.validate(a, sub)


def test_report_file_layout(dataset):
    out, manifest = dataset
    for c in manifest["aero"]["conditions"][:: 13]:
        raw = (out / c["file"]).read_bytes()
        assert b"\r" not in raw and raw.endswith(b"\n")
        lines = raw.decode("ascii").split("\n")[:-1]
        assert lines[0] == f'"{c["id"]}-rfile"'
        assert lines[1] == '"Time Step" "cx etc.."'
        assert lines[2] == '("Time Step" "cx" "cy" "cz" "cl" "cm" "cn" "flow-time")'
        assert len(lines) == 3 + aero.N_STEPS + 1
        assert lines[3].split(" ")[0] == "0" and lines[3].split(" ")[-1] == "0"
        assert lines[-1].split(" ")[0] == "120" and lines[-1].split(" ")[-1] == "2.4"
        # full precision, as Fluent writes (e.g. 0.1576155897492945)
        assert max(len(t) for t in lines[60].split(" ")[1:-1]) >= 17
        mon = (out / c["monitor_file"]).read_text().split("\n")
        assert mon[0] == f'"{c["id"]}-disp-rfile"'
        assert mon[1] == '"Time Step" "disp-nose etc.."'
        assert mon[2] == '("Time Step" "disp-nose" "disp-tail" "disp-maxdiam" "flow-time")'


def test_files_parse_back_to_the_same_numbers(dataset):
    out, manifest = dataset
    scale = aero.envelope_scale()
    for c in manifest["aero"]["conditions"][:: 9]:
        df = _read(out / c["file"], COLS)
        assert list(df["Time Step"]) == list(range(aero.N_STEPS + 1))
        np.testing.assert_allclose(df["flow-time"], np.arange(aero.N_STEPS + 1) * 0.02,
                                   rtol=0, atol=1e-12)
        rng = aero._condition_rng(20260313, c["id"])
        steady = aero.steady_coefficients(c["V_m_s"], c["alpha_deg"], c["beta_deg"])
        base = aero.steady_coefficients(c["V_m_s"], 0.0, 0.0)
        hist = aero.coefficient_history(steady, scale, c["V_m_s"], rng, base)
        for k in aero.COEFFICIENTS:
            assert np.array_equal(df[k].to_numpy(), hist[k]), k  # repr round-trips exactly


def test_project_ingest_reads_the_files(dataset):
    fluent = pytest.importorskip("pipeline.ingest.fluent")
    out, manifest = dataset
    c = manifest["aero"]["conditions"][5]
    rep = fluent.parse_report(out / c["file"])
    assert rep.columns == COLS and rep.values.shape == (aero.N_STEPS + 1, 8)
    mon = fluent.parse_report(out / c["monitor_file"])
    assert mon.columns == ["Time Step", *aero.MONITOR_COLUMNS, "flow-time"]


def test_last_period_average_recovers_the_truth(dataset):
    out, manifest = dataset
    conds = manifest["aero"]["conditions"]
    truth = aero.steady_state(*np.array([(c["V_m_s"], c["alpha_deg"], c["beta_deg"])
                                         for c in conds]).T)
    span = {k: np.ptp(truth.coefficients[k]) for k in aero.COEFFICIENTS}
    worst = dict.fromkeys(aero.COEFFICIENTS, 0.0)
    for i, c in enumerate(conds):
        df = _read(out / c["file"], COLS)
        n = int(round(aero.transient_period_s(c["V_m_s"]) / 0.02))
        for k in aero.COEFFICIENTS:
            err = abs(df[k].to_numpy()[-n:].mean() - truth.coefficients[k][i]) / span[k]
            worst[k] = max(worst[k], err)
            # the transient is visible: the first period departs from the steady value
            assert np.ptp(df[k].to_numpy()[:n]) > 0.01 * span[k]
    assert max(worst.values()) < 2e-3, worst


def test_monitor_histories(dataset):
    out, manifest = dataset
    conds = manifest["aero"]["conditions"]
    truth = aero.steady_state(*np.array([(c["V_m_s"], c["alpha_deg"], c["beta_deg"])
                                         for c in conds]).T)
    mag = np.linalg.norm(truth.monitor_displacement_m, axis=2)
    cols = ["Time Step", *aero.MONITOR_COLUMNS, "flow-time"]
    for i, c in enumerate(conds):
        df = _read(out / c["monitor_file"], cols)
        assert np.all(df[list(aero.MONITOR_COLUMNS)].to_numpy() >= 0.0)
        n = int(round(aero.transient_period_s(c["V_m_s"]) / 0.02))
        avg = df[list(aero.MONITOR_COLUMNS)].to_numpy()[-n:].mean(axis=0)
        np.testing.assert_allclose(avg, mag[i], rtol=0.01, atol=1e-5)
        assert df["disp-nose"].iloc[0] < 0.05 * mag[i, 0] + 1e-5  # starts undeformed
    # deformation grows with dynamic pressure (same incidence, four speeds)
    by_id = {c["id"]: i for i, c in enumerate(conds)}
    seq = [mag[by_id[aero.condition_id(V, 20.0, 30.0)], 1] for V in GRID_V]
    np.testing.assert_allclose(np.array(seq) / seq[0], (np.array(GRID_V) / 5.0) ** 2, rtol=0.1)
    assert 0.01 < max(seq) < 1.0  # metres: visible, far below the 5 m radius


def test_determinism_and_grid_independence(dataset, tmp_path):
    out, manifest = dataset
    again = aero.generate_fluent(tmp_path / "a")
    assert again == manifest
    for c in manifest["aero"]["conditions"]:
        for key in ("file", "monitor_file"):
            assert (out / c[key]).read_bytes() == (tmp_path / "a" / c[key]).read_bytes()
    sub = aero.generate_fluent(tmp_path / "b", V_m_s=(10.0,), alpha_deg=(0.0, 5.0),
                               beta_deg=(30.0,))
    for c in sub["aero"]["conditions"]:
        assert (out / c["file"]).read_bytes() == (tmp_path / "b" / c["file"]).read_bytes()
    other = aero.generate_fluent(tmp_path / "c", V_m_s=(10.0,), alpha_deg=(0.0,),
                                 beta_deg=(30.0,), seed=1)
    f = other["aero"]["conditions"][0]["file"]
    assert (out / f).read_bytes() != (tmp_path / "c" / f).read_bytes()


def test_custom_structure_and_monitor_points(tmp_path):
    stiff = aero.CantileverDeflection(bending_stiffness_nm2=1e9,
                                      support_stiffness_nm_per_rad=1e11)
    pts = {"disp-a": (10.0, 2.0, 3.0), "disp-b": (-20.0, 0.0, 1.0)}
    man = aero.generate_fluent(tmp_path, V_m_s=(20.0,), alpha_deg=(20.0,), beta_deg=(30.0,),
                               static_deflection=stiff, monitor_points=pts)
    c = man["aero"]["conditions"][0]
    df = _read(tmp_path / c["monitor_file"], ["Time Step", "disp-a", "disp-b", "flow-time"])
    assert df["disp-b"].iloc[-1] < 5e-3  # a stiff hull barely moves
    soft = aero.steady_coefficients(20.0, 20.0, 30.0)
    hard = aero.steady_coefficients(20.0, 20.0, 30.0, stiff)
    rigid = aero.steady_coefficients(20.0, 20.0, 30.0, aero.zero_deflection)
    assert abs(hard["cm"] - rigid["cm"]) < 0.05 * abs(soft["cm"] - rigid["cm"])
    with pytest.raises(ValueError, match="duplicate"):
        aero.generate_fluent(tmp_path / "d", alpha_deg=(5.0, 5.0))
