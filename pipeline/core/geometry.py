"""The geometry of the allocation matrix B (paper Eq. 16, MODEL.md §4), compiled.

B = [P; modal rows] (6 + nq, 2 n_prop) maps the thrust components T_xz (the n_prop x
components, then the n_prop z components) of the propellers in their vectoring planes to
the body wrench [Fx Fy Fz L M N] about the body origin and the generalised forces of the
modal coordinates. :func:`allocation_matrix_into` is the one function that builds it:
the fit's B0 (pipeline.fit.modal.wrench), the loop's B at the current deformation and
the guidance limits all call it.
"""

from __future__ import annotations

import math

import numpy as np

from .codes import N_RIGID
from .jit import helper, kernel, wrapper


@helper
def modal_sum(A, i, a, q, qo, nq):
    """sum_j A[i, a, j] q[qo + j]: a point's displacement or slope component."""
    acc = 0.0
    for j in range(nq):
        acc += A[i, a, j] * q[qo + j]
    return acc


@helper
def allocation_matrix_into(mounts, q, qo, deformed, B):
    """B (6 + nq, 2 n_prop) into B: rows [Fx Fy Fz L M N Q...], columns [T_1x..T_nx,
    T_1z..T_nz], at the modal coordinates ``q[qo:qo + nq]`` (deformed 1) or undeformed.

    P: Fx = [1..1 | 0], Fz = [0 | 1..1], L = [0 | y_i], M = [z_i | -x_i], N = [-y_i | 0]
    (Fy = 0: the thrust lies in the mounts' x-z planes); the modal rows are the
    generalised forces of T_xz (Q_T with the mounts' shapes). Deformed: r_i + d_i and
    the x columns times cos eps_i (Eq. 16b)."""
    phi = mounts.phi
    slope = mounts.slope
    r = mounts.r
    n_prop = r.shape[0]
    nq = phi.shape[2]
    for i in range(B.shape[0]):
        for c in range(B.shape[1]):
            B[i, c] = 0.0
    for i in range(n_prop):
        if deformed == 1:
            ce = math.cos(modal_sum(slope, i, 1, q, qo, nq))
            d0 = modal_sum(phi, i, 0, q, qo, nq)
            d1 = modal_sum(phi, i, 1, q, qo, nq)
            d2 = modal_sum(phi, i, 2, q, qo, nq)
        else:
            ce, d0, d1, d2 = 1.0, 0.0, 0.0, 0.0
        r0, r1, r2 = r[i, 0] + d0, r[i, 1] + d1, r[i, 2] + d2
        xi, zi = i, n_prop + i
        B[0, xi] = ce
        B[2, zi] = 1.0
        B[3, zi] = r1
        B[4, xi] = r2 * ce
        B[4, zi] = -r0
        B[5, xi] = -r1 * ce
        for j in range(nq):
            B[N_RIGID + j, xi] = phi[i, 0, j] * ce
            B[N_RIGID + j, zi] = phi[i, 2, j]


@kernel
def _allocation_matrix_kernel(mounts, q, deformed, B):
    allocation_matrix_into(mounts, q, 0, deformed, B)


@wrapper
def allocation_matrix(mounts, q, deformed):
    """B (6 + nq, 2 n_prop) of the Mounts part at the modal coordinates q (nq): for Python
    callers (the fit's B0, the guidance limits, the tests)."""
    B = np.zeros((N_RIGID + mounts.phi.shape[2], 2 * mounts.r.shape[0]))
    _allocation_matrix_kernel(mounts, q, deformed, B)
    return B
