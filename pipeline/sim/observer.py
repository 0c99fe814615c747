"""The disturbance observer (paper Eq. 19-23, MODEL.md §4), sampled at Ts.

It estimates the thrust fault F_Tf = (actual thrust wrench) - (the wrench the
allocator expected, B T_sat with the B it allocated with), D_dot = Lambda (F_Tf - D).

- ``paper`` (first order, bandwidth Lambda): in the auxiliary-variable form, which
  needs no acceleration measurement, D = xi + Lambda M nu, xi_dot = -Lambda (F + B T
  + xi + Lambda M nu), F the modelled forces at the sample; explicit Euler at Ts
  (stable for Lambda Ts < 2);
- ``eso``: a third-order extended-state observer on the generalised momentum p = M nu
  with the fault modelled as a ramp (D, D_dot): p_hat_dot = F + B T + D_hat + l1 e,
  D_hat_dot = D_dot_hat + l2 e, D_dot_hat_dot = l3 e, e = p - p_hat; gains (3 w, 3 w^2,
  w^3) put the three poles at -w (bandwidth w), integrated with 4 Euler substeps per
  sample.

State xi (3 (6 + nq)): the paper's uses its first block; the ESO's holds (p_hat,
D_hat, D_dot_hat).
"""

from __future__ import annotations

import numpy as np

from ..core.codes import ESO, N_RIGID, NO_OBSERVER, PAPER_OBSERVER
from ..core.jit import helper, wrapper
from ..core.layout import MODES, VEL
from ..core.linalg import matvec_into
from .scratch import observer_scratch


@helper
def nu_into(x, nq, nu):
    """nu = [v, omega, q_dot] (6 + nq) of the plant state."""
    for r in range(N_RIGID):
        nu[r] = x[VEL + r]
    for j in range(nq):
        nu[N_RIGID + j] = x[MODES + nq + j]


@helper
def _lam_momentum_into(observer, M, x, nq, nu, Mnu, out):
    """out = Lambda (M nu); nu, Mnu scratch."""
    nu_into(x, nq, nu)
    matvec_into(M, nu, Mnu)
    matvec_into(observer.Lam, Mnu, out)


@helper
def estimate_into(observer, M, x, xi, nq, D, nu, Mnu):
    """The estimate D (6 + nq) from the observer state xi at the plant state x."""
    n = N_RIGID + nq
    if observer.kind == NO_OBSERVER:
        for r in range(n):
            D[r] = 0.0
    elif observer.kind == PAPER_OBSERVER:  # D = xi + Lambda M nu
        _lam_momentum_into(observer, M, x, nq, nu, Mnu, D)
        for r in range(n):
            D[r] = xi[r] + D[r]
    else:
        for r in range(n):
            D[r] = xi[n + r]


@helper
def observer_step_into(observer, M, x, xi, Ts, Fo, B, Tv, os):
    """The observer state after one sample, in place in xi, under the sample's B (the one
    allocated with), applied thrust Tv (n_prop, 2) and modelled forces Fo (6 + nq; the
    loop computes them once for the observer and the first RK4 stage)."""
    if observer.kind == NO_OBSERVER:
        return
    nq = M.shape[0] - N_RIGID
    n = N_RIGID + nq
    n_prop = Tv.shape[0]
    F = os.Ft
    s = os.s
    for r in range(n):  # F + B T
        acc = 0.0
        for i in range(n_prop):
            acc += B[r, i] * Tv[i, 0]
        for i in range(n_prop):
            acc += B[r, n_prop + i] * Tv[i, 1]
        F[r] = Fo[r] + acc
    if observer.kind == PAPER_OBSERVER:
        Lam = observer.Lam
        _lam_momentum_into(observer, M, x, nq, os.nu, os.Mnu, s)
        for r in range(n):
            s[r] = F[r] + xi[r] + s[r]  # F + B T + xi + Lambda M nu
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += Lam[r, c] * s[c]
            xi[r] = xi[r] + Ts * -acc
        return
    p = os.Mnu
    nu_into(x, nq, os.nu)
    matvec_into(M, os.nu, p)
    L0, L1, L2 = observer.L[0], observer.L[1], observer.L[2]
    h = Ts / 4
    for _ in range(4):
        for r in range(n):
            e = p[r] - xi[r]
            ph = xi[r] + h * (F[r] + xi[n + r] + L0 * e)
            dh = xi[n + r] + h * (xi[2 * n + r] + L1 * e)
            ddh = xi[2 * n + r] + h * (L2 * e)
            xi[r], xi[n + r], xi[2 * n + r] = ph, dh, ddh


@wrapper
def observer_init(observer, M, x0):
    """The observer state at t = 0 with D(0) = 0: xi (3 (6 + nq))."""
    n = M.shape[0]
    nq = n - N_RIGID
    xi = np.zeros(3 * n)
    nu = np.empty(n)
    Mnu = np.empty(n)
    if observer.kind == PAPER_OBSERVER:
        lm = np.empty(n)
        _lam_momentum_into(observer, M, x0, nq, nu, Mnu, lm)
        xi[:n] = -lm
    elif observer.kind == ESO:
        nu_into(x0, nq, nu)
        matvec_into(M, nu, Mnu)
        xi[:n] = Mnu  # the momentum estimate starts at the measured momentum
    return xi


@wrapper
def observer_step(observer, M, x, xi, Ts, Fo, B, Tv):
    """The observer state after one sample (a copy of xi stepped), for Python callers."""
    out = xi.copy()
    n = M.shape[0]
    os = observer_scratch(n - N_RIGID)
    observer_step_into(observer, M, x, out, Ts, Fo, B, Tv, os)
    return out
