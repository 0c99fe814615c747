"""Small dense linear algebra for the compiled loop.

``jacobi_into`` / ``pinv_solve_into``: the Moore-Penrose pseudo-inverse by one-sided
Jacobi SVD (Hestenes), warm-started from the previous sample's right singular
vectors. The deformed allocation matrix changes little between samples, so one or
two sweeps converge; the result equals ``numpy.linalg.pinv`` to rounding, with
MATLAB's rank tolerance max(m, n) eps sigma_max (the paper's pinv).
``minnorm_into``: the same B^+ f by a pivoted QR when B's nonzero rows have full
row rank (a fifth of the SVD's work). LAPACK's SVD (``np.linalg.pinv`` inside
compiled code) costs 11 us per call against 0.9 us for this pair on the same
trajectory and allocates, which the loop's reference-count-free kernels cannot
(docs/benchmarks.md, "Pseudo-inverse").

Safe on any input (issue 14), so that the compiled loop never raises:

- scale-invariant: B is scaled by the power of two that brings its largest entry
  into [0.5, 1) before anything is squared (exact: every result is the unscaled
  one times a power of two), so entries from 1e-160 to 1e160 neither overflow
  nor underflow;
- a column of the Jacobi iterate whose norm falls to the rank tolerance relative
  to the largest is null: it is rotated no more (it would only shrink, by about
  1e-16 a sweep, until its squared norm underflowed while its inner products did
  not: the division by zero of issue 14), and its singular value is dropped as
  numpy's pinv drops it;
- every division has a denominator checked non-zero and every square root a
  non-negative argument; non-finite input is reported, not propagated
  (``jacobi_into`` returns a negative status), and the QR declines anything it
  cannot do exactly, leaving it to the SVD.

The ``*_into`` forms write into the caller's arrays and are called from the
compiled loop (pipeline.sim.work).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .jit import JIT, helper, kernel

EPS = 2.220446049250313e-16
"""Machine epsilon of float64."""

SVD_NONFINITE = -1
"""Status of :func:`jacobi_into`: the matrix holds a NaN or an infinity."""
SVD_NOT_CONVERGED = -2
"""Status of :func:`jacobi_into`: still rotating after ``max_sweeps`` sweeps."""


@kernel
def matvec_into(A, x, out):
    """out = A @ x by loops, in place."""
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc


@numba.njit(**JIT)
def matvec(A, x):
    """A @ x by loops: for the small matrices of the loop, faster than a BLAS call."""
    out = np.zeros(A.shape[0])
    matvec_into(A, x, out)
    return out


@helper
def _row_nonzero(B, k):
    """Whether row k of B has a nonzero entry."""
    for i in range(B.shape[1]):
        if B[k, i] != 0.0:
            return True
    return False


@helper
def pow2_scale(B):
    """(scale, ok): the power of two that brings max |B_ij| into [0.5, 1) (1 for a zero
    matrix; clamped to 2^+-1000), and whether every entry of B is finite."""
    s = 0.0
    for k in range(B.shape[0]):
        for i in range(B.shape[1]):
            a = abs(B[k, i])
            if not a <= 1.7976931348623157e308:  # NaN or inf
                return 1.0, False
            s = max(s, a)
    if s == 0.0:
        return 1.0, True
    e = math.frexp(s)[1]
    return math.ldexp(1.0, min(1000, max(-1000, -e))), True


@kernel
def jacobi_into(B, V, G, sig, act, max_sweeps):
    """One-sided Jacobi SVD of B^T (Hestenes), in place.

    Parameters
    ----------
    B : (m, n) float
    V : (m, m) float
        The start for the rotations on entry (identity, or the previous call's
        vectors), the right singular vectors of B^T on exit.
    G : (n, m) float
        On exit (s B)^T V = U S, s the returned scale.
    sig : (m,) float
        Singular values of s B (column norms of G) on exit.
    act : (m,) float
        Scratch.
    max_sweeps : int

    Returns
    -------
    (status, tol, scale): status the sweeps used, or SVD_NONFINITE, or
    SVD_NOT_CONVERGED (the factors then hold the last iterate); tol = max(m, n)
    eps sigma_max of s B (MATLAB's pinv tolerance); scale s, a power of two
    (module docstring). B^+ = s U S^+ V^T over sig > tol (:func:`pinv_solve_into`).

    Rows of B that are exactly zero (Fy, and modes the thrust cannot reach) and
    null columns of G (module docstring) are skipped. Sweeps stop when none
    rotates, or when the largest cosine rotated away was below 1e-8 (quadratic
    convergence: the next sweep would rotate nothing).
    """
    m, n = B.shape
    scale, finite = pow2_scale(B)
    if not finite:
        for j in range(m):
            sig[j] = 0.0
        return SVD_NONFINITE, 0.0, 1.0
    for k in range(m):
        act[k] = 1.0 if _row_nonzero(B, k) else 0.0
    # G = (s B)^T V0 (n x m): orthogonalise its columns. Accumulated over k outermost
    # (the same order of additions per element as a dot product over k)
    for i in range(n):
        for j in range(m):
            G[i, j] = 0.0
    for k in range(m):
        if act[k] == 0.0:
            continue
        for i in range(n):
            bki = B[k, i] * scale
            for j in range(m):
                G[i, j] += bki * V[k, j]
    status = SVD_NOT_CONVERGED
    null2 = 0.0  # squared norm at or below which a column is null
    for sweep in range(max_sweeps):
        cmax = 0.0
        for j in range(m):
            acc = 0.0
            for i in range(n):
                acc += G[i, j] * G[i, j]
            sig[j] = acc
            cmax = max(cmax, acc)
        tn = max(m, n) * EPS
        null2 = tn * tn * cmax
        for j in range(m):
            act[j] = 1.0 if sig[j] > null2 else 0.0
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
                if alpha <= null2 or beta <= null2:  # became null within this sweep
                    if alpha <= null2:
                        act[p] = 0.0
                    if beta <= null2:
                        act[q] = 0.0
                    if act[p] == 0.0:
                        break
                    continue
                ab = math.sqrt(alpha) * math.sqrt(beta)
                if abs(gamma) <= 1e-15 * ab:  # gamma == 0 included
                    continue
                worst = max(worst, abs(gamma) / ab)
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                # t = sign(zeta) / (|zeta| + sqrt(1 + zeta^2)); for |zeta| > 1e150 the
                # square would overflow: t = 1 / (2 zeta) to double precision there
                az = abs(zeta)
                if az > 1e150:
                    t = 0.5 / zeta
                else:
                    t = math.copysign(1.0, zeta) / (az + math.sqrt(1.0 + az * az))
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
            status = sweep + 1
            break
    smax = 0.0
    for j in range(m):
        acc = 0.0
        for i in range(n):
            acc += G[i, j] * G[i, j]
        sig[j] = math.sqrt(acc)
        smax = max(smax, sig[j])
    return status, max(m, n) * EPS * smax, scale


@kernel
def pinv_solve_into(G, sig, V, tol, scale, f, out, y):
    """out = B^+ f from :func:`jacobi_into`'s factors of s B: (s B)^+ = U S^+ V^T,
    U S = G, so out = s sum_j G_j (V_j . f) / s_j^2 over s_j > tol; y (m,): scratch.
    A zero matrix (tol 0) gives out = 0."""
    n, m = G.shape
    for j in range(m):
        acc = 0.0
        if sig[j] > tol:  # sig_j > 0 here: the division is safe
            for k in range(m):
                acc += V[k, j] * f[k]
            acc = acc / (sig[j] * sig[j])
        y[j] = acc
    for i in range(n):
        acc = 0.0
        for j in range(m):
            if sig[j] > tol:
                acc += G[i, j] * y[j]
        out[i] = scale * acc


@numba.njit(**JIT)
def pinv_jacobi(B, V0, max_sweeps=30):
    """Pseudo-inverse of B (m, n) and the right singular vectors of B^T (m, m).

    Parameters
    ----------
    B : (m, n) float
    V0 : (m, m) float
        Start for the rotations (identity, or the previous call's result).

    Returns
    -------
    Binv (n, m), V (m, m), status (sweeps used, or SVD_NONFINITE: Binv is then NaN,
    or SVD_NOT_CONVERGED).
    """
    m, n = B.shape
    V = V0.copy()
    G = np.zeros((n, m))
    sig = np.zeros(m)
    act = np.zeros(m)
    status, tol, scale = jacobi_into(B, V, G, sig, act, max_sweeps)
    Binv = np.zeros((n, m))
    if status == SVD_NONFINITE:
        Binv[:] = np.nan
        return Binv, V, status
    # (s B)^T = G V^T = U S V^T  ->  B^+ = s (V S^+ U^T)^T = s U S^+ V^T
    for j in range(m):
        if sig[j] > tol:
            inv2 = scale / (sig[j] * sig[j])  # s U_j / s_j = s G_j / s_j^2
            for i in range(n):
                gi = G[i, j] * inv2
                for k in range(m):
                    Binv[i, k] += gi * V[k, j]
    return Binv, V, status


@kernel
def minnorm_into(B, f, out, A, perm, beta, y, act):
    """out = B^+ f by a column-pivoted Householder QR of the nonzero rows of B, when
    they have full row rank; returns False (out untouched) when that is not clear, or
    B is not finite, and the caller falls back to the SVD (:func:`jacobi_into`).

    The minimum-norm solution of B x = f in the least-squares sense is B^+ f: the
    exactly-zero rows of B (Fy, and modes the thrust cannot reach) are orthogonal to
    B's range and drop out, and on the remaining p rows, of full row rank, B_p^T P =
    Q R gives x = Q1 R^-T P^T f_p. The rank is accepted when the last pivot |R_pp|
    exceeds 1e6 times MATLAB's pinv tolerance (max(m, n) eps sigma_max, sigma_max
    bounded by sqrt(p) |R_11|): far from the tolerance, the SVD would keep every
    singular value too, so both give B^+ f to rounding (tested against numpy's pinv).
    The factorisation runs on s B, s the power of two of :func:`pow2_scale`, and
    out = s (s B)^+ f.

    The columns of B_p^T (B's nonzero rows) are stored one after the other in the flat
    A, column j at A[j n : (j + 1) n], so every inner loop runs over contiguous memory.

    B (m, n); f (m,); out (n,); scratch: A (m n,), perm, beta, y, act (m,).
    """
    m, n = B.shape
    scale, finite = pow2_scale(B)
    if not finite:
        return False
    p = 0
    for k in range(m):  # column p of A = s B_p^T: the nonzero rows of B
        if _row_nonzero(B, k):
            o = p * n
            for i in range(n):
                A[o + i] = B[k, i] * scale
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
        if k == 0:
            r11 = nrm
        # the largest remaining column at the rank tolerance relative to the first: B is
        # rank deficient (the final test would decline), and a reflector of a column this
        # small could overflow (2 / |v|^2); zero and NaN land here too
        if not nrm > max(m, n) * EPS * r11:
            return False
        alpha = -nrm if A[ok + k] >= 0.0 else nrm
        v0 = A[ok + k] - alpha  # |v0| >= nrm > 0: alpha has the opposite sign
        A[ok + k] = v0  # v = (v0, the rest of column k) kept in place
        vv = v0 * v0
        for i in range(k + 1, n):
            vv += A[ok + i] * A[ok + i]
        if not vv > 0.0:
            return False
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
        y[k] = alpha  # R[k, k], non-zero
        # R[k, j] (j > k) sits in A[j n + k]; the reflector's head in A[k n + k]
    tol = max(m, n) * EPS * math.sqrt(p) * r11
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
    for i in range(n):
        out[i] *= scale
    return True
