"""Tracking control, allocation, thrust synthesis and the disturbance observer (MODEL.md §4).

Sampled at Ts with a zero-order hold on the thrust (paper Eq. 15-23):

- reference X_c(t) = [p0 + v_ref t, 0, 0, psi_ref, 0, ...] (analytic rates);
- X = [p, Theta, q], X_dot = [R v, T(Theta) omega, q_dot]; X_e = X_c - X
  (yaw error wrapped to (-pi, pi]);
- a_d = X_c_ddot + K_P X_e + K_D X_e_dot, mapped to body/modal accelerations
  with the J_dot nu terms: v_dot = R^T p_ddot - omega x v,
  omega_dot = T^-1 (Theta_ddot - T_dot omega);
- U = M_sys nu_dot_d; F_c = U - F_com - D, F_com the controller's model of
  F_S + F_I + F_G + F_B + F_A under the feedforward policy;
- T_xz = B^+ F_c (Moore-Penrose), B undeformed (TTC) or deformed (SEC: mounts
  at r_i + d_i, x columns scaled by cos eps_i);
- f_i = hypot(T_ix, T_iz), mu_i = atan2(T_iz, T_ix), f_i clipped to
  [f_min, f_max] keeping mu_i;
- observer D_dot = Lambda (F_Tf - D) in the auxiliary-variable form
  D = xi + Lambda M nu, xi_dot = -Lambda (F_model + B T_sat + xi + Lambda M nu),
  which needs no acceleration measurement.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from .allocation import CONSTRAINED, PRIORITIZED, constrained, prioritized, within_limits
from .linalg import jacobi_into, matvec_into, minnorm_into, pinv_solve_into
from .plant import PAPER, _modal_sum, model_forces_into, thrust_into
from .rigid import (
    euler_rate_matrix_dot_into,
    euler_rate_matrix_into,
    quat_to_euler3,
    quat_to_R_into,
)
from .work import JIT, inline, kernel, workspace

Ctrl = namedtuple("Ctrl", [
    "mode", "KP", "KD", "Lam", "deformed", "observer", "restoring", "f_min", "f_max",
    "p0", "v_ref", "psi_ref", "trim_Tv", "B0_pinv", "alloc", "W", "qp_iter", "qp_tol",
    "eso", "eso_L", "Klqr", "z_trim", "T_trim", "e_clip", "guided", "G", "g_Ts", "lqr_speeds",
])
"""Controller parameters.

mode: 0 open loop (constant ``trim_Tv``), 1 closed loop; KP, KD (6 + nq,)
diagonal gains over [x y z phi theta psi q...]; Lam (6 + nq, 6 + nq) observer
gain; deformed 0/1 allocation with the deformed B; observer 0/1; restoring:
feedforward model 1 ``paper`` (all of F_S + F_I + F_G + F_B + F_A), 0
``keep_restoring``; f_min, f_max (N); p0 (3, m), v_ref (3, m/s), psi_ref (rad):
the reference line; trim_Tv (6, 2) open-loop thrust [T_x, T_z] per propeller, N;
B0_pinv (12, 6 + nq): pseudo-inverse of the undeformed B (computed once);
alloc: 0 pinv, 1 prioritized, 2 constrained (pipeline.sim.allocation); W (6 + nq,)
row weights of the constrained allocation; qp_iter, qp_tol: its iteration limit and
tolerance; eso: 0 the paper's first-order observer, 1 the extended-state
observer with gains eso_L (3,); Klqr (ns, 12, 2 (6 + nq)), z_trim (ns, 2 (6 + nq)),
T_trim (ns, 12) at the design speeds lqr_speeds (ns,): the designed (LQR) controller of
mode 2, interpolated linearly on the command speed (a gain schedule; ns = 1 without
guidance, at the reference speed), T = T_trim + Klqr s (z_ref - z) with the
scale s <= 1 that brings the error inside the linear design's envelope e_clip
(pipeline.sim.lqr), so a vehicle far from the track (from rest) is brought back
along the direction the design would take, at the rate it can hold;
guided 0/1: track the sampled guidance reference G (N, 12) (columns
pipeline.sim.guidance.G_COLUMNS, sample interval g_Ts) instead of the track.
"""

ALLOC_DONE, ALLOC_CONSTRAINED, ALLOC_PRIORITIZED = 0, 1, 2


@inline
def reference_into(C, t, Xc, Xcd, Xca):
    """X_c, X_c_dot, X_c_ddot at time t, into the three (n,) arrays."""
    n = Xc.size
    for r in range(n):
        Xc[r] = 0.0
        Xcd[r] = 0.0
        Xca[r] = 0.0
    if C.guided == 1:
        G = C.G
        k = min(int(t / C.g_Ts + 0.5), G.shape[0] - 1)
        for a in range(3):
            Xc[a] = G[k, a]
            Xcd[a] = G[k, 3 + a]
            Xca[a] = G[k, 6 + a]
        Xc[5], Xcd[5], Xca[5] = G[k, 9], G[k, 10], G[k, 11]
        return
    p0 = C.p0
    v_ref = C.v_ref
    for a in range(3):
        Xc[a] = p0[a] + v_ref[a] * t
        Xcd[a] = v_ref[a]
    Xc[5] = C.psi_ref




@inline
def allocation_matrix_into(P, q, qo, deformed, B):
    """B ((6 + nq) x 12) into B at the modal coordinates q[qo:qo + nq]; see
    :func:`allocation_matrix`."""
    nq = P.nq
    phi_m = P.phi_m
    slope_m = P.slope_m
    r_m = P.r_m
    for r in range(6 + nq):
        for c in range(12):
            B[r, c] = 0.0
    for i in range(6):
        if deformed == 1:
            ce = math.cos(_modal_sum(slope_m, i, 1, q, qo, nq))
            d0 = _modal_sum(phi_m, i, 0, q, qo, nq)
            d1 = _modal_sum(phi_m, i, 1, q, qo, nq)
            d2 = _modal_sum(phi_m, i, 2, q, qo, nq)
        else:
            ce, d0, d1, d2 = 1.0, 0.0, 0.0, 0.0
        r0, r1, r2 = r_m[i, 0] + d0, r_m[i, 1] + d1, r_m[i, 2] + d2
        B[0, i] = ce
        B[2, 6 + i] = 1.0
        B[3, 6 + i] = r1
        B[4, i] = r2 * ce
        B[4, 6 + i] = -r0
        B[5, i] = -r1 * ce
        for j in range(nq):
            B[6 + j, i] = phi_m[i, 0, j] * ce
            B[6 + j, 6 + i] = phi_m[i, 2, j]


@numba.njit(**JIT)
def allocation_matrix(P, q, deformed):
    """B ((6 + nq) x 12): rows [Fx Fy Fz L M N Q...], columns [T1x..T6x, T1z..T6z]."""
    B = np.zeros((6 + P.nq, 12))
    allocation_matrix_into(P, q, 0, deformed, B)
    return B


@inline
def _schedule(C, speed):
    """(j, a): the gains at ``speed`` are (1 - a) K_j + a K_{j+1}; a < 0 means K_j alone."""
    sp = C.lqr_speeds
    ns = sp.size
    if ns == 1 or speed <= sp[0]:
        return 0, -1.0
    if speed >= sp[ns - 1]:
        return ns - 1, -1.0
    j = 0
    while sp[j + 1] < speed:
        j += 1
    return j, (speed - sp[j]) / (sp[j + 1] - sp[j])


@numba.njit(**JIT)
def scheduled_gains(C, speed):
    """(K, z_trim, T_trim) of the LQR schedule at ``speed`` (linear in speed, clamped)."""
    j, a = _schedule(C, speed)
    if a < 0:
        return C.Klqr[j], C.z_trim[j].copy(), C.T_trim[j]
    return ((1 - a) * C.Klqr[j] + a * C.Klqr[j + 1], (1 - a) * C.z_trim[j] + a * C.z_trim[j + 1],
            (1 - a) * C.T_trim[j] + a * C.T_trim[j + 1])


@inline
def measured_into(P, x, X, Xd, R, T):
    """X (6 + nq), X_dot, R_BI and the Euler-rate matrix T of the plant state, in place."""
    nq = P.nq
    quat_to_R_into(x, 3, R)
    phi, theta, psi = quat_to_euler3(x, 3)
    euler_rate_matrix_into(phi, theta, T)
    X[0], X[1], X[2] = x[0], x[1], x[2]
    X[3], X[4], X[5] = phi, theta, psi
    v0, v1, v2 = x[7], x[8], x[9]
    o0, o1, o2 = x[10], x[11], x[12]
    for a in range(3):
        Xd[a] = R[a, 0] * v0 + R[a, 1] * v1 + R[a, 2] * v2
        Xd[3 + a] = T[a, 0] * o0 + T[a, 1] * o1 + T[a, 2] * o2
    for j in range(nq):
        X[6 + j] = x[13 + j]
        Xd[6 + j] = x[13 + nq + j]




@inline
def saturate_into(C, Tvec, Tv, sat):
    """(6, 2) [T_x, T_z] into Tv from T_xz (12,), clipped to f_max keeping mu; flags into sat."""
    f_max = C.f_max
    f_min = C.f_min
    for i in range(6):
        tx, tz = Tvec[i], Tvec[6 + i]
        f = math.hypot(tx, tz)
        Tv[i, 0], Tv[i, 1] = tx, tz
        sat[i] = 0.0
        if f > f_max:
            Tv[i, 0], Tv[i, 1] = tx * f_max / f, tz * f_max / f
            sat[i] = 1.0
        elif f < f_min:
            mu = math.atan2(tz, tx)
            Tv[i, 0], Tv[i, 1] = f_min * math.cos(mu), f_min * math.sin(mu)
            sat[i] = 1.0




@inline
def _nu_into(P, x, nu):
    """nu = [v, omega, q_dot] (6 + nq,) of the plant state."""
    nq = P.nq
    for r in range(6):
        nu[r] = x[7 + r]
    for j in range(nq):
        nu[6 + j] = x[13 + nq + j]


@inline
def _lam_momentum_into(P, C, x, nu, Mnu, out):
    """out = Lambda (M nu): the observer's momentum term (n,); nu, Mnu scratch."""
    _nu_into(P, x, nu)
    matvec_into(P.M, nu, Mnu)
    matvec_into(C.Lam, Mnu, out)


@kernel
def control_into(P, C, t, x, xi, W):
    """One controller sample into W: Tcmd (12,) commanded T_xz, Tv (6, 2) applied
    thrust, sat (6,), Fc (n,), B (n, 12) used, D (n,) observer estimate, Xc (n,)
    reference, X (n,) measured. On entry W.V holds the previous sample's right
    singular vectors of the deformed B (the warm start of the Jacobi pseudo-inverse,
    updated in place) and W.Tv the previous applied thrust (the warm start of the
    constrained allocation).

    Returns ALLOC_DONE, or the allocation still to do (it allocates arrays, so it runs
    outside the kernel: :func:`finish_allocation`): ALLOC_CONSTRAINED (the
    pseudo-inverse's thrust, in Tcmd, breaks a limit; its warm start is in W.T0) or
    ALLOC_PRIORITIZED.
    """
    nq = P.nq
    n = 6 + nq
    X, Xd, R = W.X, W.Xd, W.Rc
    Xc, Xcd, Xca = W.Xc, W.Xcd, W.Xca
    D, B, Fc, Tcmd, Tv, sat = W.D, W.B, W.Fc, W.Tcmd, W.Tv, W.sat
    measured_into(P, x, X, Xd, R, W.Tm)
    reference_into(C, t, Xc, Xcd, Xca)
    if C.observer == 0:
        for r in range(n):
            D[r] = 0.0
    elif C.eso == 0:  # D = xi + Lambda M nu
        _lam_momentum_into(P, C, x, W.nu, W.Mnu, D)
        for r in range(n):
            D[r] = xi[r] + D[r]
    else:
        for r in range(n):
            D[r] = xi[n + r]
    allocation_matrix_into(P, x, 13, C.deformed, B)
    if C.mode == 0:
        trim = C.trim_Tv
        for i in range(6):
            Tcmd[i] = trim[i, 0]
            Tcmd[6 + i] = trim[i, 1]
        for r in range(n):
            Fc[r] = 0.0
        saturate_into(C, Tcmd, Tv, sat)
        return ALLOC_DONE
    if C.mode == 2:
        z, zr, e, Tl, Tt = W.z, W.zr, W.e, W.Tl, W.Tt
        m2 = 2 * n
        for r in range(n):
            z[r] = X[r]
        for r in range(6):
            z[n + r] = x[7 + r]
        for j in range(nq):
            z[n + 6 + j] = x[13 + nq + j]
        jg, ag = _schedule(C, math.hypot(Xcd[0], Xcd[1]))
        Kl = C.Klqr
        zt = C.z_trim
        Ttr = C.T_trim
        if ag < 0:
            for i in range(m2):
                zr[i] = zt[jg, i]
            for r in range(12):
                Tt[r] = Ttr[jg, r]
        else:
            for i in range(m2):
                zr[i] = (1 - ag) * zt[jg, i] + ag * zt[jg + 1, i]
            for r in range(12):
                Tt[r] = (1 - ag) * Ttr[jg, r] + ag * Ttr[jg + 1, r]
        zr[0], zr[1], zr[2] = Xc[0], Xc[1], Xc[2]
        if C.guided == 1:  # the virtual vehicle's heading, surge speed and yaw rate
            zr[5] = Xc[5]
            cg, sg = math.cos(Xc[5]), math.sin(Xc[5])
            zr[6 + nq] = cg * Xcd[0] + sg * Xcd[1]
            zr[7 + nq] = -sg * Xcd[0] + cg * Xcd[1]
            zr[11 + nq] = Xcd[5]
        for i in range(m2):
            e[i] = zr[i] - z[i]
        e[5] = (e[5] + math.pi) % (2 * math.pi) - math.pi
        # heading scheduling: the dynamics are invariant under a rotation about the
        # vertical, so the gains designed at psi_ref hold at heading psi once the
        # horizontal position error is seen from a frame turned by psi_ref - psi
        dpsi = C.psi_ref - X[5]
        cd, sd = math.cos(dpsi), math.sin(dpsi)
        ex, ey = e[0], e[1]
        e[0] = cd * ex - sd * ey
        e[1] = sd * ex + cd * ey
        # scale the whole error so its largest component relative to its clip is at
        # most 1: the direction of the correction is kept (clipping each component
        # separately creates false equilibria where clipped terms cancel)
        e_clip = C.e_clip
        worst = 0.0
        for i in range(m2):
            worst = max(worst, abs(e[i]) / e_clip[i])
        if worst > 1.0:
            for i in range(m2):
                e[i] = e[i] / worst
        for r in range(12):
            acc = 0.0
            if ag < 0:
                for i in range(m2):
                    acc += Kl[jg, r, i] * e[i]
            else:
                for i in range(m2):
                    acc += ((1 - ag) * Kl[jg, r, i] + ag * Kl[jg + 1, r, i]) * e[i]
            Tl[r] = Tt[r] + acc
        for r in range(n):
            acc = 0.0
            for i in range(12):
                acc += B[r, i] * Tl[i]
            Fc[r] = acc - D[r]
    else:
        a, nud, U, Fcom, Td = W.a, W.nud, W.U, W.Fcom, W.Td
        KP = C.KP
        KD = C.KD
        for r in range(n):
            xe = Xc[r] - X[r]
            if r == 5:
                xe = (xe + math.pi) % (2 * math.pi) - math.pi
            a[r] = Xca[r] + KP[r] * xe + KD[r] * (Xcd[r] - Xd[r])
        v0, v1, v2 = x[7], x[8], x[9]
        o0, o1, o2 = x[10], x[11], x[12]
        euler_rate_matrix_dot_into(X[3], X[4], Xd[3], Xd[4], Td)
        nud[0] = (R[0, 0] * a[0] + R[1, 0] * a[1] + R[2, 0] * a[2]) - (o1 * v2 - o2 * v1)
        nud[1] = (R[0, 1] * a[0] + R[1, 1] * a[1] + R[2, 1] * a[2]) - (o2 * v0 - o0 * v2)
        nud[2] = (R[0, 2] * a[0] + R[1, 2] * a[1] + R[2, 2] * a[2]) - (o0 * v1 - o1 * v0)
        h0 = a[3] - (Td[0, 0] * o0 + Td[0, 1] * o1 + Td[0, 2] * o2)
        h1 = a[4] - (Td[1, 0] * o0 + Td[1, 1] * o1 + Td[1, 2] * o2)
        h2 = a[5] - (Td[2, 0] * o0 + Td[2, 1] * o1 + Td[2, 2] * o2)
        sph, cph = math.sin(X[3]), math.cos(X[3])
        sth, cth = math.sin(X[4]), math.cos(X[4])
        nud[3] = h0 - sth * h2                       # T^-1 (Theta_ddot - T_dot omega)
        nud[4] = cph * h1 + sph * cth * h2
        nud[5] = -sph * h1 + cph * cth * h2
        for j in range(nq):
            nud[6 + j] = a[6 + j]
        matvec_into(P.M, nud, U)
        model_forces_into(P, t, x, C.restoring, Fcom, W)
        for r in range(n):
            Fc[r] = U[r] - Fcom[r] - D[r]
    if C.alloc == PRIORITIZED:
        return ALLOC_PRIORITIZED
    if C.deformed == 0:
        matvec_into(C.B0_pinv, Fc, Tcmd)
    else:
        if not minnorm_into(B, Fc, Tcmd, W.qa, W.qp, W.qb, W.qy, W.act):  # QR, else the SVD
            status, tol, scale = jacobi_into(B, W.V, W.G, W.sig, W.act, 30)
            if status < 0:
                W.st[0] = status  # the loop stops the case (pipeline.sim.loop)
            pinv_solve_into(W.G, W.sig, W.V, tol, scale, Fc, Tcmd, W.act)
    if C.alloc == CONSTRAINED and not within_limits(Tcmd, C.f_max):
        T0 = W.T0
        for i in range(6):
            T0[i] = Tv[i, 0]
            T0[6 + i] = Tv[i, 1]
        return ALLOC_CONSTRAINED
    saturate_into(C, Tcmd, Tv, sat)
    return ALLOC_DONE




@numba.njit(**JIT)
def finish_allocation(C, W, code):
    """The allocation :func:`control_into` left to do (its code), into W.Tv, W.sat
    (and W.Tcmd for the prioritized allocation)."""
    if code == ALLOC_CONSTRAINED:
        Tq, act, _ = constrained(W.B, W.Fc, C.W, C.f_max, W.T0, C.qp_iter, C.qp_tol)
        for i in range(6):
            W.Tv[i, 0] = Tq[i]
            W.Tv[i, 1] = Tq[6 + i]
            W.sat[i] = act[i]
    elif code == ALLOC_PRIORITIZED:
        Tp, status = prioritized(W.B, W.Fc, 6)
        if status < 0:
            W.st[0] = status
        for i in range(12):
            W.Tcmd[i] = Tp[i]
        saturate_into(C, W.Tcmd, W.Tv, W.sat)


@numba.njit(**JIT)
def control_step_into(P, C, t, x, xi, W):
    """One whole controller sample into W (the kernel, then any allocation left)."""
    code = control_into(P, C, t, x, xi, W)
    if code != ALLOC_DONE:
        finish_allocation(C, W, code)


@numba.njit(**JIT)
def control_step(P, C, t, x, xi):
    """One controller sample (see `control_step_warm`), the pseudo-inverse started cold."""
    out = control_step_warm(P, C, t, x, xi, np.eye(6 + P.nq), np.zeros((6, 2)))
    return out[:8]


@numba.njit(**JIT)
def control_step_warm(P, C, t, x, xi, V, Tprev):
    """One controller sample (:func:`control_into` on a fresh workspace).

    ``V`` carries the right singular vectors of the previous sample's deformed B
    (warm start of the Jacobi pseudo-inverse, pipeline.sim.linalg), ``Tprev``
    the previous applied thrust (warm start of the constrained allocation).

    Returns
    -------
    Tcmd (12,) commanded T_xz, Tv (6, 2) saturated thrust, sat (6,), Fc (n,),
    B (n, 12) used, D (n,) observer estimate, Xc (n,), X (n,), V.
    """
    W = workspace(P.nq)
    W.V[:] = V
    W.Tv[:] = Tprev
    control_step_into(P, C, t, x, xi, W)
    return (W.Tcmd.copy(), W.Tv.copy(), W.sat.copy(), W.Fc.copy(), W.B.copy(), W.D.copy(),
            W.Xc.copy(), W.X.copy(), W.V.copy())


@numba.njit(**JIT)
def observer_init(P, C, x0):
    """Observer state at t = 0 with D(0) = 0: xi (3 (6 + nq),)."""
    n = 6 + P.nq
    xi = np.zeros(3 * n)
    nu = np.empty(n)
    Mnu = np.empty(n)
    if C.eso == 0:
        lm = np.empty(n)
        _lam_momentum_into(P, C, x0, nu, Mnu, lm)
        xi[:n] = -lm
    else:
        _nu_into(P, x0, nu)
        matvec_into(P.M, nu, Mnu)
        xi[:n] = Mnu  # momentum estimate starts at the measured momentum
    return xi




@kernel
def observer_update_into(P, C, x, xi, Ts, W):
    """Observer state after one sample, in place in xi, under the sample's W.B and W.Tv
    and the model forces W.Fo = model_forces(t, x, restoring=1) (computed by the caller:
    the loop hands them on to the first RK4 stage).

    - paper (Eq. 19-23): D = xi + Lambda M nu, xi_dot = -Lambda (F + B T + xi + Lambda M nu),
      explicit Euler: D_dot = Lambda (F_Tf - D), first order, bandwidth Lambda;
    - extended-state (ESO) on the generalised momentum p = M nu, with the fault
      modelled as a ramp (D, D_dot): p_hat_dot = F + B T + D_hat + l1 e,
      D_hat_dot = D_dot_hat + l2 e, D_dot_hat_dot = l3 e, e = p - p_hat; gains
      l = (3 w, 3 w^2, w^3) put all three poles at -w (bandwidth w), needs no
      acceleration; integrated by the exact zero-order-hold of the linear part
      approximated with 4 Euler substeps per sample for stability at w Ts < 1.
    """
    if C.observer == 0:
        return
    n = 6 + P.nq
    Fo = W.Fo
    F = W.Ft
    B = W.B
    Tv = W.Tv
    s = W.s
    for r in range(n):  # F + B T
        acc = 0.0
        for i in range(6):
            acc += B[r, i] * Tv[i, 0]
        for i in range(6):
            acc += B[r, 6 + i] * Tv[i, 1]
        F[r] = Fo[r] + acc
    if C.eso == 0:
        Lam = C.Lam
        _lam_momentum_into(P, C, x, W.nu, W.Mnu, s)
        for r in range(n):
            s[r] = F[r] + xi[r] + s[r]  # F + B T + xi + Lambda M nu
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += Lam[r, c] * s[c]
            xi[r] = xi[r] + Ts * -acc
        return
    p = W.Mnu
    _nu_into(P, x, W.nu)
    matvec_into(P.M, W.nu, p)
    L0, L1, L2 = C.eso_L[0], C.eso_L[1], C.eso_L[2]
    h = Ts / 4
    for _ in range(4):
        for r in range(n):
            e = p[r] - xi[r]
            ph = xi[r] + h * (F[r] + xi[n + r] + L0 * e)
            dh = xi[n + r] + h * (xi[2 * n + r] + L1 * e)
            ddh = xi[2 * n + r] + h * (L2 * e)
            xi[r], xi[n + r], xi[2 * n + r] = ph, dh, ddh


@kernel
def observer_kernel(P, C, t, x, xi, Ts, W):
    """The model forces at (t, x), then :func:`observer_update_into`; compiled once
    without reference counting."""
    if C.observer != 0:
        model_forces_into(P, t, x, 1, W.Fo, W)
    observer_update_into(P, C, x, xi, Ts, W)


@numba.njit(**JIT)
def observer_update(P, C, t, x, xi, B, Tv, Ts):
    """Observer state after one sample (:func:`observer_update_into` on a copy of xi)."""
    W = workspace(P.nq)
    W.B[:] = B
    W.Tv[:] = Tv
    out = xi.copy()
    observer_kernel(P, C, t, x, out, Ts, W)
    return out


@inline
def faults_into(P, x, B, Tv, W, ftf, fse, act, eps):
    """Theoretical thrust fault F_Tf = actual - B T_sat into ftf, the servo-elastic
    correction (thrust wrench without deformation minus with) into fse, the actual
    wrench into act (all (6 + nq,)) and the lateral slopes eps_i into eps (6,).
    Uses the plant's scratch W.wt, W.Qt (free between samples) and W.zq (zeros)."""
    nq = P.nq
    wt, Qt = W.wt, W.Qt
    thrust_into(P, x, 13, Tv, P.thrust_model, wt, Qt, eps)
    for a in range(6):
        act[a] = wt[a]
    for j in range(nq):
        act[6 + j] = Qt[j]
    thrust_into(P, W.zq, 0, Tv, PAPER, wt, Qt, W.eps)  # undeformed (q = 0)
    for r in range(6 + nq):
        und = wt[r] if r < 6 else Qt[r - 6]
        acc = 0.0
        for i in range(6):
            acc += B[r, i] * Tv[i, 0] + B[r, 6 + i] * Tv[i, 1]
        ftf[r] = act[r] - acc
        fse[r] = und - act[r]


@numba.njit(**JIT)
def faults(P, x, B, Tv):
    """Theoretical thrust fault F_Tf = actual - B T_sat, the servo-elastic correction
    (thrust wrench without deformation minus with), the actual wrench (all (6 + nq,))
    and the lateral slopes eps_i (6,)."""
    n = 6 + P.nq
    ftf, fse, act, eps = np.empty(n), np.empty(n), np.empty(n), np.empty(6)
    faults_into(P, x, B, Tv, workspace(P.nq), ftf, fse, act, eps)
    return ftf, fse, act, eps
