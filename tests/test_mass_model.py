"""One consistent mass model (MODEL.md §8; issue 16 §2, issue 17 §1).

- The participation factors against their nodal recomputation, and the convention of the
  point they are about (``structure.participation_about``): a dataset whose factors are
  about the Mechanical model's origin gives the same basis as one whose factors are about
  the body origin; a wrong declaration is refused at fit-modal, with the point and the
  numbers.
- The vehicle's mass properties against the nodal model: refused when the manifest says
  they describe the FE structure and do not, reported when they are independent (the
  reference's Table 1).
- The FE mass source: M_RB of the nodal model against the FE model's own rigid-body
  matrix (the generator's beam), M_re against the participation factors.
- Lamb's added mass: the k-factors against Lamb's table and the limits, the hull's
  matrix against a closed form of the generator's hull.
- The side-by-side table and the M_sys eigenvalues against what the plant builds.
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import warnings

import numpy as np
import pandas as pd
import pytest
import yaml

from airship_datasets import second
from airship_datasets.hull import Hull
from airship_datasets.structure import build_model
from pipeline.errors import InputError
from pipeline.fit.modal import build_modal_basis
from pipeline.fit.modal.added_mass import lamb_k_factors
from pipeline.ingest.stage import ingest
from pipeline.options import AddedMassSource, MassSource, ModalBasisOptions, PlantOptions
from pipeline.sim.build import build_plant

from conftest import REPO, mech_num

REF = REPO / "data" / "raw" / "reference"
GAMMA = ["gamma_x", "gamma_y", "gamma_z", "gamma_rx", "gamma_ry", "gamma_rz"]


def _basis(result, **opts):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_modal_basis(result.mode_shapes, result.modes, result.vehicle,
                                 ModalBasisOptions(**opts))


def _copy(dst):
    """The reference dataset, hard-linked (a file that changes is unlinked first)."""
    shutil.copytree(REF, dst, copy_function=os.link)
    return dst


def _put(path, text: str) -> None:
    path.unlink()
    path.write_bytes(text.encode())


def _manifest(root, edit) -> None:
    p = root / "manifest.yaml"
    m = yaml.safe_load(p.read_text())
    edit(m)
    _put(p, yaml.safe_dump(m, sort_keys=False))


# -- participation factors: the convention, and the check ------------------------------------

R_MODEL = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
"""Body to model axes: a CAD frame with x aft and z up (pi about y)."""
O_MODEL = np.array([23.75, 0.0, 0.0])
"""Body coordinates of the model's origin: the nose tip."""


def _in_model_frame(root, about: str):
    """Rewrite the reference's Mechanical exports in a model frame at the nose tip with x
    aft and z up (x_model = R^T (x_body - o)), its participation factors about ``about``
    (``model_origin``: Gamma_r = R^T (Gamma_r,body - o x Gamma_t,body), as MAPDL writes
    them; ``body_origin``: R^T Gamma_r,body), and the manifest saying so."""
    man = yaml.safe_load((root / "manifest.yaml").read_text())
    st = man["structure"]
    for e in st["modes"]:
        comps, xyz = {}, None
        for d in "xyz":
            rows = (root / e["files"][d]).read_bytes().decode().split("\r\n")[1:]
            rows = [r.split("\t") for r in rows if r]
            xyz = np.array([[float(c) for c in r[1:4]] for r in rows])
            comps[d] = np.array([float(r[4]) for r in rows])
            nodes = [r[0] for r in rows]
        u = np.stack([comps[d] for d in "xyz"], axis=1) @ R_MODEL  # rows: R^T u
        x_m = (xyz - O_MODEL) @ R_MODEL
        for k, d in enumerate("xyz"):
            head = ("Node Number\tX Location (m)\tY Location (m)\tZ Location (m)\t"
                    "Directional Deformation (m)")
            body = ["\t".join([n, *map(mech_num, p), mech_num(v)])
                    for n, p, v in zip(nodes, x_m, u[:, k])]
            _put(root / e["files"][d], "\r\n".join([head, *body]) + "\r\n")
    p = root / st["participation_file"]
    ls = p.read_bytes().decode().split("\r\n")
    out = [ls[0]]
    for ln in ls[1:]:
        if ln:
            c = ln.split("\t")
            g = np.array([float(x) for x in c[2:]])
            gr = g[3:] - np.cross(O_MODEL, g[:3]) if about == "model_origin" else g[3:]
            out.append("\t".join(c[:2] + [repr(float(x)) for x in (*R_MODEL.T @ g[:3],
                                                                      *R_MODEL.T @ gr)]))
    _put(p, "\r\n".join(out) + "\r\n")
    st["to_body"] = {"rotation": R_MODEL.tolist(), "origin_m": O_MODEL.tolist()}
    st["participation_about"] = about
    _put(root / "manifest.yaml", yaml.safe_dump(man, sort_keys=False))
    return root


@pytest.fixture(scope="module")
def model_frames(tmp_path_factory):
    """The reference in a CAD-like model frame, factors about the model's and the body's
    origin; ingested (vehicle and structure)."""
    d = tmp_path_factory.mktemp("frames")
    out = {}
    for about in ("model_origin", "body_origin"):
        root = _in_model_frame(_copy(d / about / "reference"), about)
        out[about] = (root, ingest(root, ("vehicle", "structure")))
    return out


def test_factors_about_the_model_origin_give_the_basis_of_factors_about_the_body(
        model_frames, reference_data):
    """Issue 16 §2, done when: the two conventions give the same basis, the one of the
    dataset exported in the body frame."""
    a = model_frames["model_origin"][1]
    b = model_frames["body_origin"][1]
    np.testing.assert_allclose(a.modes[GAMMA].to_numpy(), b.modes[GAMMA].to_numpy(),
                               rtol=1e-12, atol=1e-9)
    ba, bb = _basis(a), _basis(b)
    for v in ba.data_vars:
        if ba[v].dtype.kind == "f":
            np.testing.assert_allclose(ba[v].values, bb[v].values, rtol=1e-9, atol=1e-9,
                                       err_msg=v)
    # and the body-frame export's basis (the shipped one), to the 5 printed digits
    ref = reference_data[2]
    np.testing.assert_allclose(ba["M_re"].values, ref["M_re"].values, rtol=2e-4, atol=1e-3)
    np.testing.assert_allclose(ba["M_RB_fe"].values, ref["M_RB_fe"].values, rtol=1e-3,
                               atol=1e-3 * ref["M_RB_fe"].values.max())
    assert ba.attrs["participation_about"] == "model_origin"
    assert bb.attrs["participation_about"] == "body_origin"
    assert float(np.abs(np.array(ba.attrs["participation_origin_m"].split(","), float)).max()
                 ) < 0.01


def test_factors_about_the_wrong_point_are_refused_with_the_point(model_frames):
    """Factors about the model's origin (the nose tip) declared as about the body origin:
    fit-modal finds the point they are about, 23.75 m forward, and names the file, the
    column, both numbers and the manifest keys."""
    root, _ = model_frames["model_origin"]
    wrong = _copy_dataset(root, root.parent.parent / "wrong" / "reference")
    _manifest(wrong, lambda m: m["structure"].__setitem__("participation_about", "body_origin"))
    res = ingest(wrong, ("vehicle", "structure"))
    with pytest.raises(InputError) as e:
        _basis(res)
    err = e.value
    msg = str(err)
    assert err.path == str(wrong / "mechanical" / "participation.txt"), msg
    assert err.column in ("ROTY", "ROTZ"), msg
    o = [float(x) for x in msg.split("about the point (")[1].split(")")[0].split(", ")]
    # the rotational factors about o shift by o x Gamma_t: ingest left them about the nose
    assert abs(o[0] - 23.75) < 0.05 and abs(o[2]) < 0.05, msg
    assert "structure.participation_about = body_origin" in msg
    assert "structure.to_body.origin_m" in msg
    nums = [float(x) for x in msg.split(" is ")[1].split(" after ingest")[0:1]]
    assert nums and math.isfinite(nums[0])
    assert "recomputed from the mode shapes" in msg


def _copy_dataset(src, dst):
    shutil.copytree(src, dst, copy_function=os.link)
    return dst


def test_shipped_participation_factors_agree_with_the_nodal_recomputation(reference_data,
                                                                         skyship_b_data):
    """Both datasets pass the check with room to spare, and the stored numbers are the
    modes table's and the recomputation's (the tolerance is stated in the attributes)."""
    for (_, _, basis), tight in ((reference_data, 0.002), (skyship_b_data, 0.03)):
        err = basis["participation_error"].values
        assert np.nanmax(err) <= basis.attrs["participation_rtol"]
        assert np.nanmax(err) < tight  # measured 0.0011, 0.017
        assert np.nanmax(err) == pytest.approx(basis.attrs["participation_max_error"])
        o = np.array(basis.attrs["participation_origin_m"].split(","), float)
        assert np.linalg.norm(o) < 0.01  # m; tolerance 1 % of the hull length
        scale = np.sqrt(np.diag(basis["M_RB_fe"].values))
        np.testing.assert_allclose(
            np.abs(basis["participation_table"] - basis["participation_nodal"]).values / scale,
            err)


def test_full_shape_M_re_agrees_with_its_nodal_recomputation(reference_processed):
    """Issue 17 §1: for full shapes, the participation factors' M_re and the FE mass
    source's M_re_fe (R^T M Phi of the nodal model) agree within the stated tolerance
    (participation_rtol of the rigid-body norm; 0.11 % on the reference)."""
    res = ingest(REF, ("vehicle", "structure"))
    b = _basis(res, selection="auto")
    scale = np.sqrt(np.diag(b["M_RB_fe"].values))[:, None]
    err = np.abs(b["M_re"].values - b["M_re_fe"].values) / scale
    assert err.max() <= b.attrs["participation_rtol"]
    assert err.max() < 0.002
    # for the paper's split coordinates they differ by design: the factors hold the
    # dropped component (the propulsion units' axial motion in lateral bending)
    p = _basis(res)
    rz = list(p["dof"].values).index("rz")
    q1y = list(p["mode"].values).index("q1y")
    assert abs(p["M_re"].values[rz, q1y]) > 1.05 * abs(p["M_re_fe"].values[rz, q1y])


# -- the vehicle's mass properties -----------------------------------------------------------

def test_inconsistent_inertia_is_refused_at_fit_modal_with_numbers(tmp_path, caplog):
    """The reference's Table 1 inertia declared as the FE structure's: fit-modal stops,
    naming the manifest line and every property beyond the tolerance with both numbers;
    nothing is written. Declared independent (as shipped), the same differences are
    reported in the basis and the log."""
    from pipeline.fit.stage import run_modal
    from pipeline.ingest.stage import run as run_ingest

    root = _copy(tmp_path / "reference")
    _manifest(root, lambda m: m["vehicle"].pop("mass_properties_source"))
    run_ingest(root, tmp_path / "ingest", ("vehicle", "structure"))
    with pytest.raises(InputError) as e:
        run_modal(tmp_path / "ingest", tmp_path / "fit", ModalBasisOptions())
    err = e.value
    msg = str(err)
    assert err.path == str(root / "manifest.yaml")
    assert err.column == "vehicle.inertia_kg_m2"
    text = (root / "manifest.yaml").read_text().splitlines()
    assert text[err.line - 1].strip().startswith("inertia_kg_m2"), msg
    for name, a in (("Ixx", 107000), ("Iyy", 282000), ("Izz", 211000), ("Ixz", 70)):
        assert f"{name}: manifest {a}, nodal model " in msg, msg
    assert "mass:" not in msg and "m z_G" not in msg  # mass and CG agree (the closure)
    assert "mass_properties_source: independent" in msg
    assert not (tmp_path / "fit").exists() or not any((tmp_path / "fit").iterdir())
    # as shipped: reported, with the same numbers
    caplog.set_level(logging.INFO, logger="pipeline")
    run_ingest(REF, tmp_path / "ingest2", ("vehicle", "structure"))
    p = run_modal(tmp_path / "ingest2", tmp_path / "fit2", ModalBasisOptions())
    import xarray as xr

    with xr.open_dataset(p) as b:
        bad = b.attrs["mass_inconsistencies"].split("; ")
    assert [s.split(":")[0] for s in bad] == ["Ixx", "Iyy", "Izz", "Ixz"]
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    for s in bad:
        assert any(s in w for w in warned), (s, warned)


def test_fe_rigid_mass_is_the_fe_models(reference_data, skyship_b_data):
    """M_RB_fe (the nodal model on the exported mesh) against the generator's own FE beam
    rigid-body matrix, entry by entry relative to sqrt(M_ii M_jj): within the fit's
    rigid_mass_rtol (measured 0.3 % on the reference, 0.5 % on skyship_b). On skyship_b
    the manifest's mass properties are that FE matrix, and pass the check."""
    ref_model = build_model()
    sky_model = build_model(n_nodes=second.N_NODES, seed=second.SEED,
                            params=second.structure_params(), hull=second.HULL)
    for (_, _, basis), model in ((reference_data, ref_model), (skyship_b_data, sky_model)):
        fe, truth = basis["M_RB_fe"].values, model.rigid_body_mass_matrix()
        d = np.sqrt(np.diag(truth))
        assert np.abs((fe - truth) / np.outer(d, d)).max() < basis.attrs["rigid_mass_rtol"]
    basis = skyship_b_data[2]
    assert basis.attrs["mass_properties_source"] == "mass_model"
    assert basis.attrs["mass_inconsistencies"] == ""
    assert basis.attrs["rigid_mass_max_error"] < basis.attrs["rigid_mass_rtol"]


# -- Lamb's added mass ------------------------------------------------------------------------

LAMB_TABLE = [  # a/b, k1, k2, k' (Lamb 1932, Hydrodynamics, 6th ed., §373)
    (1.50, 0.305, 0.621, 0.094), (2.00, 0.209, 0.702, 0.240), (2.51, 0.156, 0.763, 0.367),
    (2.99, 0.122, 0.803, 0.465), (3.99, 0.082, 0.860, 0.608), (4.99, 0.059, 0.895, 0.701),
    (6.01, 0.045, 0.918, 0.764), (6.97, 0.036, 0.933, 0.805), (8.01, 0.029, 0.945, 0.840),
    (9.97, 0.021, 0.960, 0.883),
]


def test_lamb_k_factors_against_lambs_table_and_the_limits():
    for ab, *want in LAMB_TABLE:
        # the table's 3 decimals, computed by hand in 1918: within 0.003
        np.testing.assert_allclose(lamb_k_factors(ab), want, atol=3e-3, err_msg=str(ab))
    np.testing.assert_allclose(lamb_k_factors(1.0 + 1e-6), (0.5, 0.5, 0.0), atol=1e-5)  # sphere
    np.testing.assert_allclose(lamb_k_factors(1e5), (0.0, 1.0, 1.0), atol=1e-4)  # slender
    with pytest.raises(ValueError):
        lamb_k_factors(1.0)


def test_lamb_added_mass_of_the_reference_hull_against_its_closed_form(reference_data):
    """The generator's hull is two half-ellipsoids (nose a_n = 20 m, tail a_t = 30 m,
    R = 5 m): Vol = 2/3 pi R^2 (a_n + a_t) = that of the 50 m x 10 m spheroid, so a/b = 5,
    and the displaced air's moment of inertia about the centre of volume is
    rho (2/15 pi R^2 (a_n^3 + a_t^3) - Vol s_c^2 + 2/15 pi R^4 (a_n + a_t)) (for a = a_n =
    a_t: rho Vol (a^2 + R^2) / 5, Lamb's). The basis's Lamb matrix from the mesh agrees
    within the slicing and mesh error (0.3 %); Table 1's is more than 20 x larger."""
    v, _, basis = reference_data
    h = Hull()
    an, at, R = h.nose_semi_axis_m, h.tail_semi_axis_m, h.radius_m
    rho = v.atmosphere.density_kg_m3
    vol = 2.0 / 3.0 * math.pi * R**2 * (an + at)
    s_c = math.pi * R**2 * (an**2 - at**2) / 4.0 / vol
    i_f = rho * (2.0 / 15.0 * math.pi * R**2 * (an**3 + at**3) - vol * s_c**2
                 + 2.0 / 15.0 * math.pi * R**4 * (an + at))
    k1, k2, kp = lamb_k_factors((an + at) / math.sqrt(6.0 * vol / (math.pi * (an + at))))
    assert basis.attrs["lamb_fineness"] == pytest.approx(5.0, rel=1e-3)
    M = basis["added_mass_lamb"].values
    np.testing.assert_allclose(np.diag(M), [k1 * rho * vol, k2 * rho * vol, k2 * rho * vol,
                                            0.0, kp * i_f, kp * i_f], rtol=3e-3, atol=1e-9)
    np.testing.assert_allclose(M, M.T)
    # the transfer from the centre of volume x_c to the origin: m26 = m22 x_c, m35 = -m33 x_c
    x_c = float(basis.attrs["added_mass_lamb_source"].split("x_c = ")[1].split(" m")[0])
    assert M[1, 5] == pytest.approx(M[1, 1] * x_c, rel=1e-3, abs=1e-9)
    assert M[2, 4] == pytest.approx(-M[2, 2] * x_c, rel=1e-3, abs=1e-9)
    assert np.linalg.eigvalsh(M[[0, 1, 2, 4, 5]][:, [0, 1, 2, 4, 5]]).min() > 0
    assert (np.diag(v.added_mass_matrix())[[0, 1, 2, 4, 5]] > 20 * np.diag(M)[[0, 1, 2, 4, 5]]
            ).all()


# -- the side-by-side table and the eigenvalues ---------------------------------------------

def test_mass_comparison_and_eigenvalues_are_what_the_plant_builds(reference_data):
    v, table, basis = reference_data
    tab = basis["mass_comparison"]
    man = tab.sel(mass_column="manifest")
    assert float(man.sel(mass_entry="mass")) == v.mass_kg
    assert float(man.sel(mass_entry="z_G")) == v.cg_m[2]
    assert float(man.sel(mass_entry="Izz")) == 211000.0
    assert float(man.sel(mass_entry="Ixz")) == 70.0
    assert float(man.sel(mass_entry="m55")) == 585000.0
    fe = basis["M_RB_fe"].values
    assert float(tab.sel(mass_entry="mass", mass_column="fe")) == fe[0, 0]
    assert float(tab.sel(mass_entry="Ixz", mass_column="fe")) == -fe[3, 5]
    assert float(tab.sel(mass_entry="z_G", mass_column="fe")) == pytest.approx(
        fe[0, 4] / fe[0, 0])
    assert np.isnan(float(tab.sel(mass_entry="m22", mass_column="fe")))
    assert float(tab.sel(mass_entry="m22", mass_column="lamb")) == \
        basis["added_mass_lamb"].values[1, 1]
    eig = basis["M_sys_eigenvalues"]
    for case, po in (("table1+manifest", PlantOptions(mass_model=MassSource.TABLE1,
                                                      added_mass_source=AddedMassSource.MANIFEST)),
                     ("fe+lamb", PlantOptions()), ("fe+manifest",
                                                   PlantOptions(added_mass_source=AddedMassSource.MANIFEST))):
        P, _ = build_plant(v, table, basis, po)
        np.testing.assert_allclose(eig.sel(mass_case=case).values,
                                   np.linalg.eigvalsh(P.inertia.M), rtol=1e-9, atol=1e-9)
    # the review's numbers: Table 1 with the participation factors is indefinite without
    # added mass (-0.79) and with Lamb's; the FE source is definite in every case
    assert float(eig.sel(mass_case="table1+none").min()) == pytest.approx(-0.79, abs=0.01)
    assert float(eig.sel(mass_case="table1+lamb").min()) < 0
    for a in ("none", "manifest", "lamb"):
        assert float(eig.sel(mass_case=f"fe+{a}").min()) > 0
    pd_ = basis.attrs["M_sys_positive_definite"]
    assert "fe+none: yes" in pd_ and "table1+none: no" in pd_
    assert isinstance(pd.Series(basis["mass_entry_units"].values).iloc[0], str)
