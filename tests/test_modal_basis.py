"""Reduced modal basis (pipeline.fit.modal) on the shipped reference dataset.

Truth comes from the reference generator (`airship_datasets.structure.build_model`):
`axis_shape` (axis displacement and centreline slope), `section_rotation` and
`point_shapes` (rigidly attached points). The exported shapes carry 5
significant digits, so tolerances are stated relative to each mode's largest
axis displacement / slope along the hull. At a concentrated mass (every
propeller mount) the centreline slope jumps; there the truth slope is the mean
of the two one-sided slopes, which is what the fit reports.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from airship_datasets.structure import build_model
from pipeline.errors import InputError
from pipeline.fit.modal import ModalBasisWarning, build_modal_basis
from pipeline.fit.modal.wrench import allocation_matrix_of
from pipeline.ingest.stage import run as run_ingest
from pipeline.options import ModalBasisOptions
from pipeline.vehicle import Propeller, load_vehicle

REPO = Path(__file__).resolve().parents[1]
RAW = REPO / "data" / "raw" / "reference"
ALL_MODES = (1, 2, 3, 4, 5, 6, 7, 8, 25, 26)


@pytest.fixture(scope="module")
def truth():
    return build_model()


@pytest.fixture(scope="module")
def ingest_paths(tmp_path_factory: pytest.TempPathFactory, truth) -> dict[str, Path]:
    # `truth` is built first on purpose: on a 2-core machine the generator's LAPACK calls
    # (OpenBLAS threads) ran 20x slower right after the ingest stage than before it
    return run_ingest(RAW, tmp_path_factory.mktemp("ingest"))


@pytest.fixture(scope="module")
def tables(ingest_paths) -> tuple[pd.DataFrame, pd.DataFrame]:
    return pd.read_parquet(ingest_paths["mode_shapes"]), pd.read_parquet(ingest_paths["modes"])


@pytest.fixture(scope="module")
def vehicle(ingest_paths):
    return load_vehicle(ingest_paths["vehicle"])


@pytest.fixture(scope="module")
def paper(tables, vehicle) -> xr.Dataset:
    return build_modal_basis(*tables, vehicle, ModalBasisOptions())


@pytest.fixture(scope="module")
def paper_arm(tables, vehicle) -> xr.Dataset:
    return build_modal_basis(*tables, vehicle, ModalBasisOptions(allocation_shapes="arm"))


def assert_names_manifest_line(err: InputError, needle: str, after: str) -> None:
    """The error names the reference manifest and the line of the first ``needle`` after
    the first ``after`` (found here in the file's text, not through the package)."""
    lines = (RAW / "manifest.yaml").read_text().splitlines()
    start = next(i for i, t in enumerate(lines) if after in t)
    want = next(i for i, t in enumerate(lines) if i > start and needle in t) + 1
    assert Path(err.path) == RAW / "manifest.yaml", str(err)
    assert err.line == want, str(err)
    assert f"manifest.yaml, line {want}" in str(err)


def _truth_axis(truth, mode: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis displacement and the mean of the one-sided slopes at x; (k, 3) each."""
    lo, hi = truth.hull.x_tail_m, truth.hull.x_nose_m
    d, _ = truth.axis_shape(mode - 1, x)
    s = 0.5 * (truth.axis_shape(mode - 1, np.clip(x - 1e-7, lo, hi))[1]
               + truth.axis_shape(mode - 1, np.clip(x + 1e-7, lo, hi))[1])
    return d, s


def _scales(truth, mode: int) -> tuple[float, float]:
    xs = np.linspace(truth.hull.x_tail_m, truth.hull.x_nose_m, 4001)
    d, s = truth.axis_shape(mode - 1, xs)
    return float(np.abs(d).max()), float(np.abs(s).max())


# --- generalised mass and participation ---------------------------------------------------


def test_full_shapes_nodal_generalised_mass_is_identity(tables, vehicle):
    ds = build_modal_basis(*tables, vehicle,
                           ModalBasisOptions(selection="modes", modes=ALL_MODES))
    m = ds["generalized_mass_nodal"].values
    # achieved on the shipped mesh: max |diag - 1| = 0.41 % (torsion), off-diagonal 3.4e-4
    assert np.abs(np.diag(m) - 1.0).max() < 0.01
    assert np.abs(m - np.diag(np.diag(m))).max() < 0.005
    np.testing.assert_array_equal(ds["generalized_mass"].values, np.eye(len(ALL_MODES)))
    np.testing.assert_allclose(np.diag(ds["stiffness"].values), ds["omega_rad_s"].values ** 2)
    # participation factors recomputed from the nodal shapes: achieved 0.21 % of column max
    g, gn = ds["M_re"].values, ds["M_re_nodal"].values
    assert (np.abs(g - gn).max(axis=1) / np.abs(g).max(axis=1)).max() < 0.01
    # nodal mass model reproduces the vehicle's mass and CG (2682 kg, z_G = 1.898 m)
    rb = ds["rigid_mass_nodal"].values
    assert rb[0, 0] == pytest.approx(2682.0, rel=0.005)
    assert rb[0, 4] / rb[0, 0] == pytest.approx(1.898, abs=0.01)
    assert ds.attrs["hull_volume_mesh_m3"] == pytest.approx(2617.99, rel=0.002)


def test_split_basis_mass_below_one_frequency_preserved(paper):
    m = np.diag(paper["generalized_mass"].values)
    assert np.all(m < 1.0) and np.all(m > 0.5)
    np.testing.assert_array_equal(paper["generalized_mass"].values,
                                  np.diag(np.diag(paper["generalized_mass_nodal"].values)))
    k, c = np.diag(paper["stiffness"].values), np.diag(paper["damping"].values)
    np.testing.assert_allclose(np.sqrt(k / m), paper["omega_rad_s"].values, rtol=1e-12)
    np.testing.assert_allclose(c / (2 * m * np.sqrt(k / m)), 0.02, rtol=1e-12)
    # MODEL.md §3: q_jy couples through Y and ROTZ only, q_jz through Z and ROTY only
    mre = paper["M_re"].sel(mode=["q1y", "q2y"]).values
    assert np.all(mre[[0, 2, 3, 4]] == 0) and np.all(mre[[1, 5]] != 0)
    mre = paper["M_re"].sel(mode=["q1z", "q2z"]).values
    assert np.all(mre[[0, 1, 3, 5]] == 0) and np.all(mre[[2, 4]] != 0)


# --- point evaluation ----------------------------------------------------------------------


def test_paper_mount_and_monitor_values_match_truth(paper, truth):
    x = paper["point_position"].values[:, 0]
    for name in paper["mode"].values:
        mode = int(paper["source_mode"].sel(mode=name))
        comp = paper["component"].sel(mode=name).item()
        k = "xyz".index(comp)
        d, s = _truth_axis(truth, mode, x)
        dmax, smax = _scales(truth, mode)
        phi = paper["phi_axis"].sel(mode=name).values
        slope = paper["slope_axis"].sel(mode=name).values
        # split coordinate: the other components are exactly zero
        assert np.all(np.delete(phi, k, axis=1) == 0)
        err_d = np.abs(phi[:, k] - d[:, k])
        err_s = np.abs(slope[:, k] - s[:, k])
        # achieved: 1.0e-3 of the mode's max (mounts and monitors), slope 1.6 % (T1 in 2nd
        # lateral bending, where the slope jumps by 30 %), 2.1 % next to the clamp
        assert err_d.max() < 5e-3 * dmax, (name, err_d / dmax)
        assert err_s.max() < 0.03 * smax, (name, err_s / smax)
        # the error estimate bounds the actual error
        est_d = paper["phi_axis_err"].sel(mode=name).values[:, k]
        est_s = paper["slope_axis_err"].sel(mode=name).values[:, k]
        assert np.all(err_d <= 2 * est_d + 1e-4 * dmax), (name, err_d / dmax, est_d / dmax)
        assert np.all(err_s <= 2 * est_s + 2e-3 * smax), (name, err_s / smax, est_s / smax)


def test_section_and_arm_shapes_match_rigid_attachment(tables, vehicle, truth):
    ds = build_modal_basis(*tables, vehicle, ModalBasisOptions(selection="auto"))
    pos = ds["point_position"].values
    pts = truth.point_shapes(pos)
    for j, name in enumerate(ds["mode"].values):
        mode = int(ds["source_mode"].values[j])
        dmax, smax = _scales(truth, mode)
        # rigid section (fitted rotation) vs the generator's rigidly attached points
        err = np.abs(ds["phi_section"].values[:, :, j] - pts[mode - 1])
        assert err.max() < 0.01 * dmax, (name, err.max() / dmax)
        # rigid outrigger from the slopes: U + (theta_x, -slope_z, slope_y) x arm
        d, s = _truth_axis(truth, mode, pos[:, 0])
        th = np.column_stack([truth.section_rotation(mode - 1, pos[:, 0])[:, 0],
                              -s[:, 2], s[:, 1]])
        arm = pos.copy()
        arm[:, 0] = 0.0
        want = d + np.cross(th, arm)
        err = np.abs(ds["phi_arm"].values[:, :, j] - want)
        assert err.max() < 0.02 * dmax, (name, err.max() / dmax)  # achieved 1.1 %
        # hull-axis stations, tips and support edges included: achieved 0.06 % and 1.2 %
        d, s = _truth_axis(truth, mode, ds["station_x"].values)
        assert np.abs(ds["phi_station"].values[:, :, j] - d).max() < 2e-3 * dmax
        assert np.abs(ds["slope_station"].values[:, :, j] - s).max() < 0.03 * smax
    area = truth.hull.section_area(ds["station_x"].values)
    assert np.abs(ds["section_area"].values - area).max() < 1e-3 * area.max()


def test_unstructured_mesh(vehicle, truth):
    """Random surface nodes, shuffled numbering, 5 digits: no ring structure to lean on."""
    hull = truth.hull
    rng = np.random.default_rng(7)
    n = 2500
    x = rng.uniform(hull.x_tail_m, hull.x_nose_m, 6 * n)
    x = x[rng.uniform(0.0, hull.radius_m, x.size) < hull.radius(x)][:n]
    th = rng.uniform(0.0, 2 * np.pi, x.size)
    r = hull.radius(x)
    pts = np.vstack([[hull.x_nose_m, 0, 0], [hull.x_tail_m, 0, 0],
                     np.column_stack([x, r * np.cos(th), r * np.sin(th)])])
    beam = (1, 2, 3, 4, 5)
    u = truth.point_shapes(pts)[[m - 1 for m in beam]]
    u = np.array([[float(f"{v:.4e}") for v in row] for row in u.reshape(-1, 1)]).reshape(u.shape)
    node = rng.permutation(np.arange(5000, 5000 + 3 * len(pts), 3))
    shapes = pd.concat([pd.DataFrame({"node": node, "mode": m, "x": pts[:, 0], "y": pts[:, 1],
                                      "z": pts[:, 2], "ux": u[k, :, 0], "uy": u[k, :, 1],
                                      "uz": u[k, :, 2]}) for k, m in enumerate(beam)])
    modes = pd.DataFrame({
        "mode": list(beam), "label": [truth.modes[m - 1].label for m in beam],
        "kind": [truth.modes[m - 1].kind for m in beam],
        "order": [truth.modes[m - 1].order for m in beam],
        "direction": [truth.modes[m - 1].direction for m in beam],
        "frequency_hz": truth.freqs_hz[[m - 1 for m in beam]],
        "omega_rad_s": truth.omega[[m - 1 for m in beam]]})
    for k, c in enumerate(("gamma_x", "gamma_y", "gamma_z", "gamma_rx", "gamma_ry", "gamma_rz")):
        modes[c] = truth.participation[[m - 1 for m in beam], k]
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModalBasisWarning)
        ds = build_modal_basis(shapes, modes, vehicle,
                               ModalBasisOptions(selection="modes", modes=beam))
    m = ds["generalized_mass_nodal"].values
    assert np.abs(np.diag(m) - 1.0).max() < 0.01  # achieved 0.1 %
    assert ds.attrs["supported_spans_m"]  # the clamped gondola span is found
    assert np.all(ds["class_agrees"].values == 1)
    xm = ds["point_position"].values[:, 0]
    for j, mode in enumerate(beam):
        if truth.modes[mode - 1].kind != "bending":
            continue
        d, s = _truth_axis(truth, mode, xm)
        dmax, smax = _scales(truth, mode)
        assert np.abs(ds["phi_axis"].values[:, :, j] - d).max() < 2e-3 * dmax
        assert np.abs(ds["slope_axis"].values[:, :, j] - s).max() < 0.02 * smax


# --- allocation ----------------------------------------------------------------------------


def test_P_is_the_cross_product(paper, vehicle):
    r = vehicle.propeller_positions()
    rng = np.random.default_rng(3)
    P = paper["P"].values
    assert list(paper["thrust"].values) == [f"T{i}{a}" for a in "xz" for i in range(1, 7)]
    for _ in range(5):
        tx, tz = rng.normal(size=6), rng.normal(size=6)
        T = np.column_stack([tx, np.zeros(6), tz])
        want = np.concatenate([T.sum(0), np.cross(r, T).sum(0)])
        np.testing.assert_allclose(P @ np.concatenate([tx, tz]), want, atol=1e-12)
    # the MODEL.md §4 rows
    np.testing.assert_array_equal(P, allocation_matrix_of(r, np.zeros((len(r), 3, 0))))
    np.testing.assert_array_equal(P[3], np.r_[np.zeros(6), r[:, 1]])
    np.testing.assert_array_equal(P[4], np.r_[r[:, 2], -r[:, 0]])
    np.testing.assert_array_equal(P[5], np.r_[-r[:, 1], np.zeros(6)])


def test_paper_B0_zero_rows_rank_and_pinv(paper):
    B = paper["B0"].values
    rows = list(paper["row"].values)
    assert rows == ["Fx", "Fy", "Fz", "L", "M", "N", "q1y", "q2y", "q1z", "q2z"]
    zero = [r for r, b in zip(rows, B) if np.all(b == 0)]
    assert zero == ["Fy", "q1y", "q2y"]
    assert paper.attrs["uncontrollable_channels"] == "Fy,q1y,q2y"
    assert [r for r, u in zip(rows, paper["uncontrollable"].values) if u] == zero
    # MODEL.md: rank 6 with 7 non-zero rows (Fz, M, q1z, q2z act through the pair sums)
    s = paper["B_singular_values"].values
    assert paper.attrs["B_rank"] == 6
    assert s[5] / s[0] > 1e-4 and s[6] / s[0] < 1e-12
    rng = np.random.default_rng(0)
    F = B @ rng.normal(size=12) * 100.0
    np.testing.assert_allclose(B @ np.linalg.pinv(B) @ F, F, atol=1e-9 * np.abs(F).max())
    null = paper["B_left_null"].values
    assert null.shape == (10, 4)
    np.testing.assert_allclose(null.T @ B, 0.0, atol=1e-12)
    np.testing.assert_allclose(null.T @ null, np.eye(4), atol=1e-12)


def test_pair_symmetry(paper, paper_arm):
    B = paper["B0"].values
    sym = lambda v: np.allclose(v[:3], v[3:6]) and np.allclose(v[6:9], v[9:])  # noqa: E731
    anti = lambda v: np.allclose(v[:3], -v[3:6]) and np.allclose(v[6:9], -v[9:])  # noqa: E731
    rows = list(paper["row"].values)
    for name in ("Fx", "Fz", "M", "q1z", "q2z"):
        assert sym(B[rows.index(name)]), name
    for name in ("L", "N"):
        assert anti(B[rows.index(name)]), name
    # Fz, M, q1z, q2z live in the 3-D space of pair sums: rank 3, hence rank(B0) = 6
    sub = B[[rows.index(r) for r in ("Fz", "M", "q1z", "q2z")]][:, 6:]
    assert np.linalg.matrix_rank(sub, tol=1e-9 * np.abs(sub).max()) == 3
    # arm shapes: lateral bending moves the mounts axially with opposite signs port/stbd
    Ba = paper_arm["B0"].values
    for name in ("q1y", "q2y"):
        assert anti(Ba[rows.index(name)]), name
        assert np.abs(Ba[rows.index(name)]).max() > 0


def test_arm_shapes_make_lateral_modes_controllable(paper, paper_arm, truth):
    assert paper_arm.attrs["uncontrollable_channels"] == "Fy"
    assert paper_arm.attrs["B_rank"] == 8
    assert paper.attrs["uncontrollable_channels"] != paper_arm.attrs["uncontrollable_channels"]
    # the q_y row's x-part is -y_i d(u_y)/dx at the mounts (u_x = -y w')
    pos = paper_arm["point_position"].values[:6]
    for name in ("q1y", "q2y"):
        mode = int(paper_arm["source_mode"].sel(mode=name))
        _, s = _truth_axis(truth, mode, pos[:, 0])
        row = paper_arm["B0"].sel(row=name).values
        dmax, _ = _scales(truth, mode)
        np.testing.assert_allclose(row[:6], -pos[:, 1] * s[:, 1], atol=0.02 * dmax)


# --- gravity, buoyancy, trim -----------------------------------------------------------------


def test_gravity_buoyancy_and_trim_offset(paper, truth, vehicle):
    grav, buoy = paper["gravity_factor"], paper["buoyancy_factor"]
    # gravity factor = translational participation of the kept component
    np.testing.assert_allclose(grav.sel(axis="z", mode="q1z"), 28.22, rtol=1e-4)
    np.testing.assert_allclose(grav.sel(axis="z"), paper["M_re_nodal"].sel(dof="z"),
                               rtol=0.01, atol=1e-9)
    # buoyancy factor vs (1/Vol) int A(x) U(x) dx from the generator's hull and beam
    xs = np.linspace(truth.hull.x_tail_m, truth.hull.x_nose_m, 20001)
    area = truth.hull.section_area(xs)
    vol = np.trapezoid(area, xs)
    for name in paper["mode"].values:
        mode = int(paper["source_mode"].sel(mode=name))
        k = "xyz".index(paper["component"].sel(mode=name).item())
        want = np.trapezoid(area * truth.axis_shape(mode - 1, xs)[0][:, k], xs) / vol
        assert buoy.sel(mode=name).values[k] == pytest.approx(want, rel=2e-3)  # achieved 1.5e-4
    # q_j = (g gravity_z - m g buoyancy_z) / K_jj; lateral offsets vanish
    g = vehicle.atmosphere.gravity_m_s2
    m = vehicle.mass_kg
    want = (g * grav.sel(axis="z") - m * g * buoy.sel(axis="z")) / np.diag(
        paper["stiffness"].values)
    np.testing.assert_allclose(paper["q_trim"].values, want.values, rtol=1e-12)
    assert np.all(paper["q_trim"].sel(mode=["q1y", "q2y"]).values == 0)
    assert paper["q_trim"].sel(mode="q1z") > 0  # aft body sags: tail down
    assert paper["trim_offset"].sel(point="tail", axis="z") > 0


# --- selection, classification, errors, output ---------------------------------------------


def test_auto_classification_agrees_with_reference_labels(tables, vehicle):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModalBasisWarning)
        ds = build_modal_basis(*tables, vehicle, ModalBasisOptions(selection="auto"))
    assert np.all(ds["class_agrees"].values == 1)
    assert ds.attrs["classification_disagreements"] == ""
    assert list(ds["mode"].values) == ["q1y", "q2y", "q1z", "q2z"]
    assert list(ds["source_mode"].values) == [1, 4, 2, 5]
    assert set(ds["component"].values) == {"xyz"}
    kinds = dict(zip(ds["exported_mode"].values, ds["class_kind"].values))
    assert kinds[3] == "torsion" and kinds[8] == "axial" and kinds[25] == "breathing"
    assert int(ds["class_harmonic"].sel(exported_mode=25)) == 2
    # a wrong manifest label is reported, not trusted
    shapes, modes = tables
    bad = modes.copy()
    bad.loc[bad["mode"] == 1, "direction"] = "z"
    with pytest.warns(ModalBasisWarning, match="mode 1"):
        ds2 = build_modal_basis(shapes, bad, vehicle, ModalBasisOptions(selection="auto"))
    assert int(ds2["class_agrees"].sel(exported_mode=1)) == 0
    assert list(ds2["source_mode"].values) == [1, 4, 2, 5]


def test_missing_mode_and_point_outside_mesh_raise(tables, vehicle):
    with pytest.raises(InputError, match=r"mode 9 .*\[1, 2, 3, 4, 5, 6, 7, 8, 25, 26\]"):
        build_modal_basis(*tables, vehicle, ModalBasisOptions(selection="modes", modes=(9,)))
    with pytest.raises(InputError, match="order 4"):
        build_modal_basis(*tables, vehicle, ModalBasisOptions(orders=(1, 4)))
    props = list(vehicle.propellers)
    props[0] = Propeller("T1", (30.0, 8.0, 0.0))
    moved = dataclasses.replace(vehicle, propellers=tuple(props))
    with pytest.raises(InputError, match=r"'T1'.*x = 30.*\[-26.25, 23.75\]") as e:
        build_modal_basis(*tables, moved, ModalBasisOptions())
    # the message names the manifest line of that propeller (through Vehicle.where)
    assert_names_manifest_line(e.value, "- name: T1", after="propellers:")


def test_mass_model_errors_name_the_manifest(tables, vehicle):
    """A concentrated mass off the mesh names its manifest line; no mass model names the key."""
    mm = vehicle.mass_model
    masses = list(mm.concentrated_masses)
    k = next(i for i, c in enumerate(masses) if c.name == "fin_top")
    masses[k] = dataclasses.replace(masses[k], attach_x_m=-40.0)
    moved = dataclasses.replace(vehicle, mass_model=dataclasses.replace(
        mm, concentrated_masses=tuple(masses)))
    with pytest.raises(InputError, match=r"concentrated mass 'fin_top'.*x = -40") as e:
        build_modal_basis(*tables, moved, ModalBasisOptions())
    assert_names_manifest_line(e.value, "- name: fin_top", after="concentrated_masses:")
    assert e.value.column == f"structure.mass_model.concentrated_masses[{k}]"
    for empty in (None, type(mm)()):
        with pytest.raises(InputError, match=r"structure\.mass_model is missing") as e:
            build_modal_basis(*tables, dataclasses.replace(vehicle, mass_model=empty))
        assert Path(e.value.path) == RAW / "manifest.yaml"
        assert e.value.column == "structure.mass_model"


def test_netcdf_roundtrip(paper, tmp_path):
    for name, var in paper.variables.items():
        if name not in paper.coords:
            # one unit, or one per group of entries, or none with the reason
            # (tests/test_cf.py reads them with UDUNITS)
            assert {"units", "component_units", "units_note"} & set(var.attrs), name
            assert "long_name" in var.attrs, name
        assert var.dtype != object, name
    for key in ("selection", "allocation_shapes", "B_rank", "uncontrollable_channels",
                "point_method"):
        assert key in paper.attrs
    path = tmp_path / "basis.nc"
    paper.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        xr.testing.assert_identical(back.load(), paper)
