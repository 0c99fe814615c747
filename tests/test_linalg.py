"""The compiled pseudo-inverse equals numpy's, cold and warm-started."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.linalg import minnorm_into, pinv_jacobi


@pytest.mark.parametrize("shape,rank", [((10, 12), 10), ((10, 12), 6), ((6, 12), 6),
                                        ((7, 12), 3)])
def test_pinv_matches_numpy_and_the_penrose_conditions(shape, rank):
    rng = np.random.default_rng(rank + shape[0])
    B = rng.normal(size=(shape[0], rank)) @ rng.normal(size=(rank, shape[1]))
    B[1] = 0.0  # a zero row, as Fy has in the allocation matrix
    X, V, _ = pinv_jacobi(B, np.eye(shape[0]))
    np.testing.assert_allclose(X, np.linalg.pinv(B), atol=1e-10 * np.abs(X).max())
    np.testing.assert_allclose(B @ X @ B, B, atol=1e-10 * np.abs(B).max())
    np.testing.assert_allclose(X @ B @ X, X, atol=1e-10 * np.abs(X).max())
    np.testing.assert_allclose((B @ X).T, B @ X, atol=1e-10)
    # warm start from the previous vectors after a small change: same answer, few sweeps
    B2 = B + 1e-4 * rng.normal(size=B.shape) * (B != 0)
    X2, _, sweeps = pinv_jacobi(B2, V)
    np.testing.assert_allclose(X2, np.linalg.pinv(B2), atol=1e-9 * np.abs(X2).max())
    assert sweeps <= 6


@pytest.mark.parametrize("shape,rank,zero_rows,qr", [((10, 12), 7, [1, 6, 7], True),
                                                     ((10, 12), 10, [], True),
                                                     ((6, 12), 5, [2], True),
                                                     ((10, 12), 6, [1], False),
                                                     ((7, 12), 3, [], False)])
def test_qr_minimum_norm_solve_is_the_pseudo_inverse_or_declines(shape, rank, zero_rows, qr):
    """The loop's allocation solve: B^+ f by pivoted QR of the nonzero rows when they have
    full row rank (equal to numpy's pinv to rounding); on a rank-deficient B it declines
    (the caller then uses the Jacobi SVD), never returning a wrong answer."""
    rng = np.random.default_rng(7 * rank + shape[0])
    m, n = shape
    B = rng.normal(size=(m, rank)) @ rng.normal(size=(rank, n))
    B[zero_rows] = 0.0
    f = 10.0 ** rng.uniform(-3, 3, size=m) * rng.choice([-1, 1], size=m)
    out = np.full(n, np.nan)
    used = minnorm_into(B, f, out, np.zeros(m * n), *[np.zeros(m) for _ in range(4)])
    assert used is qr
    if qr:
        ref = np.linalg.pinv(B) @ f
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    else:
        assert np.isnan(out).all()  # untouched
