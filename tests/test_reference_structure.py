"""Physics checks of the reference structural model (airship_datasets/structure.py).

Textbook cases for the elements (Euler-Bernoulli cantilever and free-free
beams, the inflated-beam cantilever deflection of Fichter / Le van & Wielgosz,
the pressurised membrane cylinder), then properties of the reference model:
mass budget, orthonormality, participation completeness, labels, symmetry,
determinism and the Mechanical-format round trip.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.linalg as sla

from airship_datasets import structure as st
from airship_datasets.hull import Hull

# beta_k L of a clamped-free and a free-free Euler-Bernoulli beam (Blevins, Table 8-1)
BETA_CANTILEVER = (1.87510407, 4.69409113, 7.85475744)
BETA_FREE_FREE = (4.73004074, 7.85320462)


def uniform_section(ea=1e9, ei=1e6, gj=5e8, gas=1e16, mu=2.0, rho_i=1e-9, rho_j=1.0):
    """Section function of a uniform beam (defaults: Euler-Bernoulli limit)."""

    def f(x):
        one = np.ones_like(np.asarray(x, dtype=float))
        return st.SectionProperties(ea * one, ei * one, ei * one, gj * one, gas * one,
                                    gas * one, mu * one, rho_i * one, rho_i * one, rho_j * one)

    return f


@pytest.fixture(scope="module")
def model() -> st.ReferenceStructure:
    return st.build_model(n_nodes=2000)


# --- elements against closed-form solutions --------------------------------------------


def test_beam_element_cantilever_matches_euler_bernoulli():
    L, ei, mu, ea, gj, rho_j = 10.0, 1e6, 2.0, 1e9, 5e8, 1.0
    x = np.linspace(0.0, L, 41)
    K, M = st.assemble_beam(x, uniform_section(ea=ea, ei=ei, gj=gj, mu=mu, rho_j=rho_j))
    free = np.arange(6, K.shape[0])
    w2 = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True)
    w = np.sqrt(w2)
    bending = np.array([b**2 * np.sqrt(ei / (mu * L**4)) for b in BETA_CANTILEVER])
    # each bending frequency appears twice (x-y and x-z planes)
    np.testing.assert_allclose(w[[0, 1, 2, 3, 4, 5]], np.repeat(bending, 2), rtol=1e-4)
    axial = np.pi / 2 * np.sqrt(ea / (mu * L**2))
    torsion = np.pi / 2 * np.sqrt(gj / (rho_j * L**2))
    assert np.min(np.abs(w - axial)) / axial < 1e-3
    assert np.min(np.abs(w - torsion)) / torsion < 1e-3


def test_beam_element_free_free_matches_euler_bernoulli():
    L, ei, mu = 10.0, 1e6, 2.0
    x = np.linspace(0.0, L, 41)
    K, M = st.assemble_beam(x, uniform_section(ei=ei, mu=mu))
    w2 = sla.eigh(K, M, eigvals_only=True)
    first = BETA_FREE_FREE[0] ** 2 * np.sqrt(ei / (mu * L**4))
    assert np.all(np.abs(w2[:6]) < 1e-6 * first**2)  # six rigid-body modes
    expected = np.repeat([b**2 * np.sqrt(ei / (mu * L**4)) for b in BETA_FREE_FREE], 2)
    np.testing.assert_allclose(np.sqrt(w2[6:10]), expected, rtol=1e-4)


def test_inflated_cantilever_tip_deflection_fichter():
    """Tip load on a pressurised tube: delta = F L^3 / (3 EI) + F L / (kGA + P)."""
    p = st.StructureParameters()
    r, L, F = 5.0, 25.0, 100.0
    t = p.thickness_m
    ei = p.youngs_modulus_pa * np.pi * r**3 * t
    gas = p.shear_coefficient * p.shear_modulus_pa * 2 * np.pi * r * t
    gas += p.pressure_differential_pa * np.pi * r**2
    x = np.linspace(0.0, L, 11)
    K, _ = st.assemble_beam(x, uniform_section(ei=ei, gas=gas, rho_i=1.0))
    free = np.arange(6, K.shape[0])
    f = np.zeros(K.shape[0])
    f[-6 + 2] = F  # u_z at the tip
    u = np.zeros_like(f)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    expected = F * L**3 / (3 * ei) + F * L / gas
    np.testing.assert_allclose(u[-6 + 2], expected, rtol=1e-9)
    # the shear term matters for an inflated beam (E/G = 2.84, L/r = 5)
    assert F * L / gas > 0.2 * F * L**3 / (3 * ei)


def test_hull_section_uses_fichter_shear_and_thin_tube_properties():
    p = st.StructureParameters()
    hull = Hull()
    budget = st.mass_budget(hull, p)
    x = np.array([hull.x_max_diameter_m, 10.0])
    s = st.hull_sections(hull, p, budget)(x)
    r, t = hull.radius(x), p.thickness_m
    np.testing.assert_allclose(s.ei_y, p.youngs_modulus_pa * np.pi * r**3 * t)
    np.testing.assert_allclose(s.gj, p.shear_modulus_pa * 2 * np.pi * r**3 * t)
    np.testing.assert_allclose(s.ea, p.youngs_modulus_pa * 2 * np.pi * r * t)
    np.testing.assert_allclose(
        s.gas_z,
        p.shear_coefficient * p.shear_modulus_pa * 2 * np.pi * r * t
        + p.pressure_differential_pa * np.pi * r**2,
    )


@pytest.mark.parametrize("n", [0, 2, 3])
def test_breathing_element_matches_pressurised_cylinder(n):
    """Simply supported membrane cylinder: the sin(m pi x / L) modes are exact."""
    p = dataclasses.replace(st.StructureParameters(), helium_gamma=0.0)
    R, L = 5.0, 40.0
    x = np.linspace(0.0, L, 81)
    K, M = st.breathing_matrices(lambda xx: np.full_like(xx, R),
                                 lambda xx: np.full_like(xx, 2 * np.pi * R), p, x, n, 1.0)
    free = np.setdiff1d(np.arange(K.shape[0]), [0, K.shape[0] - 2])
    w2 = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True,
                  subset_by_index=[0, 2])
    et, dp = p.youngs_modulus_pa * p.thickness_m, p.pressure_differential_pa
    k = np.arange(1, 4) * np.pi / L
    if n == 0:
        expected = et / R**2 + 0.5 * dp * R * k**2
    else:
        d = et / (1 - p.poisson_ratio**2) * R**2 / n**4
        expected = d * k**4 + 0.5 * dp * R * k**2 + dp * R * (n**2 - 1) / R**2
    np.testing.assert_allclose(w2, expected / p.areal_density_kg_m2, rtol=1e-5)


# --- the reference model -------------------------------------------------------------


def test_total_mass_and_centre_of_gravity(model):
    mrb = model.rigid_body_mass_matrix()
    m = mrb[0, 0]
    np.testing.assert_allclose(np.diag(mrb)[:3], 2682.0, rtol=1e-9)
    ur = mrb[:3, 3:]  # -m S(r_G)
    r_g = np.array([ur[1, 2], ur[2, 0], ur[0, 1]]) / m
    np.testing.assert_allclose(r_g, [0.0, 0.0, 1.898], atol=1e-9)
    assert abs(model.budget.total_kg - 2682.0) < 1e-9
    assert model.budget.internal_structure_kg > 0.0


def test_fe_mass_orthonormality(model):
    np.testing.assert_allclose(model.generalised_mass_fe, np.eye(model.n_modes), atol=1e-9)
    v = model.beam_vectors[model.free_dofs]
    m_ff = model.m_beam[np.ix_(model.free_dofs, model.free_dofs)]
    k_ff = model.k_beam[np.ix_(model.free_dofs, model.free_dofs)]
    beam = [i for i, mi in enumerate(model.modes) if mi.source == "beam"]
    np.testing.assert_allclose(v[:, beam].T @ m_ff @ v[:, beam], np.eye(len(beam)), atol=1e-9)
    np.testing.assert_allclose(v[:, beam].T @ k_ff @ v[:, beam],
                               np.diag(model.omega[beam] ** 2), atol=1e-6 * model.omega.max()**2)


def test_nodal_shapes_reproduce_unit_generalised_mass(model):
    """The manifest's nodal mass model recovers phi^T M phi = I within a few per cent."""
    gm = st.nodal_generalised_mass(model)
    np.testing.assert_allclose(np.diag(gm), 1.0, atol=0.03)
    assert np.abs(gm - np.diag(np.diag(gm))).max() < 0.03
    gamma = st.nodal_participation(model)
    scale = np.abs(model.participation).max(axis=0)
    assert np.all(np.abs(gamma - model.participation).max(axis=0) <= 0.02 * scale)


def test_participation_complete_and_bounded(model):
    all_sq = (model.all_beam_participation**2).sum(axis=0)
    np.testing.assert_allclose(all_sq, model.rigid_mass_free, rtol=1e-8)
    # the clamp holds the gondola: the free mass is below the vehicle mass
    assert np.all(model.rigid_mass_free[:3] < 2682.0)
    cum = np.cumsum(model.participation**2, axis=0)
    assert np.all(np.diff(cum, axis=0) >= 0.0)
    frac = cum[-1] / model.rigid_mass_free
    assert np.all(frac <= 1.0 + 1e-12)
    assert np.all(frac > 0.85)
    breathing = [i for i, mi in enumerate(model.modes) if mi.kind == "breathing"]
    assert np.all(model.participation[breathing] == 0.0)


def test_exported_set_contains_required_modes(model):
    have = {(m.kind, m.direction, m.order) for m in model.modes}
    for need in [("bending", "y", 1), ("bending", "y", 2), ("bending", "z", 1),
                 ("bending", "z", 2)]:
        assert need in have
    kinds = {m.kind for m in model.modes}
    assert {"torsion", "axial", "breathing"} <= kinds
    assert model.n_modes >= 8
    assert np.all(np.diff(model.freqs_hz) >= 0.0)
    assert np.all(model.freqs_hz > 0.0)


def test_bending_planes_are_decoupled(model):
    """A y-bending mode has no z displacement and vice versa (lateral/vertical symmetry)."""
    for i, m in enumerate(model.modes):
        u = model.shapes[i]
        if m.kind == "bending":
            own, other = (1, 2) if m.direction == "y" else (2, 1)
            assert np.abs(u[:, other]).max() <= 1e-10 * np.abs(u[:, own]).max()
        if m.kind == "torsion":
            assert np.abs(u[:, 0]).max() <= 1e-10 * np.abs(u).max()


def test_axis_accessors_match_the_nodal_shapes(model):
    mesh = model.mesh
    ring = int(mesh.ring.max()) // 3
    idx = np.flatnonzero(mesh.ring == ring)
    x = mesh.xyz[idx[0], 0]
    for i, m in enumerate(model.modes):
        disp, slope = model.axis_shape(i, x)
        if m.kind == "breathing":
            assert np.all(disp == 0.0) and np.all(slope == 0.0)
            continue
        np.testing.assert_allclose(model.shapes[i, idx].mean(axis=0), disp,
                                   atol=1e-12 + 1e-9 * np.abs(model.shapes[i]).max())
        h = 1e-4
        fd = (model.axis_shape(i, x + h)[0] - model.axis_shape(i, x - h)[0]) / (2 * h)
        np.testing.assert_allclose(slope, fd, atol=1e-6 * np.abs(model.shapes[i]).max())
    # arrays in, arrays out
    d, s = model.axis_shape(0, np.array([0.0, 10.0, 20.0]))
    assert d.shape == (3, 3) and s.shape == (3, 3)
    # the gondola span is clamped
    d, _ = model.axis_shape(0, model.budget.gondola_x_m)
    assert np.all(d == 0.0)


def test_static_deflection_direct_solve(model):
    pts = np.array([[model.hull.x_nose_m, 0, 0], [model.hull.x_tail_m, 0, 0], [-15.0, 7.0, 0]])
    f = np.array([0.0, 30.0, 100.0])
    u = model.static_deflection(pts, f, -20.0)
    assert u.shape == (3, 3)
    # the load is aft of the clamp: the fore body does not move
    assert np.all(u[0] == 0.0)
    assert u[1, 2] > 0.0 and u[1, 1] > 0.0
    # linearity and batching
    ub = model.static_deflection(pts, np.vstack([f, 2 * f]), np.array([-20.0, -20.0]))
    np.testing.assert_allclose(ub[1], 2 * u, rtol=1e-12)
    np.testing.assert_allclose(ub[0], u, rtol=1e-12)
    # Maxwell-Betti reciprocity between two axis points
    a, b = -8.0, -24.0
    uab = model.static_deflection(np.array([[a, 0, 0]]), np.array([0, 0, 1.0]), b)[0, 2]
    uba = model.static_deflection(np.array([[b, 0, 0]]), np.array([0, 0, 1.0]), a)[0, 2]
    np.testing.assert_allclose(uab, uba, rtol=1e-9)
    # a load on the clamped gondola span does nothing
    assert np.all(model.static_deflection(pts, f, model.budget.gondola_x_m) == 0.0)


def test_static_deflection_equals_superposition_of_all_modes(model):
    free = model.free_dofs
    k_ff = model.k_beam[np.ix_(free, free)]
    m_ff = model.m_beam[np.ix_(free, free)]
    w2, v = sla.eigh(k_ff, m_ff)
    pts = np.array([[model.hull.x_tail_m, 0.0, 0.0], [-15.0, -7.0, 0.0]])
    f = np.array([5.0, -40.0, 80.0])
    direct = model.static_deflection(pts, f, -18.0)
    dofs, c_disp, _ = st.beam_interpolation(model.x_beam, model.phi_y, model.phi_z, [-18.0])
    load = np.zeros(model.k_beam.shape[0])
    np.add.at(load, dofs[0], c_disp[0, :3].T @ f)
    q = v.T @ load[free] / w2
    u = np.zeros(model.k_beam.shape[0])
    u[free] = v @ q
    dofs_p, c_p, _ = st.beam_interpolation(model.x_beam, model.phi_y, model.phi_z, pts[:, 0])
    s6 = np.einsum("kri,ki->kr", c_p, u[dofs_p])
    arm = pts.copy()
    arm[:, 0] = 0.0
    modal = s6[:, :3] + np.cross(s6[:, 3:], arm)
    np.testing.assert_allclose(direct, modal, rtol=1e-8, atol=1e-14)
    # the exported modes alone give most of it (truncation, not a different model)
    trunc = model.static_deflection(pts, f, -18.0, modes=list(range(model.n_modes)))
    assert np.linalg.norm(trunc - direct) < 0.25 * np.linalg.norm(direct)


def test_point_shapes_are_rigid_section_motion(model):
    i = next(k for k, m in enumerate(model.modes) if m.kind == "torsion")
    x = -15.0
    u = model.point_shapes(np.array([[x, 7.0, 0.0], [x, -7.0, 0.0]]))[i]
    rot = model.section_rotation(i, x)
    np.testing.assert_allclose(u[0], np.cross(rot, [0.0, 7.0, 0.0]), atol=1e-15)
    np.testing.assert_allclose(u[0], -u[1], atol=1e-15)


def test_build_is_deterministic():
    a = st.build_model(n_nodes=600)
    b = st.build_model(n_nodes=600)
    np.testing.assert_array_equal(a.freqs_hz, b.freqs_hz)
    np.testing.assert_array_equal(a.shapes, b.shapes)
    np.testing.assert_array_equal(a.participation, b.participation)
    np.testing.assert_array_equal(a.node_numbers, b.node_numbers)
    assert a.labels == b.labels


def test_generate_is_deterministic(tmp_path):
    fa = st.generate_structure(tmp_path / "a", n_nodes=300)
    fb = st.generate_structure(tmp_path / "b", n_nodes=300)
    assert fa == fb
    names = sorted(p.name for p in (tmp_path / "a" / "mechanical").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "b" / "mechanical").iterdir())
    for name in names:
        a = (tmp_path / "a" / "mechanical" / name).read_bytes()
        assert a == (tmp_path / "b" / "mechanical" / name).read_bytes(), name


def test_written_files_parse_back(tmp_path, model):
    st.write_mechanical(model, tmp_path)
    frag = st.manifest_fragment(model)
    mech = tmp_path / "mechanical"
    order = np.argsort(model.node_numbers)
    for entry in frag["structure"]["modes"]:
        i = entry["mode"] - 1
        for k, d in enumerate("xyz"):
            path = tmp_path / entry["files"][d]
            raw = path.read_bytes()
            assert raw.count(b"\r\n") == model.mesh.n_nodes + 1
            assert raw.count(b"\n") == raw.count(b"\r\n")
            assert raw.split(b"\r\n")[0].decode() == st.MODE_FILE_HEADER
            df = pd.read_csv(path, sep="\t")
            nodes = df["Node Number"].to_numpy()
            assert np.all(np.diff(nodes) > 0)
            np.testing.assert_array_equal(nodes, model.node_numbers[order])
            val = df["Directional Deformation (m)"].to_numpy()
            ref = model.shapes[i, order, k]
            np.testing.assert_allclose(val, ref, rtol=5.1e-5, atol=1e-300)
            for j, c in enumerate(("X Location (m)", "Y Location (m)", "Z Location (m)")):
                np.testing.assert_allclose(df[c].to_numpy(), model.mesh.xyz[order, j],
                                           rtol=5.1e-5, atol=1e-9)
    fr = pd.read_csv(mech / "frequencies.txt", sep="\t")
    assert list(fr.columns) == ["Mode", "Frequency [Hz]"]
    np.testing.assert_allclose(fr["Frequency [Hz]"], model.freqs_hz, rtol=5.1e-5)
    pa = pd.read_csv(mech / "participation.txt", sep="\t")
    assert list(pa.columns) == ["Mode", "Frequency [Hz]", *st.PARTICIPATION_COLUMNS]
    np.testing.assert_allclose(pa[list(st.PARTICIPATION_COLUMNS)].to_numpy(),
                               model.participation, rtol=5.1e-5, atol=1e-300)


def test_node_numbers_look_like_a_mechanical_mesh(model):
    nums = model.node_numbers
    assert len(np.unique(nums)) == len(nums)
    assert nums.min() > 1
    srt = np.sort(nums)
    assert np.any(np.diff(srt) > 1)  # gaps
    assert not np.all(np.diff(nums) > 0)  # not in geometric order


def test_mechanical_number_format():
    out = st.format_mechanical([2.8549e-2, 3.44e-2, -12.0, 0.0, -0.0, 1.0, 9.99996, 1.23456e5,
                                -1.00004e-5])
    assert out == ["2.8549e-002", "3.44e-002", "-1.2e+001", "0.e+000", "0.e+000", "1.e+000",
                   "1.e+001", "1.2346e+005", "-1.e-005"]


def test_manifest_fragment_is_plain_and_complete(model):
    import yaml

    frag = st.manifest_fragment(model)
    assert set(frag) == {"structure", "monitors"}
    text = yaml.safe_dump(frag)
    assert yaml.safe_load(text) == frag
    s = frag["structure"]
    assert set(s) == {"to_body", "frequencies_file", "participation_file", "units",
                      "mass_model", "modes"}
    mm = s["mass_model"]
    total = sum(c["mass_kg"] for c in mm["concentrated_masses"])
    total += model.budget.envelope_kg + model.budget.gas_kg + model.budget.internal_structure_kg
    np.testing.assert_allclose(total, 2682.0, rtol=1e-12)
    assert [m["column"] for m in frag["monitors"]] == ["disp-nose", "disp-tail", "disp-maxdiam"]
    for m in s["modes"]:
        assert m["kind"] in {"bending", "torsion", "axial", "breathing", "other"}
        assert m["direction"] in {"x", "y", "z", "none"}
        assert set(m["files"]) == {"x", "y", "z"}


def test_paper_mesh_size_builds(tmp_path: Path):
    model = st.build_model(n_nodes=31664)
    assert abs(model.mesh.n_nodes - 31664) < 0.02 * 31664
    gm = st.nodal_generalised_mass(model)
    np.testing.assert_allclose(np.diag(gm), 1.0, atol=0.005)
