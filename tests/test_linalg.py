"""The compiled pseudo-inverse against numpy's, on any input (issue 14).

The loop's solve (pipeline.sim.linalg: a pivoted QR when B's nonzero rows have full
row rank, else the warm-started one-sided Jacobi SVD) must equal
``numpy.linalg.pinv`` within the perturbation bound of the problem, and must never
raise or return garbage, whatever the matrix: exactly rank deficient, zero rows and
columns, entries from 1e-160 to 1e160, NaN. The property tests draw such matrices
with hypothesis (derandomized, so CI sees the examples a developer saw; set
LINALG_EXAMPLES=5000 for a fresh random search); the trajectory test replays the
30,001 deformed allocation matrices of the case that raised ``ZeroDivisionError``
on another CPU.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.core.linalg import (
    EPS,
    SVD_NONFINITE,
    jacobi_into,
    minnorm_into,
    pinv_jacobi,
    pinv_solve_into,
)

SETTINGS = settings(max_examples=int(os.environ.get("LINALG_EXAMPLES", 150)), deadline=None,
                    derandomize=not os.environ.get("LINALG_EXAMPLES"),
                    suppress_health_check=[HealthCheck.too_slow])


def _kappa_bound(B: np.ndarray, f: np.ndarray, x: np.ndarray, c: float = 10.0) -> float:
    """c eps times Wedin's bound for the relative error of the minimum-norm least-squares
    solution x = B^+ f under a relative perturbation of B: kappa (2 + (kappa + 1) |r| /
    (|B| |x|)), kappa over the singular values numpy's pinv keeps."""
    s = np.linalg.svd(B, compute_uv=False)
    if s[0] == 0:
        return 0.0
    kept = s[s > max(B.shape) * EPS * s[0]]
    kap = kept[0] / kept[-1]
    r = np.linalg.norm(f - B @ x)
    nx = np.linalg.norm(x)
    return c * EPS * kap * (2 + (kap + 1) * (r / (s[0] * nx) if nx > 0 else 0.0))


def _solve(B, f, V=None):
    """B^+ f by the loop's two solvers: (qr result or None, jacobi result, status)."""
    m, n = B.shape
    V = np.eye(m) if V is None else V
    out = np.full(n, np.nan)
    used = minnorm_into(B, f, out, np.zeros(m * n), *[np.zeros(m) for _ in range(4)])
    G, sig, act, y = np.zeros((n, m)), np.zeros(m), np.zeros(m), np.zeros(n)
    status, tol, scale = jacobi_into(B, V, G, sig, act, 30)
    pinv_solve_into(G, sig, V, tol, scale, f, y, act)
    return (out if used else None), y, status


def _check_against_numpy(B, f):
    ref = np.linalg.pinv(B) @ f
    qr, jac, status = _solve(B, f)
    assert status >= 1
    nr = np.linalg.norm(ref)
    bound = _kappa_bound(B, f, ref)
    for got in (qr, jac):
        if got is None:
            continue
        assert np.all(np.isfinite(got))
        err = np.linalg.norm(got - ref)
        assert err <= bound * nr + 1e-300, (err / max(nr, 1e-300), bound)
    X, _, s2 = pinv_jacobi(B, np.eye(B.shape[0]))
    np.testing.assert_allclose(X @ f, jac, rtol=1e-12, atol=1e-12 * np.abs(jac).max())
    assert s2 == status


@st.composite
def rank_deficient(draw):
    """(B, f): an m x n matrix of exact rank r < min(m, n) (a product of two random
    factors, singular values in [1e-3, 1]), some rows and columns zeroed."""
    m = draw(st.integers(2, 10))
    n = draw(st.integers(2, 12))
    r = draw(st.integers(0, min(m, n) - 1))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    U = np.linalg.qr(rng.normal(size=(m, m)))[0][:, :r]
    W = np.linalg.qr(rng.normal(size=(n, n)))[0][:, :r]
    B = U @ np.diag(10.0 ** rng.uniform(-3, 0, r)) @ W.T
    B[rng.random(m) < 0.2] = 0.0
    B[:, rng.random(n) < 0.2] = 0.0
    f = rng.normal(size=m) * 10.0 ** rng.uniform(-3, 3, m)
    return B, f


@SETTINGS
@given(rank_deficient())
def test_exactly_rank_deficient_matrices_match_numpy(Bf):
    B, f = Bf
    _check_against_numpy(B, f)


@SETTINGS
@given(st.integers(2, 10), st.integers(2, 12), st.integers(0, 2**32 - 1),
       st.sampled_from([1e-160, 1e-80, 1e-20, 1.0, 1e20, 1e80, 1e160]))
def test_uniform_scale_from_1e_minus160_to_1e160_matches_numpy(m, n, seed, scale):
    """The whole matrix (and the demand) scaled: the answer scales exactly, whatever
    the magnitude (numpy's pinv itself overflows at 1e160, so the check is against
    numpy at scale 1, scaled)."""
    rng = np.random.default_rng(seed)
    r = int(rng.integers(1, min(m, n) + 1))
    B1 = rng.normal(size=(m, r)) @ rng.normal(size=(r, n))
    f = rng.normal(size=m)
    ref = np.linalg.pinv(B1) @ f  # the answer at scale 1; at `scale` it is ref / scale
    qr, jac, status = _solve(B1 * scale, f)
    assert status >= 1
    bound = _kappa_bound(B1, f, ref)
    for got in (qr, jac):
        if got is not None:
            assert np.all(np.isfinite(got))
            # compared at scale 1 (got * scale is exact: scale is a power of ten, the
            # error of that product is one rounding), so no norm over- or underflows
            assert np.linalg.norm(got * scale - ref) <= bound * np.linalg.norm(ref) * 1.0001


@SETTINGS
@given(st.integers(2, 10), st.integers(2, 12), st.integers(0, 2**32 - 1))
def test_columns_scaled_from_1e_minus160_to_1e160_match_numpy(m, n, seed):
    """Columns scaled by powers of ten from 1e-160 to 1e160, 20 decades apart (so no
    singular value sits at the rank tolerance, where two correct pseudo-inverses may
    differ): the columns far below the largest are null to both solvers."""
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, n)) * 10.0 ** (20.0 * rng.integers(-8, 9, n))[None, :]
    f = rng.normal(size=m) * 10.0 ** float(rng.integers(-100, 101))
    ref = np.linalg.pinv(B) @ f
    qr, jac, status = _solve(B, f)
    assert status >= 1
    big = np.abs(ref).max()  # max norms: a 2-norm of numbers near 1e-200 underflows
    for got in (qr, jac):
        if got is not None:
            assert np.all(np.isfinite(got))
            assert np.abs(got - ref).max() <= 1e-10 * big


def test_zero_matrix_zero_rows_and_columns():
    for B in (np.zeros((10, 12)), np.zeros((1, 1))):
        qr, jac, status = _solve(B, np.ones(B.shape[0]))
        assert status >= 0
        assert np.array_equal(jac, np.zeros(B.shape[1]))
        assert qr is None or np.array_equal(qr, np.zeros(B.shape[1]))
    B = np.zeros((6, 12))
    B[2, 3] = 5.0  # one entry: B^+ = the transpose over 25
    qr, jac, _ = _solve(B, np.arange(6.0))
    np.testing.assert_allclose(jac, np.linalg.pinv(B) @ np.arange(6.0), rtol=1e-15)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_matrix_is_reported_not_propagated(bad):
    B = np.random.default_rng(0).normal(size=(10, 12))
    B[3, 4] = bad
    qr, _, status = _solve(B, np.ones(10))
    assert qr is None  # the QR declines
    assert status == SVD_NONFINITE
    X, _, s2 = pinv_jacobi(B, np.eye(10))
    assert s2 == SVD_NONFINITE and np.isnan(X).all()


def test_near_null_column_does_not_underflow_into_a_division_by_zero():
    """The failure of issue 14: two rows of B equal but for the last bits (an exactly
    rank-deficient B in rounding), identity warm start. The near-null column of the
    Jacobi iterate used to shrink by 1e-16 a sweep until its squared norm underflowed
    while its inner products did not. Here the sweeps are forced on (30 of them, the
    start rotated away from the answer each time) and the column is tiny from the
    start: the solve must stay finite and equal numpy's."""
    rng = np.random.default_rng(1)
    a = rng.normal(size=12)
    for tiny in (1e-17, 1e-100, 1e-250, 1e-310):
        B = np.vstack([a, a + tiny * rng.normal(size=12), rng.normal(size=(3, 12))])
        f = rng.normal(size=5)
        V = np.linalg.qr(rng.normal(size=(5, 5)))[0]  # a start far from the answer
        _, jac, status = _solve(B, f, V)
        assert status >= 1 and np.all(np.isfinite(jac))
        ref = np.linalg.pinv(B) @ f
        assert np.linalg.norm(jac - ref) <= _kappa_bound(B, f, ref) * np.linalg.norm(ref)


@pytest.fixture(scope="module")
def failing_trajectory(reference_data):
    """The deformed B and the demands F_c of every sample of 300 s of
    ``sec_no_elastic_gains``, the case that raised ZeroDivisionError on an AMD EPYC."""
    from pipeline.core.geometry import allocation_matrix
    from pipeline.options import CaseOptions
    from pipeline.sim.build import build_plant
    from pipeline.sim.simulate import simulate

    v, table, basis = reference_data
    case = CaseOptions.from_dict({"controller": "sec", "elastic_gains": False})
    ds = simulate(v, table, basis, case, "sec_neg").to_xarray()
    P = build_plant(v, table, basis)[0]
    q = ds["q"].values
    Bs = np.stack([allocation_matrix(P.mounts, qk, 1) for qk in q])
    return Bs, ds["F_c"].values, ds.attrs["status"]


def test_warm_started_sequence_along_the_trajectory_that_failed(failing_trajectory):
    """30,001 warm-started calls, as the loop makes them: every solve within Wedin's
    bound of numpy's pinv, every status a converged one."""
    Bs, F, status = failing_trajectory
    assert len(Bs) == 30001 and status == "ok"
    m, n = Bs.shape[1:]
    V = np.eye(m)
    G, sig, act, y = np.zeros((n, m)), np.zeros(m), np.zeros(m), np.zeros(n)
    worst = 0.0
    for k in range(len(Bs)):
        s, tol, scale = jacobi_into(Bs[k], V, G, sig, act, 30)
        assert s >= 1, k
        pinv_solve_into(G, sig, V, tol, scale, F[k], y, act)
        if k % 10 == 0:  # numpy's SVD on every tenth sample (the bound needs one more)
            ref = np.linalg.pinv(Bs[k]) @ F[k]
            err = np.linalg.norm(y - ref) / np.linalg.norm(ref)
            worst = max(worst, err / _kappa_bound(Bs[k], F[k], ref))
    assert worst <= 1.0


def test_the_undeformed_allocation_matrix_converges_without_a_shrinking_null_column(
        reference_data):
    """The mechanism of issue 14 on the matrix that showed it: the reference's B0 (rank
    6, seven nonzero rows: Fz, M, q1z, q2z act through the three port/starboard pair
    sums) from the identity. Before, its near-null column was rotated on every sweep,
    shrinking 1e-16 a sweep (3e-16, 5e-32, ... 6e-155) through all 30 sweeps until, on
    some CPUs, its squared norm underflowed to zero before its inner products did. Now
    the column is null once it reaches the rank tolerance: a few sweeps, and no
    singular value below it but the null ones, which stay where they were."""
    from pipeline.core.geometry import allocation_matrix
    from pipeline.options import MountShapes, PlantOptions
    from pipeline.sim.build import build_plant

    v, table, basis = reference_data
    # the paper's axis shapes (the controller's model of TTC and SEC): with the plant's
    # outrigger shapes the lateral modes get x rows and B0 has rank 8
    P = build_plant(v, table, basis, PlantOptions(mount_shapes=MountShapes.AXIS))[0]
    B0 = allocation_matrix(P.mounts, np.zeros(basis.sizes["mode"]), 0)
    assert np.linalg.matrix_rank(B0) == 6 and (np.abs(B0).sum(axis=1) > 0).sum() == 7
    G, sig, act = np.zeros((12, 10)), np.zeros(10), np.zeros(10)
    status, tol, _ = jacobi_into(B0, np.eye(10), G, sig, act, 30)
    assert 1 <= status <= 6
    nonzero = np.sort(sig[sig > 0])
    assert nonzero[0] > 1e-20 * nonzero[-1]  # the null column did not shrink away
    assert (sig > tol).sum() == 6
    _check_against_numpy(B0, np.random.default_rng(2).normal(size=10) * 100)
