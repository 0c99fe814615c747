"""The generalised forces of the flexible airship, one kernel per term (MODEL.md §3).

    M_sys [nu_dot; q_ddot] = F_S + F_I + F_G + F_B + F_A + F_T        (paper Eq. 8, 14)

Each term adds itself into F (6 + nq: body force, body moment about the origin,
modal forces) for the state x (pipeline.sim.parts) and is evaluated inside the
right-hand side, so every integrator stage sees the current aerodynamics, thrust
and deformation:

- :func:`inertial_into` F_I (Kirchhoff's equations with the momentum of M_RB, M_re);
- :func:`gravity_loads_into` the net weight minus buoyancy and Q_G + Q_B;
- :func:`gravity_moments_into` the restoring moments of weight and buoyancy;
- :func:`structural_into` F_S = -K q - C q_dot;
- :func:`aerodynamic_into` F_A from the tables, Q_A at the centre of pressure;
- :func:`thrust_into` F_T through the thrust model (Eq. 5-7, or the full rotation);
- :func:`generalized_forces_into` the sum of the terms a mask selects
  (``pipeline.sim.parts``: the plant's truth, the controller's feedforward, the
  observer's model).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.codes import (
    AERODYNAMIC,
    FAULT,
    GRAVITY_LOADS,
    GRAVITY_MOMENTS,
    INERTIAL,
    N_RIGID,
    PAPER_THRUST,
    STRUCTURAL,
    THRUST,
)
from ..core.geometry import modal_sum
from ..core.jit import helper, kernel, wrapper
from ..core.layout import MODES, RATE, VEL
from ..core.rigid import quat_to_R_into
from ..core.table import search_left, trilinear6
from .scratch import plant_scratch


@helper
def _cross_add(out, o, a0, a1, a2, b0, b1, b2, sign):
    """out[o:o+3] += sign * (a x b)."""
    out[o] += sign * (a1 * b2 - a2 * b1)
    out[o + 1] += sign * (a2 * b0 - a0 * b2)
    out[o + 2] += sign * (a0 * b1 - a1 * b0)


@helper
def inertial_into(inertia, x, nq, F):
    """F_I: Kirchhoff's equations, F_v = -omega x p, F_omega = -omega x h - v x p, with the
    momentum p = m (v + omega x r_G) + M_re,t q_dot, h = m r_G x v + I_0 omega + M_re,r
    q_dot (+ M_A nu where its Coriolis terms are on). The rigid-body terms of MODEL.md §3
    and their rigid-elastic counterparts: the kinetic energy of M_RB and M_re is
    conserved (tests/test_plant.py)."""
    I0 = inertia.I0
    Mre = inertia.Mre
    Ma = inertia.Ma_cor
    m = inertia.m
    v0, v1, v2 = x[VEL], x[VEL + 1], x[VEL + 2]
    o0, o1, o2 = x[RATE], x[RATE + 1], x[RATE + 2]
    g0, g1, g2 = inertia.rG[0], inertia.rG[1], inertia.rG[2]
    wr0, wr1, wr2 = o1 * g2 - o2 * g1, o2 * g0 - o0 * g2, o0 * g1 - o1 * g0  # omega x rG
    vr0, vr1, vr2 = g1 * v2 - g2 * v1, g2 * v0 - g0 * v2, g0 * v1 - g1 * v0  # rG x v
    p0, p1, p2 = m * (v0 + wr0), m * (v1 + wr1), m * (v2 + wr2)
    h0, h1, h2 = m * vr0, m * vr1, m * vr2
    for c in range(3):
        h0 += I0[0, c] * x[RATE + c]
        h1 += I0[1, c] * x[RATE + c]
        h2 += I0[2, c] * x[RATE + c]
    qd = MODES + nq
    for j in range(nq):
        qdj = x[qd + j]
        p0 += Mre[0, j] * qdj
        p1 += Mre[1, j] * qdj
        p2 += Mre[2, j] * qdj
        h0 += Mre[3, j] * qdj
        h1 += Mre[4, j] * qdj
        h2 += Mre[5, j] * qdj
    for c in range(N_RIGID):
        xc = x[VEL + c]
        p0 += Ma[0, c] * xc
        p1 += Ma[1, c] * xc
        p2 += Ma[2, c] * xc
        h0 += Ma[3, c] * xc
        h1 += Ma[4, c] * xc
        h2 += Ma[5, c] * xc
    _cross_add(F, 0, o0, o1, o2, p0, p1, p2, -1.0)
    _cross_add(F, 3, o0, o1, o2, h0, h1, h2, -1.0)
    _cross_add(F, 3, v0, v1, v2, p0, p1, p2, -1.0)


@helper
def gravity_loads_into(gravity, R, nq, F):
    """F_G + F_B without their moments: the net force (W - B) e_b at the body origin and
    the modal loads Q_G + Q_B = g e_b . grav_f - B e_b . buoy_f (MODEL.md §3), e_b = R^T
    e_z the inertial down in body axes."""
    e0, e1, e2 = R[2, 0], R[2, 1], R[2, 2]
    net = gravity.W - gravity.B
    g = gravity.g
    Bf = gravity.B
    gf = gravity.grav_f
    bf = gravity.buoy_f
    F[0] += net * e0
    F[1] += net * e1
    F[2] += net * e2
    for j in range(nq):
        F[N_RIGID + j] += (g * (e0 * gf[0, j] + e1 * gf[1, j] + e2 * gf[2, j])
                           - Bf * (e0 * bf[0, j] + e1 * bf[1, j] + e2 * bf[2, j]))


@helper
def gravity_moments_into(gravity, inertia, R, x, nq, F):
    """The restoring moments of weight and buoyancy on the deformed distributions:
    (m r_G + grav_f q) x (g e_b) - (buoy_f q) x (B e_b) (buoyancy at the centre of
    volume; the deformed terms keep the model conservative)."""
    e0, e1, e2 = R[2, 0], R[2, 1], R[2, 2]
    g = gravity.g
    Bf = gravity.B
    gf = gravity.grav_f
    bf = gravity.buoy_f
    m = inertia.m
    ga0, ga1, ga2 = m * inertia.rG[0], m * inertia.rG[1], m * inertia.rG[2]
    bb0, bb1, bb2 = 0.0, 0.0, 0.0
    for j in range(nq):
        qj = x[MODES + j]
        ga0 += gf[0, j] * qj
        ga1 += gf[1, j] * qj
        ga2 += gf[2, j] * qj
        bb0 += bf[0, j] * qj
        bb1 += bf[1, j] * qj
        bb2 += bf[2, j] * qj
    _cross_add(F, 3, ga0, ga1, ga2, g * e0, g * e1, g * e2, 1.0)
    _cross_add(F, 3, bb0, bb1, bb2, Bf * e0, Bf * e1, Bf * e2, -1.0)


@helper
def structural_into(structure, x, nq, F):
    """F_S = -K q - C q_dot on the modal rows (MODEL.md §3)."""
    K = structure.K
    C = structure.C
    qd = MODES + nq
    for j in range(nq):
        acc = 0.0
        for c in range(nq):
            acc += K[j, c] * x[MODES + c] + C[j, c] * x[qd + c]
        F[N_RIGID + j] -= acc


@helper
def wind_at(wind, t):
    """Inertial wind velocity at time t (m/s), a 3-tuple: linear between samples, held
    outside the series."""
    wt = wind.t
    wv = wind.v
    n = wt.size
    if n == 0:
        return 0.0, 0.0, 0.0
    if t <= wt[0]:
        return wv[0, 0], wv[0, 1], wv[0, 2]
    if t >= wt[n - 1]:
        return wv[n - 1, 0], wv[n - 1, 1], wv[n - 1, 2]
    # the interval wt[i] < t <= wt[i + 1] (np.searchsorted's, side left): guessed from a
    # uniform spacing (the wind series is sampled at Ts), searched when the guess fails;
    # here wt[0] < t < wt[n - 1], so the span and the interval are not empty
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


@helper
def aerodynamic_into(aero, wind, x, R, t, nq, ps, F):
    """F_A (MODEL.md §3): q_dyn S [cx cy cz], q_dyn S l [cl cm cn] from the table at the
    air-relative (V, alpha, beta), alpha = atan2(w_r, u_r), beta = asin(v_r / V); the
    resultant at the centre of pressure on the hull axis, x_cp = (-M Fz + N Fy) / (Fy^2 +
    Fz^2) clamped to the hull, Q_A = phi_axis(x_cp)^T [Fx Fy Fz]; with the aeroelastic
    coupling on (aero.ae_on), the deformation's loads q_dyn ae_Fs q + (q_dyn / V) ae_Fd q_dot
    on the rigid body and the modes besides (x_cp is the table's). The wrench goes into
    ps.wa and Q_A into ps.Qa as well; returns (V, alpha, beta, x_cp)."""
    w = ps.wa
    Q = ps.Qa
    c = ps.c6
    for a in range(N_RIGID):
        w[a] = 0.0
    for j in range(nq):
        Q[j] = 0.0
    if aero.on == 0:
        return 0.0, 0.0, 0.0, 0.0
    v0, v1, v2 = x[VEL], x[VEL + 1], x[VEL + 2]
    if wind.t.size:
        wi0, wi1, wi2 = wind_at(wind, t)
        v0 -= R[0, 0] * wi0 + R[1, 0] * wi1 + R[2, 0] * wi2
        v1 -= R[0, 1] * wi0 + R[1, 1] * wi1 + R[2, 1] * wi2
        v2 -= R[0, 2] * wi0 + R[1, 2] * wi1 + R[2, 2] * wi2
    V = math.sqrt(v0 ** 2 + v1 ** 2 + v2 ** 2)
    if V < 1e-6:
        return 0.0, 0.0, 0.0, 0.0
    alpha = math.atan2(v2, v0)
    beta = math.asin(min(1.0, max(-1.0, v1 / V)))
    trilinear6(aero.V, aero.alpha, aero.beta, aero.table, V, alpha, beta, c)
    qd = 0.5 * aero.rho * V * V
    S = aero.S
    w[0], w[1], w[2] = qd * S * c[0], qd * S * c[1], qd * S * c[2]
    ql = qd * S * aero.l
    w[3], w[4], w[5] = ql * c[3], ql * c[4], ql * c[5]
    den = w[1] ** 2 + w[2] ** 2
    xcp = 0.0
    if den > 1e-12:
        xcp = (-w[4] * w[2] + w[5] * w[1]) / den
    st_x = aero.st_x
    phi_st = aero.phi_st
    xcp = min(st_x[-1], max(st_x[0], xcp))
    k = min(st_x.size - 2, max(0, search_left(st_x, xcp) - 1))
    ds = st_x[k + 1] - st_x[k]
    f = (xcp - st_x[k]) / ds if ds > 0.0 else 0.0
    for j in range(nq):
        acc = 0.0
        for a in range(3):
            acc += w[a] * (phi_st[k, a, j] * (1 - f) + phi_st[k + 1, a, j] * f)
        Q[j] = acc
    if aero.ae_on != 0:  # the deformation's loads (pipeline.analysis.aeroelastic); V > 0
        qv = qd / V
        Fs, Fd = aero.ae_Fs, aero.ae_Fd
        for i in range(N_RIGID + nq):
            acc = 0.0
            for j in range(nq):
                acc += qd * Fs[i, j] * x[MODES + j] + qv * Fd[i, j] * x[MODES + nq + j]
            if i < N_RIGID:
                w[i] += acc
            else:
                Q[i - N_RIGID] += acc
    for a in range(N_RIGID):
        F[a] += w[a]
    for j in range(nq):
        F[N_RIGID + j] += Q[j]
    return V, alpha, beta, xcp


@helper
def mount_force(model, s_y, s_z, tx, tz):
    """The thrust [T_x, 0, T_z] of the mount's vectoring plane turned by the mount's
    rotation (MODEL.md §3): ``paper`` (Eq. 5-7) scales x by cos eps (eps = s_y, the
    lateral slope about z) and drops y; ``full`` rotates by the small rotation of both
    slopes, [0, -s_z, s_y] (Rodrigues). Returns the force (3-tuple, body axes)."""
    if model == PAPER_THRUST:
        return math.cos(s_y) * tx, 0.0, tz
    th1, th2 = -s_z, s_y
    ang = math.sqrt(th1 ** 2 + th2 ** 2)
    if ang < 1e-12:  # first order: I + [theta]x
        return tx + th1 * tz, th2 * tx, -th1 * tx + tz
    k1, k2 = th1 / ang, th2 / ang  # k0 = 0: no rotation about the mount's x
    sa, ca = math.sin(ang), 1 - math.cos(ang)
    # R = I + sin(a) K + (1 - cos(a)) K K, K = [k]x; its columns 0 and 2
    r00 = 1.0 + ca * (-k2 * k2 - k1 * k1)
    r10 = sa * k2
    r20 = -sa * k1
    r02 = sa * k1
    r12 = ca * (k1 * k2)
    r22 = 1.0 + ca * (-k1 * k1)
    return r00 * tx + r02 * tz, r10 * tx + r12 * tz, r20 * tx + r22 * tz


@helper
def thrust_into(mounts, model, q, qo, Tv, nq, w, Q, eps):
    """F_T (MODEL.md §3): f_T = sum R_i T_i, M_T = sum (r_i + d_i) x R_i T_i, Q_T = sum
    Phi_i^T R_i T_i, d_i = Phi_i q, for the per-propeller [T_x, T_z] rows Tv (n_prop, 2).
    Writes the wrench into w (6), Q_T into Q (nq) and the lateral slopes into eps (n_prop);
    ``q[qo:qo + nq]`` are the modal coordinates (qo = MODES for a plant state); ``model``
    the thrust model (the mounts' own, or PAPER_THRUST for the undeformed reference)."""
    phi = mounts.phi
    slope = mounts.slope
    r = mounts.r
    for a in range(N_RIGID):
        w[a] = 0.0
    for j in range(nq):
        Q[j] = 0.0
    for i in range(r.shape[0]):
        s_y = modal_sum(slope, i, 1, q, qo, nq)
        s_z = modal_sum(slope, i, 2, q, qo, nq) if model != PAPER_THRUST else 0.0
        eps[i] = s_y
        F0, F1, F2 = mount_force(model, s_y, s_z, Tv[i, 0], Tv[i, 1])
        rx = r[i, 0] + modal_sum(phi, i, 0, q, qo, nq)
        ry = r[i, 1] + modal_sum(phi, i, 1, q, qo, nq)
        rz = r[i, 2] + modal_sum(phi, i, 2, q, qo, nq)
        w[0] += F0
        w[1] += F1
        w[2] += F2
        w[3] += ry * F2 - rz * F1
        w[4] += rz * F0 - rx * F2
        w[5] += rx * F1 - ry * F0
        for j in range(nq):
            Q[j] += F0 * phi[i, 0, j] + F1 * phi[i, 1, j] + F2 * phi[i, 2, j]


@helper
def generalized_forces_into(plant, t, x, Tv, terms, F, ps):
    """F (6 + nq) = the sum of the terms of MODEL.md §3 the bit mask ``terms`` selects
    (pipeline.sim.parts: INERTIAL, GRAVITY_LOADS, GRAVITY_MOMENTS, STRUCTURAL,
    AERODYNAMIC, THRUST, FAULT) at time t, state x, per-propeller thrust Tv (n_prop, 2).
    Leaves R_BI of x in ps.R, the aerodynamic wrench in ps.wa, ps.Qa and the thrust's in
    ps.wt, ps.Qt, ps.eps (when those terms are on)."""
    for r in range(F.size):
        F[r] = 0.0
    add_forces_into(plant, t, x, Tv, terms, F, ps)


@helper
def add_forces_into(plant, t, x, Tv, terms, F, ps):
    """F += the terms ``terms`` (see :func:`generalized_forces_into`): how the loop adds
    the thrust to the modelled forces it computed once for the observer."""
    nq = plant.structure.K.shape[0]
    R = ps.R
    quat_to_R_into(x, 3, R)
    if terms & INERTIAL:
        inertial_into(plant.inertia, x, nq, F)
    if terms & GRAVITY_LOADS:
        gravity_loads_into(plant.gravity, R, nq, F)
    if terms & GRAVITY_MOMENTS:
        gravity_moments_into(plant.gravity, plant.inertia, R, x, nq, F)
    if terms & STRUCTURAL:
        structural_into(plant.structure, x, nq, F)
    if terms & AERODYNAMIC:
        aerodynamic_into(plant.aero, plant.wind, x, R, t, nq, ps, F)
    if terms & THRUST:
        thrust_into(plant.mounts, plant.mounts.model, x, MODES, Tv, nq, ps.wt, ps.Qt, ps.eps)
        for a in range(N_RIGID):
            F[a] += ps.wt[a]
        for j in range(nq):
            F[N_RIGID + j] += ps.Qt[j]
    if terms & FAULT:
        Ff = plant.fault.F
        cw = 1.0 if plant.fault.w == 0.0 else math.cos(plant.fault.w * t)
        for r in range(N_RIGID + nq):
            F[r] += Ff[r] * cw


@kernel
def _forces_kernel(plant, t, x, Tv, terms, F, ps):
    generalized_forces_into(plant, t, x, Tv, terms, F, ps)


@wrapper
def generalized_forces(plant, t, x, Tv, terms):
    """The generalised force (6 + nq) of the terms ``terms`` (a mask of pipeline.sim.parts)
    at time t (s), state x, per-propeller thrust Tv (n_prop, 2; N): for Python callers."""
    nq = plant.structure.K.shape[0]
    F = np.zeros(N_RIGID + nq)
    _forces_kernel(plant, t, x, Tv, terms, F, plant_scratch(nq, plant.mounts.r.shape[0]))
    return F


@wrapper
def thrust_wrench(plant, q, Tv):
    """(wrench (6), Q_T (nq), lateral slopes eps (n_prop)) of Tv (n_prop, 2) at the modal
    coordinates q (nq): the thrust term alone, for Python callers (the trim, the tests)."""
    nq = plant.structure.K.shape[0]
    n_prop = plant.mounts.r.shape[0]
    w = np.zeros(N_RIGID)
    Q = np.zeros(nq)
    eps = np.zeros(n_prop)
    _thrust_kernel(plant.mounts, q, Tv, nq, w, Q, eps)
    return w, Q, eps


@kernel
def _thrust_kernel(mounts, q, Tv, nq, w, Q, eps):
    thrust_into(mounts, mounts.model, q, 0, Tv, nq, w, Q, eps)

