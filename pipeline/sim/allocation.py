"""Thrust allocation: the matrix B and three allocators (paper Eq. 16-18, MODEL.md §4, §7).

T_xz (2 n_prop: the x components, then the z components) from the demand F_c
(6 + nq: Fx Fy Fz L M N Q...), with B = [P; modal rows] (6 + nq, 2 n_prop):

- :func:`allocation_matrix_into`: B at the modal coordinates q. Undeformed (TTC,
  Eq. 16a): the mounts at r_i. Deformed (SEC, Eq. 16b): the mounts at r_i + d_i and
  the x columns scaled by the efficiency cos eps_i (the matrix Delta). The one
  function that builds B: the fit's B0 (pipeline.fit) and the loop's both call it.
- ``pinv`` (the paper's): T = B^+ F_c (pipeline.sim.linalg: pivoted QR, else the
  warm-started Jacobi SVD), then the saturation of pipeline.sim.limits;
- ``prioritized``: rigid-body rows first, T_r = B_r^+ F_r; the modal rows only in the
  null space of B_r: T = T_r + N (B_m N)^+ (F_m - B_m T_r), N = I - B_r^+ B_r. An
  achievable rigid wrench is reproduced exactly whatever the modal demand;
- ``constrained``: the pseudo-inverse when it is feasible (then the two are
  identical); otherwise min 1/2 |W (B T - F_c)|^2 + eps/2 |T|^2 over the feasible set
  of every propeller (pipeline.sim.limits.project_into: the disk of f_max, and f_min
  and the vectoring range when they bind), by accelerated projected gradient (FISTA
  with adaptive restart, step from the largest eigenvalue of the Hessian),
  warm-started from the previous sample's applied thrust. W normalises B's mixed units
  (rows scaled to unit norm, so a newton, a newton-metre over 1 m and a unit modal
  force weigh alike).

Every allocator writes into preallocated scratch (pipeline.sim.parts.AllocScratch):
none allocates, so the loop never leaves its compiled kernel.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ..core.codes import CONSTRAINED, DIRECT, N_RIGID, PRIORITIZED
from ..core.jit import helper, kernel, wrapper
from ..core.linalg import jacobi_into, matvec_into, minnorm_into, pinv_solve_into
from .limits import project_into, saturate_into, within_limits

AllocationResult = namedtuple("AllocationResult", ["Tcmd", "Tv", "sat", "status"])
"""What :func:`allocate` returns: the command T_xz (2 n_prop, N, before the limits), the
applied thrust (n_prop, 2: [T_x, T_z], N), the saturation flags (n_prop) and the status of
the pseudo-inverse's SVD (< 0: it failed)."""


@helper
def pinv_warm_into(B, f, out, V, G, sig, act, als):
    """out = B^+ f: the QR of B's nonzero rows when they have full row rank, else the
    Jacobi SVD warm-started from V (the controller's state: the previous sample's right
    singular vectors, updated in place), with G, sig, act its scratch; a failed SVD sets
    als.status[0]. The one body of both pseudo-inverses the loop runs (all rows of B, or
    its rigid-body rows)."""
    if not minnorm_into(B, f, out, als.qa, als.qp, als.qb, als.qy, als.act):
        status, tol, scale = jacobi_into(B, V, G, sig, act, 30)
        if status < 0:
            als.status[0] = status
        pinv_solve_into(G, sig, V, tol, scale, f, out, act)


@helper
def _pinv_cold(B, f, out, V, G, sig, act):
    """out = B^+ f by the Jacobi SVD from the identity (V reset); returns the status and
    leaves the factors in V, G, sig for the caller (the prioritized allocation's
    projector)."""
    m = V.shape[0]
    for i in range(m):
        for j in range(m):
            V[i, j] = 1.0 if i == j else 0.0
    status, tol, scale = jacobi_into(B, V, G, sig, act, 30)
    pinv_solve_into(G, sig, V, tol, scale, f, out, act)
    return status, tol


@helper
def prioritized_into(B, F, out, als):
    """Rigid rows first, modal rows in their null space (module docstring), into out."""
    m = B.shape[1]
    nq = B.shape[0] - N_RIGID
    Br = B[:N_RIGID]
    Tr, N, res = als.Tr, als.N, als.res
    s1, tol = _pinv_cold(Br, F[:N_RIGID], Tr, als.Vp, als.Gr, als.sr, als.ar)
    # N = I - B_r^+ B_r = I - sum_j u_j u_j^T over the kept singular vectors u_j = G_j / s_j
    for a in range(m):
        for b in range(m):
            N[a, b] = 1.0 if a == b else 0.0
    for j in range(N_RIGID):
        s = als.sr[j]
        if s > tol:
            inv2 = 1.0 / (s * s)
            for a in range(m):
                ga = als.Gr[a, j] * inv2
                for b in range(m):
                    N[a, b] -= ga * als.Gr[b, j]
    for i in range(m):
        out[i] = Tr[i]
    if nq == 0:
        if s1 < 0:
            als.status[0] = s1
        return
    Bm = als.Bm
    for j in range(nq):  # B_m N, and the modal residual F_m - B_m T_r
        acc = 0.0
        for c in range(m):
            acc += B[N_RIGID + j, c] * Tr[c]
            s = 0.0
            for a in range(m):
                s += B[N_RIGID + j, a] * N[a, c]
            Bm[j, c] = s
        res[j] = F[N_RIGID + j] - acc
    # (B_m N)^+ maps into the range of N in exact arithmetic; N again removes what the
    # inversion of B_m N's small singular values amplified of the rounding outside it
    s2, _ = _pinv_cold(Bm, res[:nq], als.xn, als.Vm, als.Gm, als.sm, als.am)
    for a in range(m):
        acc = 0.0
        for b in range(m):
            acc += N[a, b] * als.xn[b]
        out[a] += acc
    if min(s1, s2) < 0:
        als.status[0] = min(s1, s2)


@helper
def constrained_into(allocator, limits, B, F, W, T0, out, active, als, damping, Tt):
    """min 1/2 |W (B T - F)|^2 + eps/2 |T|^2 + mu/2 |T - Tt|^2 over the feasible sets, from
    the warm start T0 (2 n_prop), into out; active (n_prop) 1 where a limit binds at the
    solution. B (r, m), F and W (r) the rows served. ``damping`` > 0 holds T near the target
    Tt (2 n_prop) where the weighted wrench does not see it: mu = damping^2 lambda_max(H),
    H = (W B)^T W B, so that a thrust pattern B does not see costs damping^2 of one it sees
    fully (the damped least squares of the direct allocation); 0: none. Returns the
    iterations used."""
    n = B.shape[0]
    m = B.shape[1]
    n_prop = m // 2
    WB, H, v, w, WF, g0 = als.WB, als.H, als.pv, als.pw, als.WF, als.g0
    x, y, xn = als.x, als.y, als.xn
    for r in range(n):
        for c in range(m):
            WB[r, c] = W[r] * B[r, c]
    for r in range(m):
        for c in range(r, m):
            acc = 0.0
            for k in range(n):
                acc += WB[k, r] * WB[k, c]
            H[r, c] = acc
            H[c, r] = acc
    # Lipschitz constant: the largest eigenvalue of H by power iteration from the
    # all-ones vector, times 1.01 (a few per cent over-estimate keeps the step safe)
    for r in range(m):
        v[r] = 1.0 / math.sqrt(m)
    lam = 0.0
    for _ in range(30):
        nw = 0.0
        lam_new = 0.0
        for r in range(m):
            acc = 0.0
            for c in range(m):
                acc += H[r, c] * v[c]
            w[r] = acc
            nw += acc * acc
            lam_new += v[r] * acc
        if nw == 0.0:
            break
        nw = math.sqrt(nw)
        for r in range(m):
            v[r] = w[r] / nw
        if abs(lam_new - lam) <= 1e-6 * lam_new:
            lam = lam_new
            break
        lam = lam_new
    L = 1.01 * lam if lam > 0 else 1.0
    eps = 1e-9 * L
    mu = damping * damping * L
    L += eps + mu
    for r in range(n):
        WF[r] = W[r] * F[r]
    for c in range(m):
        acc = 0.0
        for r in range(n):
            acc += WB[r, c] * WF[r]
        g0[c] = acc
    for i in range(m):
        x[i] = T0[i]
    project_into(limits, x, active)
    for i in range(m):
        y[i] = x[i]
    tk = 1.0
    used = 0
    inv_L = 1.0 / L
    scale = 1.0 + limits.f_max
    for _ in range(allocator.qp_iter):
        used += 1
        for r in range(m):
            acc = eps * y[r] - g0[r] + mu * (y[r] - Tt[r])
            for c in range(m):
                acc += H[r, c] * y[c]
            xn[r] = y[r] - acc * inv_L
        project_into(limits, xn, active)
        # adaptive restart (O'Donoghue & Candes 2015): drop the momentum when it points
        # against the gradient step, which makes FISTA linear on this ill-conditioned
        # problem (singular values of B span three decades)
        dot = 0.0
        for i in range(m):
            dot += (y[i] - xn[i]) * (xn[i] - x[i])
        if dot > 0.0:
            tk = 1.0
        tn = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * tk * tk))
        step = 0.0
        for i in range(m):
            d = xn[i] - x[i]
            step += d * d
            y[i] = xn[i] + (tk - 1.0) / tn * d
            x[i] = xn[i]
        tk = tn
        if math.sqrt(step) <= allocator.qp_tol * scale:
            break
    hi = limits.f_max * (1 - 1e-9)
    lo = limits.f_min * (1 + 1e-9)
    for i in range(n_prop):
        out[i] = x[i]
        out[n_prop + i] = x[n_prop + i]
        f = math.hypot(x[i], x[n_prop + i])
        on = f >= hi or (limits.f_min > 0.0 and f <= lo)
        if not on and limits.full_circle == 0 and f > 0.0:
            mu = math.atan2(x[n_prop + i], x[i])
            on = (abs((mu - limits.mu_min + math.pi) % (2 * math.pi) - math.pi) < 1e-9
                  or abs((mu - limits.mu_max + math.pi) % (2 * math.pi) - math.pi) < 1e-9)
        active[i] = 1.0 if on else 0.0
    return used


@helper
def allocate_into(allocator, limits, B, Fc, state, Tcmd, Tv, sat, als, Tlaw):
    """The allocator's thrust for the demand Fc: the command Tcmd (2 n_prop, before the
    limits; the pseudo-inverse's for the constrained allocation) and the applied thrust
    Tv (n_prop, 2) with its saturation flags sat (n_prop). From the controller's ``state``
    (pipeline.sim.scratch.ControllerState): T, the previous sample's applied thrust (the
    constrained allocation's warm start), V and Vr, the pseudo-inverses'. With
    ``allocator.rows`` = 6 only the rigid-body rows of B and Fc are served. A failure of
    a pseudo-inverse is left in als.status[0] (the loop stops the case on it)."""
    n_prop = Tv.shape[0]
    rigid = allocator.rows == N_RIGID
    if allocator.kind == DIRECT:
        direct_into(allocator, limits, B, state, Tcmd, Tv, sat, als, Tlaw)
        return
    if allocator.kind == PRIORITIZED and not rigid:
        prioritized_into(B, Fc, Tcmd, als)
        saturate_into(limits, Tcmd, Tv, sat)
        return
    if allocator.deformed == 0:
        matvec_into(allocator.B0_pinv, Fc, Tcmd)  # (the rigid-rows pseudo-inverse if rigid)
    elif rigid:
        pinv_warm_into(B[:N_RIGID], Fc[:N_RIGID], Tcmd, state.Vr, als.Gr, als.sr, als.ar, als)
    else:
        pinv_warm_into(B, Fc, Tcmd, state.V, als.G, als.sig, als.act, als)
    if allocator.kind == CONSTRAINED and not within_limits(limits, Tcmd):
        T0, Tq = als.T0, als.Tr
        for i in range(n_prop):
            T0[i] = state.T[i, 0]
            T0[n_prop + i] = state.T[i, 1]
        r = allocator.rows
        constrained_into(allocator, limits, B[:r], Fc[:r], allocator.W[:r], T0, Tq, sat, als,
                         0.0, T0)
        for i in range(n_prop):
            Tv[i, 0] = Tq[i]
            Tv[i, 1] = Tq[n_prop + i]
        return
    saturate_into(limits, Tcmd, Tv, sat)


@helper
def direct_into(allocator, limits, B, state, Tcmd, Tv, sat, als, Tlaw):
    """The direct allocation: the law's own thrust Tlaw (2 n_prop; a law that commands
    thrust, the LQR) where every propeller can give it, so that the loop runs the law as it
    was designed (no round trip through B^+, which drops the part of the thrust in B's null
    space that the design counted on); where a limit binds, the feasible thrust nearest to
    it in the weighted wrench, damped towards it (constrained_into with the damping
    ``allocator.damping``, warm-started from the previous sample's). One allocator, so the
    command is continuous: as Tlaw enters the feasible set the solution reaches it."""
    n_prop = Tv.shape[0]
    for i in range(2 * n_prop):
        Tcmd[i] = Tlaw[i]
    if within_limits(limits, Tcmd):
        saturate_into(limits, Tcmd, Tv, sat)  # (passes a feasible command untouched)
        return
    T0, Tq = als.T0, als.Tr
    for i in range(n_prop):
        T0[i] = state.T[i, 0]
        T0[n_prop + i] = state.T[i, 1]
    r = allocator.rows
    F = als.res
    for k in range(r):
        acc = 0.0
        for c in range(2 * n_prop):
            acc += B[k, c] * Tlaw[c]
        F[k] = acc
    constrained_into(allocator, limits, B[:r], F[:r], allocator.W[:r], T0, Tq, sat, als,
                     allocator.damping, Tlaw)
    for i in range(n_prop):
        Tv[i, 0] = Tq[i]
        Tv[i, 1] = Tq[n_prop + i]


@kernel
def _allocate_kernel(allocator, limits, B, Fc, state, Tcmd, Tv, sat, als, Tlaw):
    allocate_into(allocator, limits, B, Fc, state, Tcmd, Tv, sat, als, Tlaw)
    for i in range(Tv.shape[0]):  # the next call's warm start, as the loop carries it
        state.T[i, 0], state.T[i, 1] = Tv[i, 0], Tv[i, 1]


@wrapper
def allocate(allocator, limits, B, Fc, state, als, Tlaw):
    """One allocation for Python callers (the benchmark, the tests): an
    :data:`AllocationResult`: the command Tcmd (2 n_prop), the applied thrust Tv (n_prop, 2),
    the saturation flags sat (n_prop) and the status (< 0: a failed SVD). ``state``
    (pipeline.sim.scratch.ControllerState) carries the warm starts from call to call, as
    in the loop (its T becomes this call's Tv); ``als`` is scratch; Tlaw (2 n_prop) the
    law's thrust (the direct allocation's target; ignored by the others)."""
    n_prop = B.shape[1] // 2
    Tcmd = np.zeros(2 * n_prop)
    Tv = np.zeros((n_prop, 2))
    sat = np.zeros(n_prop)
    als.status[0] = 0.0
    _allocate_kernel(allocator, limits, B, Fc, state, Tcmd, Tv, sat, als, Tlaw)
    return AllocationResult(Tcmd, Tv, sat, als.status[0])
