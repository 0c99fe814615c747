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
from .linalg import matvec, pinv_jacobi
from .plant import PAPER, model_forces, mount_motion, thrust_wrench
from .rigid import cross, euler_rate_matrix, euler_rate_matrix_dot, quat_to_euler, quat_to_R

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


@numba.njit(cache=True)
def reference(C, t, n):
    """X_c, X_c_dot, X_c_ddot (n,) at time t."""
    Xc = np.zeros(n)
    Xd = np.zeros(n)
    Xa = np.zeros(n)
    if C.guided == 1:
        k = min(int(t / C.g_Ts + 0.5), C.G.shape[0] - 1)
        g = C.G[k]
        Xc[:3] = g[0:3]
        Xd[:3] = g[3:6]
        Xa[:3] = g[6:9]
        Xc[5], Xd[5], Xa[5] = g[9], g[10], g[11]
        return Xc, Xd, Xa
    Xc[:3] = C.p0 + C.v_ref * t
    Xc[5] = C.psi_ref
    Xd[:3] = C.v_ref
    return Xc, Xd, Xa


@numba.njit(cache=True)
def allocation_matrix(P, q, deformed):
    """B ((6 + nq) x 12): rows [Fx Fy Fz L M N Q...], columns [T1x..T6x, T1z..T6z]."""
    nq = P.nq
    B = np.zeros((6 + nq, 12))
    if deformed == 1:
        d, s = mount_motion(P, q)
    else:
        d, s = np.zeros((6, 3)), np.zeros((6, 3))
    for i in range(6):
        ce = math.cos(s[i, 1]) if deformed == 1 else 1.0
        r = P.r_m[i] + d[i]
        B[0, i] = ce
        B[2, 6 + i] = 1.0
        B[3, 6 + i] = r[1]
        B[4, i] = r[2] * ce
        B[4, 6 + i] = -r[0]
        B[5, i] = -r[1] * ce
        for j in range(nq):
            B[6 + j, i] = P.phi_m[i, 0, j] * ce
            B[6 + j, 6 + i] = P.phi_m[i, 2, j]
    return B


@numba.njit(cache=True)
def scheduled_gains(C, speed):
    """(K, z_trim, T_trim) of the LQR schedule at ``speed`` (linear in speed, clamped)."""
    sp = C.lqr_speeds
    ns = sp.size
    if ns == 1 or speed <= sp[0]:
        return C.Klqr[0], C.z_trim[0].copy(), C.T_trim[0]
    if speed >= sp[ns - 1]:
        return C.Klqr[ns - 1], C.z_trim[ns - 1].copy(), C.T_trim[ns - 1]
    j = 0
    while sp[j + 1] < speed:
        j += 1
    a = (speed - sp[j]) / (sp[j + 1] - sp[j])
    return ((1 - a) * C.Klqr[j] + a * C.Klqr[j + 1], (1 - a) * C.z_trim[j] + a * C.z_trim[j + 1],
            (1 - a) * C.T_trim[j] + a * C.T_trim[j + 1])


@numba.njit(cache=True)
def measured(P, x):
    """X (6 + nq), X_dot, Theta and the Euler-rate matrix of the plant state."""
    nq = P.nq
    R = quat_to_R(x[3:7])
    th = quat_to_euler(x[3:7])
    T = euler_rate_matrix(th[0], th[1])
    X = np.empty(6 + nq)
    Xd = np.empty(6 + nq)
    X[:3] = x[:3]
    X[3:6] = th
    X[6:] = x[13:13 + nq]
    Xd[:3] = R @ x[7:10]
    Xd[3:6] = T @ x[10:13]
    Xd[6:] = x[13 + nq:13 + 2 * nq]
    return X, Xd, R, T


@numba.njit(cache=True)
def saturate(C, Tvec):
    """(6, 2) [T_x, T_z] from T_xz (12,), clipped to f_max keeping mu; flags (6,)."""
    Tv = np.empty((6, 2))
    sat = np.zeros(6)
    for i in range(6):
        tx, tz = Tvec[i], Tvec[6 + i]
        f = math.hypot(tx, tz)
        Tv[i, 0], Tv[i, 1] = tx, tz
        if f > C.f_max:
            Tv[i, 0], Tv[i, 1] = tx * C.f_max / f, tz * C.f_max / f
            sat[i] = 1.0
        elif f < C.f_min:
            mu = math.atan2(tz, tx)
            Tv[i, 0], Tv[i, 1] = C.f_min * math.cos(mu), C.f_min * math.sin(mu)
            sat[i] = 1.0
    return Tv, sat


@numba.njit(cache=True)
def control_step(P, C, t, x, xi):
    """One controller sample (see `control_step_warm`), the pseudo-inverse started cold."""
    out = control_step_warm(P, C, t, x, xi, np.eye(6 + P.nq), np.zeros((6, 2)))
    return out[:8]


@numba.njit(cache=True)
def control_step_warm(P, C, t, x, xi, V, Tprev):
    """One controller sample.

    ``V`` carries the right singular vectors of the previous sample's deformed B
    (warm start of the Jacobi pseudo-inverse, pipeline.sim.linalg), ``Tprev``
    the previous applied thrust (warm start of the constrained allocation).

    Returns
    -------
    Tcmd (12,) commanded T_xz, Tv (6, 2) saturated thrust, sat (6,), Fc (n,),
    B (n, 12) used, D (n,) observer estimate, Xc (n,), X (n,), V.
    """
    n = 6 + P.nq
    X, Xd, R, _ = measured(P, x)
    Xc, Xcd, Xca = reference(C, t, n)
    D = observer_estimate(P, C, x, xi)
    B = allocation_matrix(P, x[13:13 + P.nq], C.deformed)
    if C.mode == 0:
        Tv = C.trim_Tv.copy()
        Tcmd = np.concatenate((Tv[:, 0], Tv[:, 1]))
        Tv, sat = saturate(C, Tcmd)
        return Tcmd, Tv, sat, np.zeros(n), B, D, Xc, X, V
    if C.mode == 2:
        nq = P.nq
        z = np.concatenate((X, x[7:13], x[13 + nq:13 + 2 * nq]))
        Kl, zr, Tt = scheduled_gains(C, math.hypot(Xcd[0], Xcd[1]))
        zr[:3] = Xc[:3]
        if C.guided == 1:  # the virtual vehicle's heading, surge speed and yaw rate
            zr[5] = Xc[5]
            cg, sg = math.cos(Xc[5]), math.sin(Xc[5])
            zr[6 + nq] = cg * Xcd[0] + sg * Xcd[1]
            zr[7 + nq] = -sg * Xcd[0] + cg * Xcd[1]
            zr[11 + nq] = Xcd[5]
        e = zr - z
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
        worst = 0.0
        for i in range(e.size):
            worst = max(worst, abs(e[i]) / C.e_clip[i])
        if worst > 1.0:
            e = e / worst
        Tl = Tt + Kl @ e
        Fc = np.zeros(n)
        for r in range(n):
            acc = 0.0
            for i in range(12):
                acc += B[r, i] * Tl[i]
            Fc[r] = acc - D[r]
    else:
        Xe = Xc - X
        Xe[5] = (Xe[5] + math.pi) % (2 * math.pi) - math.pi
        Xed = Xcd - Xd
        a = Xca + C.KP * Xe + C.KD * Xed
        om = x[10:13]
        v = x[7:10]
        Tdot = euler_rate_matrix_dot(X[3], X[4], Xd[3], Xd[4])
        nud = np.empty(n)
        nud[:3] = R.T @ a[:3] - cross(om, v)
        rhs3 = a[3:6] - Tdot @ om
        sph, cph = math.sin(X[3]), math.cos(X[3])
        sth, cth = math.sin(X[4]), math.cos(X[4])
        nud[3] = rhs3[0] - sth * rhs3[2]                       # T^-1 (Theta_ddot - T_dot omega)
        nud[4] = cph * rhs3[1] + sph * cth * rhs3[2]
        nud[5] = -sph * rhs3[1] + cph * cth * rhs3[2]
        nud[6:] = a[6:]
        U = matvec(P.M, nud)
        Fcom = model_forces(P, t, x, C.restoring)
        Fc = U - Fcom - D
    if C.alloc == PRIORITIZED:
        Tcmd = prioritized(B, Fc, 6)
    else:
        if C.deformed == 0:
            Binv = C.B0_pinv
        else:
            Binv, V, _ = pinv_jacobi(B, V)
        Tcmd = matvec(Binv, Fc)
    if C.alloc == CONSTRAINED and not within_limits(Tcmd, C.f_max):
        T0 = np.concatenate((Tprev[:, 0], Tprev[:, 1]))
        Tq, act, _ = constrained(B, Fc, C.W, C.f_max, T0, C.qp_iter, C.qp_tol)
        Tv = np.empty((6, 2))
        Tv[:, 0] = Tq[:6]
        Tv[:, 1] = Tq[6:]
        return Tcmd, Tv, act, Fc, B, D, Xc, X, V
    Tv, sat = saturate(C, Tcmd)
    return Tcmd, Tv, sat, Fc, B, D, Xc, X, V


@numba.njit(cache=True)
def _nu(P, x):
    n = 6 + P.nq
    nu = np.empty(n)
    nu[:6] = x[7:13]
    nu[6:] = x[13 + P.nq:13 + 2 * P.nq]
    return nu


@numba.njit(cache=True)
def observer_init(P, C, x0):
    """Observer state at t = 0 with D(0) = 0: xi (3 (6 + nq),)."""
    n = 6 + P.nq
    xi = np.zeros(3 * n)
    if C.eso == 0:
        xi[:n] = -(C.Lam @ (P.M @ _nu(P, x0)))
    else:
        xi[:n] = P.M @ _nu(P, x0)  # momentum estimate starts at the measured momentum
    return xi


@numba.njit(cache=True)
def observer_estimate(P, C, x, xi):
    """D from the observer state (zero when the observer is off)."""
    n = 6 + P.nq
    if C.observer == 0:
        return np.zeros(n)
    if C.eso == 0:
        return xi[:n] + C.Lam @ (P.M @ _nu(P, x))
    return xi[n:2 * n].copy()


@numba.njit(cache=True)
def observer_update(P, C, t, x, xi, B, Tv, Ts):
    """Observer state after one sample.

    - paper (Eq. 19-23): D = xi + Lambda M nu, xi_dot = -Lambda (F + B T + xi + Lambda M nu),
      explicit Euler: D_dot = Lambda (F_Tf - D), first order, bandwidth Lambda;
    - extended-state (ESO) on the generalised momentum p = M nu, with the fault
      modelled as a ramp (D, D_dot): p_hat_dot = F + B T + D_hat + l1 e,
      D_hat_dot = D_dot_hat + l2 e, D_dot_hat_dot = l3 e, e = p - p_hat; gains
      l = (3 w, 3 w^2, w^3) put all three poles at -w (bandwidth w), needs no
      acceleration; integrated by the exact zero-order-hold of the linear part
      approximated with 4 Euler substeps per sample for stability at w Ts < 1.
    """
    n = 6 + P.nq
    if C.observer == 0:
        return xi
    Tvec = np.concatenate((Tv[:, 0], Tv[:, 1]))
    F = model_forces(P, t, x, 1) + B @ Tvec
    if C.eso == 0:
        dxi = -(C.Lam @ (F + xi[:n] + C.Lam @ (P.M @ _nu(P, x))))
        out = xi.copy()
        out[:n] = xi[:n] + Ts * dxi
        return out
    p = P.M @ _nu(P, x)
    out = xi.copy()
    h = Ts / 4
    for _ in range(4):
        e = p - out[:n]
        ph = out[:n] + h * (F + out[n:2 * n] + C.eso_L[0] * e)
        dh = out[n:2 * n] + h * (out[2 * n:] + C.eso_L[1] * e)
        ddh = out[2 * n:] + h * (C.eso_L[2] * e)
        out[:n], out[n:2 * n], out[2 * n:] = ph, dh, ddh
    return out


@numba.njit(cache=True)
def faults(P, x, B, Tv):
    """Theoretical thrust fault F_Tf = actual - B T_sat, the servo-elastic correction
    (thrust wrench without deformation minus with), the actual wrench (all (6 + nq,))
    and the lateral slopes eps_i (6,)."""
    n = 6 + P.nq
    q = x[13:13 + P.nq]
    w, Q, eps = thrust_wrench(P, q, Tv, P.thrust_model)
    act = np.empty(n)
    act[:6] = w
    act[6:] = Q
    w0, Q0, _ = thrust_wrench(P, np.zeros(P.nq), Tv, PAPER)
    und = np.empty(n)
    und[:6] = w0
    und[6:] = Q0
    exp = np.zeros(n)
    for r in range(n):
        acc = 0.0
        for i in range(6):
            acc += B[r, i] * Tv[i, 0] + B[r, 6 + i] * Tv[i, 1]
        exp[r] = acc
    return act - exp, und - act, act, eps
