"""Coupled free-free frequencies of the reduced vehicle against a free-free eigen-analysis
of the same FE model (issue 17 §8, the mass-model part).

The exported modes are clamped at the gondola supports. The reduced model of the plant,
M_sys = [[M_RB, M_re], [M_re^T, M_ee]] with stiffness diag(0, K) (the fe mass source, in
vacuo), frees them: the rigid-elastic coupling raises the clamped frequencies towards the
free-free ones. The truth is the generator's beam FE model without the supports, the span
the supports clamp moving as one rigid body (the gondola's rigid frame, the modal
analysis's assumption), six rigid modes removed (``ReferenceStructure.free_free``).

The chain of checks, each with its tolerance and why:

1. With every clamped mode the reduction is exact (a Craig-Bampton reduction whose
   interface, the gondola span, is rigid): the FE's own reduced model equals the
   rigid-span free-free analysis to 1e-6 (rounding of two eigen-solutions).
2. With the exported modes only it is a Rayleigh-Ritz approximation: never below the
   free-free frequency of the same family and order (to 1e-9).
3. The pipeline builds the same reduced model from the shipped exports (5-digit nodal
   shapes, the lumped nodal mass model): within 1 % of the FE's reduced model with the
   same modes, first mode of each family. Why 1 %: the nodal model reproduces the FE
   generalised masses within 0.41 % (reference) and 1.6 % (skyship_b, torsion), and a
   frequency moves by at most about half the relative mass error (measured: 0.01 % and
   0.12 %).
4. So the pipeline's first bending frequencies (8 full-shape coordinates) are within
   1.5 % of the free-free truth: the 1 % of (3) and the truncation of (2), which the FE
   gives as 0.2 % (reference) and 0.9 % (skyship_b) (measured: 0.19 % / 0.15 % and
   0.81 % / 0.57 %).
5. The paper's basis (two coordinates per plane, split shapes) raises the clamped first
   bending frequencies (free-free is 2.3 x clamped on the reference, 1.5 x on skyship_b)
   to within 10 % above the free-free ones: two cantilever modes per plane are a coarse
   Ritz basis (the FE's own quotient with the full shapes of the same modes is 8.5 %
   high on the reference; measured with the split shapes: 5.3 % / 5.9 % and 6.2 % /
   3.0 %).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from airship_datasets import second
from airship_datasets.structure import build_model
from pipeline.fit.modal import build_modal_basis
from pipeline.fit.modal.mass_sources import coupled_modes
from pipeline.options import ModalBasisOptions
from pipeline.vehicle import load_vehicle

FAMILIES = [("bending", "y"), ("bending", "z"), ("torsion", "x"), ("axial", "x")]


@pytest.fixture(scope="module", params=["reference", "skyship_b"])
def case(request, reference_processed, skyship_b_processed):
    """(FE model of the generator, the pipeline's ingest folder, its paper basis)."""
    if request.param == "reference":
        model, root = build_model(), reference_processed
    else:
        model = build_model(n_nodes=second.N_NODES, seed=second.SEED,
                            params=second.structure_params(), hull=second.HULL)
        root = skyship_b_processed
    import xarray as xr

    with xr.open_dataset(root / "fit" / "modal_basis.nc") as b:
        paper = b.load()
    return request.param, model, root / "ingest", paper


def _family(hz, fam, key) -> np.ndarray:
    return np.asarray(hz)[[tuple(f) == key for f in fam]]


def test_craig_bampton_with_every_clamped_mode_is_the_free_free_analysis(case):
    """The clamped modes solved here from the FE matrices; the coupling is
    Phi^T M r over every DOF: MAPDL's participation factors use the constrained mass only,
    which leaves out the consistent-mass terms of the two elements at the clamp edges
    (2e-5 of the frequencies here)."""
    import scipy.linalg as sla

    from airship_datasets.structure import rigid_body_field

    _, model, _, _ = case
    ff = model.free_free()
    K, M, free = model.k_beam, model.m_beam, model.free_dofs
    w2, phi = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)])
    r = rigid_body_field(model.x_beam)
    n = w2.size
    hz, _ = coupled_modes(r.T @ M @ r, (phi.T @ (M[free] @ r)).T, np.eye(n), np.diag(w2),
                          [("bending", "y")] * n)
    np.testing.assert_allclose(hz[:12], ff.freqs_hz[:12], rtol=1e-6)
    # with MAPDL's participation factors (the constrained mass): 1e-4
    hz_p, _ = coupled_modes(r.T @ M @ r, model.all_beam_participation.T, np.eye(n),
                            np.diag(model.all_beam_omega2), [("bending", "y")] * n)
    np.testing.assert_allclose(hz_p[:12], ff.freqs_hz[:12], rtol=1e-4)
    # the rigid gondola frame stiffens the vehicle: the bare elastic span is lower
    bare = model.free_free(rigid_gondola=False)
    for key in FAMILIES:
        assert (bare.family(*key)[:2] < ff.family(*key)[:2]).all(), key


def test_pipeline_coupled_frequencies_against_the_free_free_fe(case):
    name, model, ingest, paper = case
    ff = model.free_free()
    shapes = pd.read_parquet(ingest / "mode_shapes.parquet")
    modes = pd.read_parquet(ingest / "modes.parquet")
    sel = tuple(int(m) for m in modes["mode"][:8])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        basis = build_modal_basis(shapes, modes, load_vehicle(ingest),
                                  ModalBasisOptions(selection="modes", modes=sel))
    pipe_hz = basis["coupled_frequency_hz"].values
    pipe_fam = [tuple(f.split()) for f in basis["coupled_family"].values]
    # the FE's own reduced model with the same clamped modes (Rayleigh-Ritz)
    idx = [m - 1 for m in sel]
    exact_hz, exact_fam = coupled_modes(
        model.rigid_body_mass_matrix(), model.participation[idx].T, np.eye(len(idx)),
        np.diag(model.omega[idx] ** 2), [(model.modes[i].kind, model.modes[i].direction)
                                         for i in idx])
    checked = 0
    for key in FAMILIES:
        truth, exact, pipe = (ff.family(*key), _family(exact_hz, exact_fam, key),
                              _family(pipe_hz, pipe_fam, key))
        assert len(exact) == len(pipe), (key, exact, pipe)
        if not len(exact):
            continue
        k = len(exact)
        assert (exact >= truth[:k] * (1 - 1e-9)).all(), (key, exact, truth[:k])  # 2.
        assert abs(pipe[0] / exact[0] - 1) < 0.01, (key, pipe[0], exact[0])  # 3.
        checked += 1
    assert checked >= 3
    for key in FAMILIES[:2]:  # 4.
        first = _family(pipe_hz, pipe_fam, key)[0]
        assert abs(first / ff.family(*key)[0] - 1) < 0.015, (name, key, first)
    # 5. the paper's basis: the coupling raises the clamped modes towards the free-free
    hz = paper["coupled_frequency_hz"].values
    fam = [tuple(f.split()) for f in paper["coupled_family"].values]
    clamped = paper["frequency_hz"]
    for key, d in zip(FAMILIES[:2], "yz"):
        first = _family(hz, fam, key)[0]
        c1 = float(clamped.sel(mode=f"q1{d}"))
        truth = ff.family(*key)[0]
        assert truth > 1.4 * c1, (key, truth, c1)  # freeing the clamp matters here
        assert truth * (1 - 0.01) < first < truth * 1.10, (name, key, first, truth)


def test_without_the_coupling_the_clamped_frequencies_remain(case):
    """M_re = 0: the reduced model's flexible frequencies are the clamped ones, so the rise
    above is the rigid-elastic coupling's."""
    _, _, _, paper = case
    mee = paper["M_ee_fe"].values
    hz, _ = coupled_modes(paper["M_RB_fe"].values, np.zeros((6, mee.shape[0])), mee,
                          paper["stiffness_fe"].values, [("bending", "y")] * mee.shape[0])
    np.testing.assert_allclose(np.sort(hz), np.sort(paper["frequency_hz"].values), rtol=1e-9)
