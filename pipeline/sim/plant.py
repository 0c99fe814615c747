"""The flexible airship plant (MODEL.md §3, paper Eq. 8, 14).

    M_sys [nu_dot; q_ddot] = F_S + F_I + F_G + F_B + F_A + F_T

State x = [p (3, inertial, m), quat (4, [w x y z]), nu = [v, omega] (6, body,
m/s, rad/s), q (nq), q_dot (nq)]. All forces are evaluated inside the
right-hand side from the current state and the zero-order-held thrust, so
every integrator stage sees current aerodynamics, thrust and deformation.

- M_sys = [[M_RB + M_A, M_re], [M_re^T, M_ee]], constant; its inverse is
  precomputed.
- F_I by Kirchhoff's equations with the momentum of M_RB and M_re (the
  rigid-body Coriolis/centripetal terms, MODEL.md §3, plus their rigid-elastic
  counterparts so the kinetic energy of M_RB and M_re is conserved); the
  added-mass Coriolis is not added, because the FSI tables already hold the
  Munk moment.
- F_G, F_B: weight at the CG and buoyancy at the centre of volume; their
  generalised forces Q_G = g e_b . Gamma_t (mass distribution) and
  Q_B = -B e_b . phi_vol (displaced-volume distribution); the moments of
  weight and buoyancy on the deformed distributions, (Gamma_t q) x (g e_b)
  and -(phi_vol q) x (B e_b), keep the model conservative.
- F_A: coefficients from the compiled table look-up at the air-relative
  (V, alpha, beta); the resultant acts at the centre of pressure on the hull
  axis, whose mode shapes give Q_A.
- F_T: thrust in each mount's vectoring plane T_i = [f cos mu, 0, f sin mu];
  ``paper`` model (Eq. 5-7): x scaled by cos eps_i, y dropped, eps_i the
  lateral slope at the mount; ``full``: the mount rotated by both bending
  slopes. Moments about the deformed mount r_i + d_i, Q_T = Phi_i^T R_i T_i.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from ..fit.aero_table import search_left, trilinear6
from .rigid import quat_to_R, quat_to_R_into
from .work import JIT, inline, kernel, workspace

Plant = namedtuple("Plant", [
    "nq", "M", "Minv", "m", "rG", "I0", "Mre", "Ma_cor", "W", "Bf", "g",
    "K", "C", "grav_f", "buoy_f",
    "aero_on", "rho", "S", "l", "Vax", "Aax", "Bax", "table",
    "st_x", "phi_st",
    "r_m", "phi_m", "slope_m", "thrust_model",
    "wind_t", "wind_v", "F_fault", "fault_w",
])
"""Plant parameters, SI, body frame (see :func:`pipeline.sim.model.build_plant`).

nq: modal coordinates; M, Minv: (6+nq)^2 system mass matrix and inverse;
m (kg), rG (3, m), I0 (3,3, kg m^2), Mre (6, nq); Ma_cor (6, 6): added mass
whose Coriolis terms are included (zero by default, MODEL.md §3; M_A in the
energy test); W, Bf: weight and buoyancy, N;
g (m/s^2); K, C (nq, nq); grav_f, buoy_f (3, nq): mass-weighted shape sum
(kg^0.5) and volume-weighted mean shape (kg^-0.5); aero_on (0/1); rho
(kg/m^3), S (m^2), l (m); Vax, Aax, Bax, table: the tabulated coefficients
(V m/s, alpha rad, beta rad, (nV, na, nb, 6)); st_x (ns,), phi_st (ns, 3, nq):
axis shapes at stations; r_m (6, 3) mounts; phi_m, slope_m (6, 3, nq): shapes
and their x-slopes at the mounts; thrust_model 0 paper, 1 full;
wind_t (nw,), wind_v (nw, 3): inertial wind, m/s, linear in time;
F_fault (6 + nq,), fault_w (rad/s): an injected generalised force
F_fault cos(fault_w t) (an actuator fault for observer studies; zero by default).
"""

PAPER, FULL = 0, 1


@inline
def _wind(P, t):
    """Inertial wind velocity at time t (m/s) as a 3-tuple: linear between samples, held outside."""
    wt = P.wind_t
    wv = P.wind_v
    n = wt.size
    if n == 0:
        return 0.0, 0.0, 0.0
    if t <= wt[0]:
        return wv[0, 0], wv[0, 1], wv[0, 2]
    if t >= wt[n - 1]:
        return wv[n - 1, 0], wv[n - 1, 1], wv[n - 1, 2]
    # the interval wt[i] < t <= wt[i + 1] (np.searchsorted's, side left): guessed from a
    # uniform spacing (the wind series is sampled at Ts), searched when the guess fails
    i = min(n - 2, max(0, int((t - wt[0]) / (wt[n - 1] - wt[0]) * (n - 1))))
    if i > 0 and wt[i] >= t:
        i -= 1
    elif wt[i + 1] < t:
        i += 1
    if not (wt[i] < t <= wt[i + 1]):
        i = search_left(wt, t) - 1
    f = (t - wt[i]) / (wt[i + 1] - wt[i])
    return (wv[i, 0] * (1 - f) + wv[i + 1, 0] * f, wv[i, 1] * (1 - f) + wv[i + 1, 1] * f,
            wv[i, 2] * (1 - f) + wv[i + 1, 2] * f)






@inline
def _modal_sum(A, i, a, q, qo, nq):
    """sum_j A[i, a, j] q[qo + j]: a mount's displacement or slope component."""
    acc = 0.0
    for j in range(nq):
        acc += A[i, a, j] * q[qo + j]
    return acc


@inline
def thrust_into(P, q, qo, Tv, model, w, Q, eps):
    """Thrust wrench into w (6,), generalised force into Q (nq,), lateral slopes into eps (6,).

    ``q[qo:qo + nq]`` are the modal coordinates (qo = 13 for a plant state); see
    :func:`thrust_wrench`.
    """
    nq = P.nq
    phi_m = P.phi_m
    slope_m = P.slope_m
    r_m = P.r_m
    for a in range(6):
        w[a] = 0.0
    for j in range(nq):
        Q[j] = 0.0
    for i in range(6):
        s1 = _modal_sum(slope_m, i, 1, q, qo, nq)
        eps[i] = s1
        tx, tz = Tv[i, 0], Tv[i, 1]
        if model == PAPER:
            F0, F1, F2 = math.cos(s1) * tx, 0.0, tz
        else:  # the mount rotated by both bending slopes: Rodrigues of [0, -s_z, s_y]
            s2 = _modal_sum(slope_m, i, 2, q, qo, nq)
            th0, th1, th2 = 0.0, -s2, s1
            ang = math.sqrt(th0 ** 2 + th1 ** 2 + th2 ** 2)
            if ang < 1e-12:
                F0 = tx + th1 * tz
                F1 = th2 * tx - th0 * tz
                F2 = -th1 * tx + tz
            else:
                k0, k1, k2 = th0 / ang, th1 / ang, th2 / ang
                sa, ca = math.sin(ang), 1 - math.cos(ang)
                # R = I + sin(a) K + (1 - cos(a)) K K, K = [k]x; columns 0 and 2
                r00 = 1.0 + sa * 0.0 + ca * (-k2 * k2 - k1 * k1)
                r10 = 0.0 + sa * k2 + ca * (k0 * k1)
                r20 = 0.0 + sa * -k1 + ca * (k0 * k2)
                r02 = 0.0 + sa * k1 + ca * (k0 * k2)
                r12 = 0.0 + sa * -k0 + ca * (k1 * k2)
                r22 = 1.0 + sa * 0.0 + ca * (-k1 * k1 - k0 * k0)
                F0 = r00 * tx + r02 * tz
                F1 = r10 * tx + r12 * tz
                F2 = r20 * tx + r22 * tz
        rx = r_m[i, 0] + _modal_sum(phi_m, i, 0, q, qo, nq)
        ry = r_m[i, 1] + _modal_sum(phi_m, i, 1, q, qo, nq)
        rz = r_m[i, 2] + _modal_sum(phi_m, i, 2, q, qo, nq)
        w[0] += F0
        w[1] += F1
        w[2] += F2
        w[3] += ry * F2 - rz * F1
        w[4] += rz * F0 - rx * F2
        w[5] += rx * F1 - ry * F0
        for j in range(nq):
            Q[j] += F0 * phi_m[i, 0, j] + F1 * phi_m[i, 1, j] + F2 * phi_m[i, 2, j]


@numba.njit(**JIT)
def thrust_wrench(P, q, Tv, model):
    """Body wrench (6,) and generalised force (nq,) of the mount-plane thrusts.

    Parameters
    ----------
    Tv : (6, 2) float
        Per propeller [T_x, T_z] in its vectoring plane, N (after saturation).
    model : int
        PAPER or FULL thrust model.

    Returns
    -------
    wrench (6,), Q (nq,), eps (6,) lateral slope at each mount (rad).
    """
    w = np.zeros(6)
    Q = np.zeros(P.nq)
    eps = np.empty(6)
    thrust_into(P, q, 0, Tv, model, w, Q, eps)
    return w, Q, eps


@inline
def aero_into(P, v0, v1, v2, R, t, c, w, Q):
    """Aerodynamic wrench into w (6,), generalised force into Q (nq,) at body velocity
    (v0, v1, v2) and attitude R; returns (V, alpha, beta, x_cp). c (6,): scratch."""
    nq = P.nq
    for a in range(6):
        w[a] = 0.0
    for j in range(nq):
        Q[j] = 0.0
    if P.aero_on == 0:
        return 0.0, 0.0, 0.0, 0.0
    if P.wind_t.size:
        wi0, wi1, wi2 = _wind(P, t)
        v0 -= R[0, 0] * wi0 + R[1, 0] * wi1 + R[2, 0] * wi2
        v1 -= R[0, 1] * wi0 + R[1, 1] * wi1 + R[2, 1] * wi2
        v2 -= R[0, 2] * wi0 + R[1, 2] * wi1 + R[2, 2] * wi2
    V = math.sqrt(v0 ** 2 + v1 ** 2 + v2 ** 2)
    if V < 1e-6:
        return 0.0, 0.0, 0.0, 0.0
    alpha = math.atan2(v2, v0)
    beta = math.asin(min(1.0, max(-1.0, v1 / V)))
    trilinear6(P.Vax, P.Aax, P.Bax, P.table, V, alpha, beta, c)
    qd = 0.5 * P.rho * V * V
    S = P.S
    w[0], w[1], w[2] = qd * S * c[0], qd * S * c[1], qd * S * c[2]
    ql = qd * S * P.l
    w[3], w[4], w[5] = ql * c[3], ql * c[4], ql * c[5]
    den = w[1] ** 2 + w[2] ** 2
    xcp = 0.0
    if den > 1e-12:
        xcp = (-w[4] * w[2] + w[5] * w[1]) / den
    st_x = P.st_x
    phi_st = P.phi_st
    xcp = min(st_x[-1], max(st_x[0], xcp))
    k = min(st_x.size - 2, max(0, search_left(st_x, xcp) - 1))
    ds = st_x[k + 1] - st_x[k]
    f = (xcp - st_x[k]) / ds if ds > 0.0 else 0.0
    for j in range(nq):
        acc = 0.0
        for a in range(3):
            acc += w[a] * (phi_st[k, a, j] * (1 - f) + phi_st[k + 1, a, j] * f)
        Q[j] = acc
    return V, alpha, beta, xcp


@numba.njit(**JIT)
def aero_loads(P, v, R, t):
    """Aerodynamic wrench (6,), generalised force (nq,) and (V, alpha, beta, x_cp)."""
    w = np.zeros(6)
    Q = np.zeros(P.nq)
    c = np.empty(6)
    V, alpha, beta, xcp = aero_into(P, v[0], v[1], v[2], R, t, c, w, Q)
    return w, Q, np.array([V, alpha, beta, xcp])


@inline
def _cross_add(out, o, a0, a1, a2, b0, b1, b2, sign):
    """out[o:o+3] += sign * (a x b)."""
    out[o] += sign * (a1 * b2 - a2 * b1)
    out[o + 1] += sign * (a2 * b0 - a0 * b2)
    out[o + 2] += sign * (a0 * b1 - a1 * b0)


@inline
def model_forces_into(P, t, x, restoring, F, W):
    """F_S + F_I + F_G + F_B + F_A into F (6 + nq,); see :func:`model_forces`.
    Uses W.R (left holding R_BI of x), W.c6, W.wa, W.Qa."""
    nq = P.nq
    R = W.R
    wa = W.wa
    Qa = W.Qa
    I0 = P.I0
    Mre = P.Mre
    Ma_cor = P.Ma_cor
    grav_f = P.grav_f
    buoy_f = P.buoy_f
    m = P.m
    g = P.g
    Bf = P.Bf
    quat_to_R_into(x, 3, R)
    v0, v1, v2 = x[7], x[8], x[9]
    o0, o1, o2 = x[10], x[11], x[12]
    e0, e1, e2 = R[2, 0], R[2, 1], R[2, 2]  # R^T e_z: inertial down, body frame
    for r in range(6 + nq):
        F[r] = 0.0
    # Kirchhoff: momentum of M_RB, M_re (and M_A when its Coriolis terms are on)
    g0, g1, g2 = P.rG[0], P.rG[1], P.rG[2]
    wr0, wr1, wr2 = o1 * g2 - o2 * g1, o2 * g0 - o0 * g2, o0 * g1 - o1 * g0  # omega x rG
    vr0, vr1, vr2 = g1 * v2 - g2 * v1, g2 * v0 - g0 * v2, g0 * v1 - g1 * v0  # rG x v
    p0, p1, p2 = m * (v0 + wr0), m * (v1 + wr1), m * (v2 + wr2)
    h0, h1, h2 = m * vr0, m * vr1, m * vr2
    for c in range(3):
        h0 += I0[0, c] * x[10 + c]
        h1 += I0[1, c] * x[10 + c]
        h2 += I0[2, c] * x[10 + c]
    for j in range(nq):
        qdj = x[13 + nq + j]
        p0 += Mre[0, j] * qdj
        p1 += Mre[1, j] * qdj
        p2 += Mre[2, j] * qdj
        h0 += Mre[3, j] * qdj
        h1 += Mre[4, j] * qdj
        h2 += Mre[5, j] * qdj
    for c in range(6):
        xc = x[7 + c]
        p0 += Ma_cor[0, c] * xc
        p1 += Ma_cor[1, c] * xc
        p2 += Ma_cor[2, c] * xc
        h0 += Ma_cor[3, c] * xc
        h1 += Ma_cor[4, c] * xc
        h2 += Ma_cor[5, c] * xc
    _cross_add(F, 0, o0, o1, o2, p0, p1, p2, -1.0)
    _cross_add(F, 3, o0, o1, o2, h0, h1, h2, -1.0)
    _cross_add(F, 3, v0, v1, v2, p0, p1, p2, -1.0)
    # gravity and buoyancy: net force, modal loads, and (restoring) their moments
    net = P.W - Bf
    F[0] += net * e0
    F[1] += net * e1
    F[2] += net * e2
    for j in range(nq):
        F[6 + j] += (g * (e0 * grav_f[0, j] + e1 * grav_f[1, j] + e2 * grav_f[2, j])
                     - Bf * (e0 * buoy_f[0, j] + e1 * buoy_f[1, j] + e2 * buoy_f[2, j]))
    if restoring == 1:
        K = P.K
        C = P.C
        ga0, ga1, ga2 = m * g0, m * g1, m * g2
        bb0, bb1, bb2 = 0.0, 0.0, 0.0
        for j in range(nq):
            qj = x[13 + j]
            ga0 += grav_f[0, j] * qj
            ga1 += grav_f[1, j] * qj
            ga2 += grav_f[2, j] * qj
            bb0 += buoy_f[0, j] * qj
            bb1 += buoy_f[1, j] * qj
            bb2 += buoy_f[2, j] * qj
        _cross_add(F, 3, ga0, ga1, ga2, g * e0, g * e1, g * e2, 1.0)
        _cross_add(F, 3, bb0, bb1, bb2, Bf * e0, Bf * e1, Bf * e2, -1.0)
        for j in range(nq):
            acc = 0.0
            for c in range(nq):
                acc += K[j, c] * x[13 + c] + C[j, c] * x[13 + nq + c]
            F[6 + j] -= acc
    # aerodynamics
    aero_into(P, v0, v1, v2, R, t, W.c6, wa, Qa)
    for a in range(6):
        F[a] += wa[a]
    for j in range(nq):
        F[6 + j] += Qa[j]


@numba.njit(**JIT)
def model_forces(P, t, x, restoring):
    """F_S + F_I + F_G + F_B + F_A, the (6 + nq,) generalised force without thrust.

    ``restoring`` = 0 leaves out F_S and the (pendulum) moment of F_G + F_B,
    keeping the net weight-minus-buoyancy force and the modal loads Q_G + Q_B:
    the controller's model under the ``keep_restoring`` feedforward policy;
    1 includes everything (the plant, and the ``paper`` policy).
    """
    F = np.zeros(6 + P.nq)
    _model_forces_kernel(P, t, x, restoring, F, workspace(P.nq))
    return F


@kernel
def _model_forces_kernel(P, t, x, restoring, F, W):
    model_forces_into(P, t, x, restoring, F, W)


@kernel
def rhs_into(P, t, x, Tv, dx, W):
    """dx/dt of the plant under the held mount-plane thrust Tv (6, 2), into dx."""
    model_forces_into(P, t, x, 1, W.F, W)  # leaves R_BI of x in W.R
    _rhs_tail(P, t, x, Tv, dx, W)


@inline
def _rhs_tail(P, t, x, Tv, dx, W):
    """The rest of :func:`rhs_into` once W.F holds model_forces(t, x) and W.R the
    attitude of x: thrust, injected fault, accelerations, kinematics."""
    nq = P.nq
    n = 6 + nq
    F = W.F
    acc = W.acc
    wt = W.wt
    Qt = W.Qt
    R = W.R
    Minv = P.Minv
    F_fault = P.F_fault
    thrust_into(P, x, 13, Tv, P.thrust_model, wt, Qt, W.eps)
    for a in range(6):
        F[a] += wt[a]
    for j in range(nq):
        F[6 + j] += Qt[j]
    if P.fault_w == 0.0:
        for r in range(n):
            F[r] += F_fault[r]
    else:
        cw = math.cos(P.fault_w * t)
        for r in range(n):
            F[r] += F_fault[r] * cw
    for r in range(n):
        s = 0.0
        for c in range(n):
            s += Minv[r, c] * F[c]
        acc[r] = s
    v0, v1, v2 = x[7], x[8], x[9]
    for a in range(3):
        dx[a] = R[a, 0] * v0 + R[a, 1] * v1 + R[a, 2] * v2
    q0, q1, q2, q3 = x[3], x[4], x[5], x[6]
    w0, w1, w2 = x[10], x[11], x[12]
    dx[3] = 0.5 * (-q1 * w0 - q2 * w1 - q3 * w2)
    dx[4] = 0.5 * (q0 * w0 + q2 * w2 - q3 * w1)
    dx[5] = 0.5 * (q0 * w1 - q1 * w2 + q3 * w0)
    dx[6] = 0.5 * (q0 * w2 + q1 * w1 - q2 * w0)
    for r in range(6):
        dx[7 + r] = acc[r]
    for j in range(nq):
        dx[13 + j] = x[13 + nq + j]
        dx[13 + nq + j] = acc[6 + j]


@numba.njit(**JIT)
def rhs(P, t, x, Tv):
    """dx/dt of the plant under the held mount-plane thrust Tv (6, 2)."""
    dx = np.empty_like(x)
    rhs_into(P, t, x, Tv, dx, workspace(P.nq))
    return dx




@inline
def rk4_body(P, t, x, Tv, h, W, f0):
    """One classical Runge-Kutta step of size h (s) of x in place; the quaternion
    renormalised. Uses W.k (4, nx), W.xs and what rhs_into uses. ``f0`` 1: W.Fo
    already holds model_forces(t, x) (the loop computed them for the observer), and
    the first stage uses them instead of computing them again (the same numbers).

    The right-hand side is inlined once, in the stage loop (one copy of its code for
    the four stages; :func:`rhs_into` is the same code as a call)."""
    nx = x.size
    k = W.k
    xs = W.xs
    F = W.F
    h2 = h / 2
    for i in range(nx):
        xs[i] = x[i]
    for st in range(4):  # one right-hand side, four stages
        ts = t + (0.0 if st == 0 else (h if st == 3 else h2))
        if st == 0 and f0 == 1:
            Fo = W.Fo
            for r in range(F.size):
                F[r] = Fo[r]
            quat_to_R_into(xs, 3, W.R)
        else:
            model_forces_into(P, ts, xs, 1, F, W)  # leaves R_BI of xs in W.R
        _rhs_tail(P, ts, xs, Tv, k[st], W)
        if st < 3:
            hs = h if st == 2 else h2
            for i in range(nx):
                xs[i] = x[i] + hs * k[st, i]
    h6 = h / 6
    for i in range(nx):
        x[i] = x[i] + h6 * (k[0, i] + 2 * k[1, i] + 2 * k[2, i] + k[3, i])
    qn = math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)
    if qn > 0.0:  # else the state is degenerate (zero or NaN): the loop's check stops it
        for i in range(3, 7):
            x[i] /= qn


@kernel
def rk4_into(P, t, x, Tv, h, W, f0):
    """:func:`rk4_body` as a compiled call (the public :func:`rk4_step`)."""
    rk4_body(P, t, x, Tv, h, W, f0)


@numba.njit(**JIT)
def rk4_step(P, t, x, Tv, h):
    """One classical Runge-Kutta step of size h (s); the quaternion renormalised."""
    xn = x.copy()
    rk4_into(P, t, xn, Tv, h, workspace(P.nq), 0)
    return xn




@numba.njit(**JIT)
def energy(P, x):
    """Kinetic (1/2 nu^T M_sys nu) + elastic + gravity/buoyancy potential energy, J.

    Conserved by the plant with thrust, aerodynamics and damping off when the
    added-mass Coriolis terms are included (``Ma_cor = M_A``): a physics check
    of the right-hand side.
    """
    nq = P.nq
    R = quat_to_R(x[3:7])
    nu = x[7:13 + 2 * nq][: 6 + nq].copy()
    nu[6:] = x[13 + nq:13 + 2 * nq]
    T = 0.5 * nu @ (P.M @ nu)
    q = x[13:13 + nq]
    Ue = 0.5 * q @ (P.K @ q)
    a = P.m * P.rG + P.grav_f @ q
    b = P.buoy_f @ q
    zg = x[2] * P.m + (R @ a)[2]
    zb = x[2] + (R @ b)[2]
    return T + Ue - P.g * zg + P.Bf * zb
