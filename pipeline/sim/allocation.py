"""Thrust allocation: the paper's pseudo-inverse and two saturation-aware methods (MODEL.md §4, §7).

T_xz (12: T1x..T6x, T1z..T6z) from the demand F_c ((6 + nq,): Fx Fy Fz L M N Q...):

- ``pinv`` (the paper's, Eq. 16): T = B^+ F_c, then each propeller clipped to
  f_max keeping its angle.
- ``prioritized``: rigid-body rows first, T_r = B_r^+ F_r; the modal rows
  only in the null space of B_r: T = T_r + N (B_m N)^+ (F_m - B_m T_r),
  N = I - B_r^+ B_r. An achievable rigid wrench is reproduced exactly
  whatever the modal demand.
- ``constrained``: the pseudo-inverse when it respects every limit (then the
  two are identical); otherwise min 1/2 |W (B T - F_c)|^2 + eps/2 |T|^2 with
  each propeller's (T_x, T_z) in its disk of radius f_max (the exact circle,
  not a polygon), by accelerated projected gradient (FISTA with adaptive
  restart, step from the largest eigenvalue of the Hessian) warm-started
  from the previous sample. W normalises B's mixed units (rows scaled to unit
  norm, so a newton, a newton-metre over 1 m and a unit modal force weigh
  alike; configurable).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .linalg import matvec, pinv_jacobi
from .work import JIT, kernel

PINV, PRIORITIZED, CONSTRAINED = 0, 1, 2


@kernel
def within_limits(T, f_max):
    for i in range(6):
        if T[i] * T[i] + T[6 + i] * T[6 + i] > f_max * f_max * (1 + 1e-12):
            return False
    return True


@numba.njit(**JIT)
def project_disks(T, f_max):
    """Each propeller's (T_x, T_z) onto the disk of radius f_max; flags (6,)."""
    act = np.zeros(6)
    for i in range(6):
        f = math.hypot(T[i], T[6 + i])
        if f > f_max:
            T[i] *= f_max / f
            T[6 + i] *= f_max / f
            act[i] = 1.0
    return act


@numba.njit(**JIT)
def _project_in_place(T, f_max):
    """project_disks without the flags (no allocation: the inner loop of FISTA)."""
    for i in range(6):
        f2 = T[i] * T[i] + T[6 + i] * T[6 + i]
        if f2 > f_max * f_max:
            s = f_max / math.sqrt(f2)
            T[i] *= s
            T[6 + i] *= s


@numba.njit(**JIT)
def prioritized(B, F, n_rigid):
    """Rigid rows first, modal rows in their null space.

    Returns T (12,) and the worse status of the two pseudo-inverses (negative: one
    failed, pipeline.sim.linalg.jacobi_into)."""
    Br = B[:n_rigid].copy()
    Bm = B[n_rigid:].copy()
    Br_p, _, s1 = pinv_jacobi(Br, np.eye(n_rigid))
    Tr = matvec(Br_p, F[:n_rigid])
    N = np.eye(12) - Br_p @ Br
    if Bm.shape[0] == 0:
        return Tr, s1
    BmN = Bm @ N
    BmN_p, _, s2 = pinv_jacobi(BmN, np.eye(Bm.shape[0]))
    resid = F[n_rigid:] - matvec(Bm, Tr)
    return Tr + matvec(N @ BmN_p, resid), min(s1, s2)


@numba.njit(**JIT)
def constrained(B, F, W, f_max, T0, max_iter, tol):
    """min 1/2 |W (B T - F)|^2 + eps/2 |T|^2, propellers in their disks (FISTA).

    Returns T (12,), active (6,) disk constraints at the limit, iterations used.
    """
    n = B.shape[0]
    WB = np.empty_like(B)
    for r in range(n):
        for c in range(12):
            WB[r, c] = W[r] * B[r, c]
    H = np.zeros((12, 12))
    for r in range(12):
        for c in range(r, 12):
            acc = 0.0
            for k in range(n):
                acc += WB[k, r] * WB[k, c]
            H[r, c] = acc
            H[c, r] = acc
    # Lipschitz constant: the largest eigenvalue of H by power iteration from the
    # all-ones vector, times 1.01 (a few per cent over-estimate keeps the step safe;
    # the Frobenius bound used before was ~1.5x too large and cost iterations)
    v = np.full(12, 1.0 / math.sqrt(12.0))
    w = np.empty(12)
    lam = 0.0
    for _ in range(30):
        nw = 0.0
        lam_new = 0.0
        for r in range(12):
            acc = 0.0
            for c in range(12):
                acc += H[r, c] * v[c]
            w[r] = acc
            nw += acc * acc
            lam_new += v[r] * acc
        if nw == 0.0:
            break
        nw = math.sqrt(nw)
        for r in range(12):
            v[r] = w[r] / nw
        if abs(lam_new - lam) <= 1e-6 * lam_new:
            lam = lam_new
            break
        lam = lam_new
    L = 1.01 * max(lam, 1e-300) if lam > 0 else 1.0
    eps = 1e-9 * L
    L += eps
    WF = np.empty(n)
    for r in range(n):
        WF[r] = W[r] * F[r]
    g0 = WB.T @ WF
    x = T0.copy()
    project_disks(x, f_max)
    y = x.copy()
    tk = 1.0
    used = 0
    xn = np.empty(12)
    inv_L = 1.0 / L
    for _ in range(max_iter):
        used += 1
        for r in range(12):
            acc = eps * y[r] - g0[r]
            for c in range(12):
                acc += H[r, c] * y[c]
            xn[r] = y[r] - acc * inv_L
        _project_in_place(xn, f_max)
        # adaptive restart (O'Donoghue & Candes 2015): drop the momentum when it
        # points against the gradient step, which makes FISTA linear on this
        # ill-conditioned problem (singular values of B span three decades)
        dot = 0.0
        for i in range(12):
            dot += (y[i] - xn[i]) * (xn[i] - x[i])
        if dot > 0.0:
            tk = 1.0
        tn = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * tk * tk))
        step = 0.0
        for i in range(12):
            d = xn[i] - x[i]
            step += d * d
            y[i] = xn[i] + (tk - 1.0) / tn * d
            x[i] = xn[i]
        tk = tn
        if math.sqrt(step) <= tol * (1.0 + f_max):
            break
    act = np.zeros(6)
    for i in range(6):
        if math.hypot(x[i], x[6 + i]) >= f_max * (1 - 1e-9):
            act[i] = 1.0
    return x, act, used
