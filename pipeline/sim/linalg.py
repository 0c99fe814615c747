"""Small dense linear algebra for the compiled loop.

``pinv_jacobi``: the Moore-Penrose pseudo-inverse by one-sided Jacobi SVD
(Hestenes), warm-started from the previous sample's right singular vectors.
The deformed allocation matrix changes little between samples, so one or two
sweeps converge; the result equals ``numpy.linalg.pinv`` to rounding, with
MATLAB's rank tolerance max(m, n) eps sigma_max (the paper's pinv). About 4x
faster than LAPACK's SVD for the 10 x 12 allocation matrix, which makes the
300 s SEC case fit in its time budget.

The ``*_into`` forms write into the caller's arrays and are inlined into the
compiled loop (pipeline.sim.work).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .work import inline, kernel


@kernel
def matvec_into(A, x, out):
    """out = A @ x by loops, in place."""
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc


@numba.njit(cache=True)
def matvec(A, x):
    """A @ x by loops: for the small matrices of the loop, faster than a BLAS call."""
    out = np.zeros(A.shape[0])
    matvec_into(A, x, out)
    return out


@inline
def _row_nonzero(B, k):
    """Whether row k of B has a nonzero entry."""
    for i in range(B.shape[1]):
        if B[k, i] != 0.0:
            return True
    return False


@kernel
def jacobi_into(B, V, G, sig, act, max_sweeps):
    """One-sided Jacobi SVD of B^T (Hestenes), in place.

    B (m, n); V (m, m): the start for the rotations on entry (identity, or the
    previous call's vectors), the right singular vectors of B^T on exit; G (n, m):
    B^T V = U S on exit; sig (m,): singular values (column norms of G); act (m,):
    scratch. Rows of B that are exactly zero (Fy, and modes the thrust cannot reach)
    and columns of G that are exactly zero are skipped: their products and rotations
    are exact no-ops, so the result is the same as without the skips, bit for bit.
    Sweeps stop when none rotates, or when the largest cosine rotated away was
    below 1e-8 (quadratic convergence: the next sweep would rotate nothing).

    Returns (sweeps, tol), tol = max(m, n) eps sigma_max (MATLAB's pinv tolerance).
    """
    m, n = B.shape
    for k in range(m):
        act[k] = 1.0 if _row_nonzero(B, k) else 0.0
    # G = B^T V0 (n x m): orthogonalise its columns. Accumulated over k outermost (the
    # same order of additions per element as a dot product over k), so the inner loop
    # runs along rows of V and G
    for i in range(n):
        for j in range(m):
            G[i, j] = 0.0
    for k in range(m):
        if act[k] == 0.0:
            continue
        for i in range(n):
            bki = B[k, i]
            for j in range(m):
                G[i, j] += bki * V[k, j]
    sweeps = 0
    for sweep in range(max_sweeps):
        sweeps = sweep + 1
        for j in range(m):  # exactly zero columns of G: every rotation with them is skipped
            nz = 0.0
            for i in range(n):
                if G[i, j] != 0.0:
                    nz = 1.0
                    break
            act[j] = nz
        rotated = False
        worst = 0.0  # largest |cos| between two columns met in this sweep
        for p in range(m - 1):
            if act[p] == 0.0:
                continue
            for q in range(p + 1, m):
                if act[q] == 0.0:
                    continue
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(n):
                    alpha += G[i, p] * G[i, p]
                    beta += G[i, q] * G[i, q]
                    gamma += G[i, p] * G[i, q]
                if gamma == 0.0:
                    continue
                ab = math.sqrt(alpha * beta)
                if abs(gamma) <= 1e-15 * ab:
                    continue
                worst = max(worst, abs(gamma) / ab)
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(n):
                    gp, gq = G[i, p], G[i, q]
                    G[i, p] = c * gp - s * gq
                    G[i, q] = s * gp + c * gq
                for i in range(m):
                    vp, vq = V[i, p], V[i, q]
                    V[i, p] = c * vp - s * vq
                    V[i, q] = s * vp + c * vq
        if not rotated or worst < 1e-8:
            # converged; or every rotation of this sweep was below 1e-8: Jacobi converges
            # quadratically, so the next sweep would meet cosines of order 1e-16, under
            # the 1e-15 threshold, and rotate nothing (the warm-started case: one sweep)
            break
    smax = 0.0
    for j in range(m):
        acc = 0.0
        for i in range(n):
            acc += G[i, j] * G[i, j]
        sig[j] = math.sqrt(acc)
        smax = max(smax, sig[j])
    return sweeps, max(m, n) * 2.220446049250313e-16 * smax


@kernel
def pinv_solve_into(G, sig, V, tol, f, out, y):
    """out = B^+ f from :func:`jacobi_into`'s factors: B^+ = U S^+ V^T, U S = G, so
    out = sum_j G_j (V_j . f) / s_j^2 over s_j > tol; y (m,): scratch."""
    n, m = G.shape
    for j in range(m):
        acc = 0.0
        if sig[j] > tol:
            for k in range(m):
                acc += V[k, j] * f[k]
            acc = acc / (sig[j] * sig[j])
        y[j] = acc
    for i in range(n):
        acc = 0.0
        for j in range(m):
            if sig[j] > tol:
                acc += G[i, j] * y[j]
        out[i] = acc


@numba.njit(cache=True)
def pinv_jacobi(B, V0, max_sweeps=30):
    """Pseudo-inverse of B (m, n) and the right singular vectors of B^T (m, m).

    Parameters
    ----------
    B : (m, n) float
    V0 : (m, m) float
        Start for the rotations (identity, or the previous call's result).

    Returns
    -------
    Binv (n, m), V (m, m), sweeps used.
    """
    m, n = B.shape
    V = V0.copy()
    G = np.zeros((n, m))
    sig = np.zeros(m)
    act = np.zeros(m)
    sweeps, tol = jacobi_into(B, V, G, sig, act, max_sweeps)
    # B^T = G V^T = U S V^T  ->  pinv(B) = pinv(B^T)^T = (V S^+ U^T)^T = U S^+ V^T
    Binv = np.zeros((n, m))
    for j in range(m):
        if sig[j] > tol:
            inv2 = 1.0 / (sig[j] * sig[j])  # U_j / s_j = G_j / s_j^2
            for i in range(n):
                gi = G[i, j] * inv2
                for k in range(m):
                    Binv[i, k] += gi * V[k, j]
    return Binv, V, sweeps


@kernel
def minnorm_into(B, f, out, A, perm, beta, y, act):
    """out = B^+ f by a column-pivoted Householder QR of the nonzero rows of B, when
    they have full row rank; returns False (out untouched) when that is not clear, and
    the caller falls back to the SVD (:func:`jacobi_into`).

    The minimum-norm solution of B x = f in the least-squares sense is B^+ f: the
    exactly-zero rows of B (Fy, and modes the thrust cannot reach) are orthogonal to
    B's range and drop out, and on the remaining p rows, of full row rank, B_p^T P =
    Q R gives x = Q1 R^-T P^T f_p. The rank is accepted when the last pivot |R_pp|
    exceeds 1e6 times MATLAB's pinv tolerance (max(m, n) eps sigma_max, sigma_max
    bounded by sqrt(p) |R_11|): far from the tolerance, the SVD would keep every
    singular value too, so both give B^+ f to rounding (tested against numpy's pinv).
    About a fifth of the Jacobi SVD's work for the 10 x 12 allocation matrix.

    The columns of B_p^T (B's nonzero rows) are stored one after the other in the flat
    A, column j at A[j n : (j + 1) n], so every inner loop runs over contiguous memory
    (the same operations in the same order as the 2-D (n, m) layout; measured no faster).

    B (m, n); f (m,); out (n,); scratch: A (m n,), perm, beta, y, act (m,).
    """
    m, n = B.shape
    p = 0
    for k in range(m):  # column p of A = B_p^T: the nonzero rows of B
        if _row_nonzero(B, k):
            o = p * n
            for i in range(n):
                A[o + i] = B[k, i]
            perm[p] = k
            p += 1
    if p == 0:
        for i in range(n):
            out[i] = 0.0
        return True
    if p > n:
        return False
    for j in range(p):  # remaining squared column norms
        o = j * n
        acc = 0.0
        for i in range(n):
            acc += A[o + i] * A[o + i]
        act[j] = acc
    r11 = 0.0
    for k in range(p):
        jm = k  # pivot: the largest remaining column
        for j in range(k + 1, p):
            if act[j] > act[jm]:
                jm = j
        ok = k * n
        if jm != k:
            om = jm * n
            for i in range(n):
                A[ok + i], A[om + i] = A[om + i], A[ok + i]
            act[k], act[jm] = act[jm], act[k]
            perm[k], perm[jm] = perm[jm], perm[k]
        # Householder reflector of column k below row k: (I - beta v v^T) a = (alpha, 0, ...)
        nrm = 0.0
        for i in range(k, n):
            nrm += A[ok + i] * A[ok + i]
        nrm = math.sqrt(nrm)
        if nrm == 0.0:
            return False
        alpha = -nrm if A[ok + k] >= 0.0 else nrm
        v0 = A[ok + k] - alpha
        A[ok + k] = v0  # v = (v0, the rest of column k) kept in place
        vv = v0 * v0
        for i in range(k + 1, n):
            vv += A[ok + i] * A[ok + i]
        bk = 2.0 / vv
        beta[k] = bk
        for j in range(k + 1, p):
            oj = j * n
            d = 0.0
            for i in range(k, n):
                d += A[ok + i] * A[oj + i]
            d *= bk
            for i in range(k, n):
                A[oj + i] -= d * A[ok + i]
            act[j] -= A[oj + k] * A[oj + k]
        y[k] = alpha  # R[k, k]
        if k == 0:
            r11 = abs(alpha)
        # R[k, j] (j > k) sits in A[j n + k]; the reflector's head in A[k n + k]
    tol = max(m, n) * 2.220446049250313e-16 * math.sqrt(p) * r11
    if abs(y[p - 1]) <= 1e6 * tol:
        return False
    # R^T z = P^T f (forward substitution); z in act, the diagonal of R in y
    for k in range(p):
        ok = k * n
        acc = f[int(perm[k])]
        for i in range(k):
            acc -= A[ok + i] * act[i]
        act[k] = acc / y[k]
    # x = Q [z; 0]: the reflectors applied in reverse order
    for i in range(n):
        out[i] = act[i] if i < p else 0.0
    for k in range(p - 1, -1, -1):
        ok = k * n
        d = 0.0
        for i in range(k, n):
            d += A[ok + i] * out[i]
        d *= beta[k]
        for i in range(k, n):
            out[i] -= d * A[ok + i]
    return True
