"""One controller sample: reference, control law, allocation (paper Eq. 15-18, MODEL.md §4).

Sampled at Ts with a zero-order hold on the thrust:

- :func:`reference_into`: X_c(t) = [p0 + v t, 0, 0, psi_ref, 0...] with analytic rates,
  or the sampled guidance command (pipeline.sim.guidance);
- :func:`measured_into`: X = [p, Theta, q], X_dot = [R v, T(Theta) omega, q_dot];
- the laws, one kernel each: :func:`open_loop_into` (constant trim thrust, no
  feedback), :func:`computed_torque_into` (a_d = X_c_ddot + K_P X_e + K_D X_e_dot
  mapped to body and modal accelerations with the J_dot nu terms, U = M_sys nu_dot_d,
  F_c = U - F_com - D, F_com the controller's model under its feedforward policy) and
  :func:`lqr_into` (T = T_trim + K s (z_ref - z), F_c = B T - D; pipeline.sim.lqr),
  :func:`mpc_into` (the constrained MPC's first move, pipeline.sim.mpc; not allocated);
- the allocation of F_c (pipeline.sim.allocation) with the undeformed or the deformed
  B of the controller's model of the mounts, then the limits (pipeline.sim.limits).

:func:`control_step_into` runs them in that order. The controller's model of the
plant (``ctrl.model``) gives F_com, B and the observer's model forces; the plant's
truth may differ from it.
"""

from __future__ import annotations

import math
from collections import namedtuple

from ..core.codes import COMPUTED_TORQUE, LQR, MPC, N_RIGID, OPEN_LOOP
from ..core.geometry import allocation_matrix_into
from ..core.jit import helper, kernel, wrapper
from ..core.layout import MODES, RATE, VEL
from ..core.linalg import matvec_into
from ..core.rigid import (
    euler_rate_matrix_dot_into,
    euler_rate_matrix_into,
    quat_to_euler3,
    quat_to_R_into,
)
from .allocation import allocate_into
from .forces import generalized_forces_into
from .limits import actuate_into, saturate_into
from .mpc import solve_into
from .observer import estimate_into, observer_init
from .scratch import controller_state

YAW = 5
"""The heading channel psi of X (wrapped to (-pi, pi] in errors)."""


@helper
def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@helper
def reference_into(reference, t, Xc, Xcd, Xca):
    """X_c, X_c_dot, X_c_ddot at time t, into the three (6 + nq) arrays."""
    n = Xc.size
    for r in range(n):
        Xc[r] = 0.0
        Xcd[r] = 0.0
        Xca[r] = 0.0
    if reference.guided == 1:
        G = reference.G
        k = min(int(t / reference.Ts + 0.5), G.shape[0] - 1)
        for a in range(3):
            Xc[a] = G[k, a]
            Xcd[a] = G[k, 3 + a]
            Xca[a] = G[k, 6 + a]
        Xc[YAW], Xcd[YAW], Xca[YAW] = G[k, 9], G[k, 10], G[k, 11]
        return
    p0 = reference.p0
    v = reference.v
    for a in range(3):
        Xc[a] = p0[a] + v[a] * t
        Xcd[a] = v[a]
    Xc[YAW] = reference.psi


@helper
def measured_into(x, nq, X, Xd, R, T):
    """X (6 + nq), X_dot, R_BI and the Euler-rate matrix T of the plant state, in place."""
    quat_to_R_into(x, 3, R)
    phi, theta, psi = quat_to_euler3(x, 3)
    euler_rate_matrix_into(phi, theta, T)
    X[0], X[1], X[2] = x[0], x[1], x[2]
    X[3], X[4], X[5] = phi, theta, psi
    v0, v1, v2 = x[VEL], x[VEL + 1], x[VEL + 2]
    o0, o1, o2 = x[RATE], x[RATE + 1], x[RATE + 2]
    for a in range(3):
        Xd[a] = R[a, 0] * v0 + R[a, 1] * v1 + R[a, 2] * v2
        Xd[3 + a] = T[a, 0] * o0 + T[a, 1] * o1 + T[a, 2] * o2
    for j in range(nq):
        X[N_RIGID + j] = x[MODES + j]
        Xd[N_RIGID + j] = x[MODES + nq + j]


@helper
def open_loop_into(law, cs):
    """The constant trim thrust as the command (no feedback); F_c = 0."""
    n_prop = law.trim_T.shape[0]
    for i in range(n_prop):
        cs.Tcmd[i] = law.trim_T[i, 0]
        cs.Tcmd[n_prop + i] = law.trim_T[i, 1]
    for r in range(cs.Fc.size):
        cs.Fc[r] = 0.0


@helper
def computed_torque_into(law, model, t, x, cs):
    """F_c = M_sys nu_dot_d - F_com - D (MODEL.md §4): the PD law on the tracked channels,
    the desired accelerations mapped to body and modal ones with the J_dot nu terms,
    v_dot = R^T p_ddot - omega x v, omega_dot = T^-1 (Theta_ddot - T_dot omega)."""
    X, Xd, R, Xc, Xcd, Xca = cs.X, cs.Xd, cs.R, cs.Xc, cs.Xcd, cs.Xca
    a, nud, U, Fcom, Td = cs.a, cs.nud, cs.U, cs.Fcom, cs.Td
    KP = law.KP
    KD = law.KD
    n = X.size
    for r in range(n):
        xe = Xc[r] - X[r]
        if r == YAW:
            xe = _wrap(xe)
        a[r] = Xca[r] + KP[r] * xe + KD[r] * (Xcd[r] - Xd[r])
    v0, v1, v2 = x[VEL], x[VEL + 1], x[VEL + 2]
    o0, o1, o2 = x[RATE], x[RATE + 1], x[RATE + 2]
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
    for j in range(N_RIGID, n):
        nud[j] = a[j]
    matvec_into(model.inertia.M, nud, U)
    generalized_forces_into(model, t, x, cs.Tv, law.feedforward, Fcom, cs.ps)
    for r in range(n):
        cs.Fc[r] = U[r] - Fcom[r] - cs.D[r]


@helper
def _schedule(speeds, speed):
    """(j, a): the gains at ``speed`` are (1 - a) K_j + a K_{j+1}; a < 0 means K_j alone."""
    ns = speeds.size
    if ns == 1 or speed <= speeds[0]:
        return 0, -1.0
    if speed >= speeds[ns - 1]:
        return ns - 1, -1.0
    j = 0
    while speeds[j + 1] < speed:
        j += 1
    return j, (speed - speeds[j]) / (speeds[j + 1] - speeds[j])


@helper
def lqr_error_into(law, reference, x, nq, state, cs):
    """The designed laws' error (the LQR's and the MPC's, :func:`lqr_into`): z and z_ref
    (the schedule's trims interpolated on the command speed) into cs.z, cs.zr, the error
    z_ref - z turned into the design heading into cs.e, the trim thrust into cs.Tt, the
    integral state.zi advanced; returns the schedule's (j, a) (:func:`_schedule`)."""
    X, Xc, Xcd = cs.X, cs.Xc, cs.Xcd
    z, zr, e, Tt = cs.z, cs.zr, cs.e, cs.Tt
    n = N_RIGID + nq
    m2 = 2 * n
    mt = Tt.size
    for r in range(n):
        z[r] = X[r]
    for r in range(N_RIGID):
        z[n + r] = x[VEL + r]
    for j in range(nq):
        z[n + N_RIGID + j] = x[MODES + nq + j]
    jg, ag = _schedule(law.speeds, math.hypot(Xcd[0], Xcd[1]))
    zt = law.z_trim
    Ttr = law.T_trim
    if ag < 0:
        for i in range(m2):
            zr[i] = zt[jg, i]
        for r in range(mt):
            Tt[r] = Ttr[jg, r]
    else:
        for i in range(m2):
            zr[i] = (1 - ag) * zt[jg, i] + ag * zt[jg + 1, i]
        for r in range(mt):
            Tt[r] = (1 - ag) * Ttr[jg, r] + ag * Ttr[jg + 1, r]
    zr[0], zr[1], zr[2] = Xc[0], Xc[1], Xc[2]
    if reference.guided == 1:  # the virtual vehicle's heading, surge speed and yaw rate
        zr[YAW] = Xc[YAW]
        cg, sg = math.cos(Xc[YAW]), math.sin(Xc[YAW])
        zr[n] = cg * Xcd[0] + sg * Xcd[1]
        zr[n + 1] = -sg * Xcd[0] + cg * Xcd[1]
        zr[n + YAW] = Xcd[YAW]
    for i in range(m2):
        e[i] = zr[i] - z[i]
    e[YAW] = _wrap(e[YAW])
    dpsi = reference.psi - X[YAW]
    cd, sd = math.cos(dpsi), math.sin(dpsi)
    ex, ey = e[0], e[1]
    e[0] = cd * ex - sd * ey
    e[1] = sd * ex + cd * ey
    # integral of the position error (the design frame), held while a propeller saturated
    # at the previous sample (conditional integration: no wind-up) and within i_clip
    zi = state.zi
    i_clip = law.i_clip
    free = True
    for i in range(state.sat.size):
        if state.sat[i] != 0.0:
            free = False
    for i in range(3):
        if i_clip[i] > 0.0 and free:
            zi[i] = min(i_clip[i], max(-i_clip[i], zi[i] + reference.Ts * e[i]))
    return jg, ag


@helper
def lqr_into(law, reference, x, nq, state, cs):
    """F_c = B (T_trim + K s (z_ref - z)) - D (pipeline.sim.lqr): the gains and trims of the
    schedule interpolated on the command speed; the error turned into the heading the
    design was made at (the dynamics are invariant under a rotation about the vertical)
    and limited: scaled as a whole so that its largest component relative to its clip is
    at most 1 (the direction of the correction is kept; ``law.clip_channel`` 0), or each
    component saturated at its own clip (1; the attitude and rate errors' clips are inf).
    The integral of the position error is
    the controller's state (``state.zi``), held while a propeller saturated at the previous
    sample (``state.sat``): :func:`lqr_error_into`."""
    jg, ag = lqr_error_into(law, reference, x, nq, state, cs)
    e, Tl, Tt, B = cs.e, cs.Tl, cs.Tt, cs.B
    zi = state.zi
    n = N_RIGID + nq
    m2 = 2 * n
    mt = Tl.size
    Kl = law.K
    e_clip = law.e_clip
    if law.clip_channel == 1:  # each channel saturated at its own clip (inf: never)
        for i in range(m2):
            e[i] = min(e_clip[i], max(-e_clip[i], e[i]))
    else:  # the whole vector scaled back, its direction kept
        worst = 0.0
        for i in range(m2):
            worst = max(worst, abs(e[i]) / e_clip[i])
        if worst > 1.0:
            for i in range(m2):
                e[i] = e[i] / worst
    for r in range(mt):
        acc = 0.0
        if ag < 0:
            for i in range(m2):
                acc += Kl[jg, r, i] * e[i]
            for i in range(3):
                acc += Kl[jg, r, m2 + i] * zi[i]
        else:
            for i in range(m2):
                acc += ((1 - ag) * Kl[jg, r, i] + ag * Kl[jg + 1, r, i]) * e[i]
            for i in range(3):
                acc += ((1 - ag) * Kl[jg, r, m2 + i] + ag * Kl[jg + 1, r, m2 + i]) * zi[i]
        Tl[r] = Tt[r] + acc
    for r in range(n):
        acc = 0.0
        for i in range(mt):
            acc += B[r, i] * Tl[i]
        cs.Fc[r] = acc - cs.D[r]


MPC_MARGIN = 1e-9
"""The MPC's thrust disc is f_max (1 - MPC_MARGIN): its plan on the disc's edge is not
clipped (and flagged) by the saturation for a rounding."""
MPC_STEER_N = 1.0
"""A propeller whose first move is below this (N) has its (rate-limited) vectoring angle
steered, at the move's own magnitude (at least 1e-6 N: a zero command leaves the angle
where it is), towards its plan's first later thrust above it: else a propeller the plan
wants turned stays idle and never turns (measured: the on-track start loses the track).
Steering towards a second plan without the rate limit when the plan has no such thrust
(tried) tracked 4/64 of skyship_b's box against 33/64 without it: not kept."""


@helper
def mpc_into(law, mpc, limits, reference, t, x, nq, state, cs):
    """The constrained MPC (pipeline.sim.mpc): every ``mpc.hold`` samples a new plan from
    the error of :func:`lqr_error_into` (no clip: the constraints bound the thrust), the
    integral, the actuators' thrust (with a lag) and the observer's D, the previous plan
    shifted one step as the warm start; its first move T_trim + u_0 held as the command
    in between. F_c = B T_cmd - D (what the thrust gives the model, for the record). A
    state sized for another law (no plan) gives a non-finite command: the loop stops the
    case with a status."""
    jg, ag = lqr_error_into(law, reference, x, nq, state, cs)
    e, Tt, B = cs.e, cs.Tt, cs.B
    n = N_RIGID + nq
    m2 = 2 * n
    mt = Tt.size
    n_prop = mt // 2
    U = state.mpc_U
    nv = U.size
    if nv == 0 or mpc.H.shape[1] != nv or state.mpc_work.shape[1] < mpc.F.shape[2]:
        for r in range(mt):
            cs.Tcmd[r] = math.nan
        return
    k = int(t / reference.Ts + 0.5)
    if k % mpc.hold == 0:
        w = state.mpc_work
        j = jg if ag < 0.5 else jg + 1  # the nearest schedule speed's QP
        for i in range(m2):
            w[0, i] = -e[i]  # s = z - z_ref, the design's error state
        for i in range(3):
            w[0, m2 + i] = state.zi[i]
        if mpc.lag == 1:
            for i in range(n_prop):
                w[0, m2 + 3 + i] = state.Ta[i, 0] - Tt[i]
                w[0, m2 + 3 + n_prop + i] = state.Ta[i, 1] - Tt[n_prop + i]
        ns = mpc.F.shape[2]
        nd = mpc.G.shape[2]
        for r in range(nv):
            acc = 0.0
            for c in range(ns):
                acc += mpc.F[j, r, c] * w[0, c]
            for c in range(nd):
                acc += mpc.G[j, r, c] * cs.D[c]
            w[1, r] = acc
        if mpc.shift == 1:  # the warm start: the previous plan one step on
            for c in range(nv - mt):
                U[c] = U[c + mt]
        for i in range(n_prop):  # the actuators' angles (the vectoring-rate sectors' axes)
            cs.Tl[i] = math.atan2(state.Ta[i, 1], state.Ta[i, 0])
        half = mpc.half_step if t > 0.0 else math.inf  # t = 0: the actuators start there
        f_max = limits.f_max * (1.0 - MPC_MARGIN)
        it = solve_into(mpc.H, j, mpc.L[j], U, w, Tt, f_max, cs.Tl, half, mpc.start,
                        n_prop, mpc.max_iter, mpc.tol)
        info = state.mpc_info
        info[0] = it
        info[1] = max(info[1], it)
        info[2] += it
        info[3] += 1
        for r in range(mt):
            state.mpc_u[r] = Tt[r] + U[r]
        if half < math.pi:  # a rate-limited vectoring angle: steer an idle propeller
            for i in range(n_prop):  # towards its plan's first later thrust that counts
                tx, tz = state.mpc_u[i], state.mpc_u[n_prop + i]
                f0 = math.hypot(tx, tz)
                if f0 >= MPC_STEER_N:
                    continue
                for q in range(1, mpc.horizon):
                    px = Tt[i] + U[q * mt + i]
                    pz = Tt[n_prop + i] + U[q * mt + n_prop + i]
                    if math.hypot(px, pz) >= MPC_STEER_N:
                        a = math.atan2(pz, px)
                        f0 = max(f0, 1e-6)
                        state.mpc_u[i] = f0 * math.cos(a)
                        state.mpc_u[n_prop + i] = f0 * math.sin(a)
                        break
    for r in range(mt):
        cs.Tcmd[r] = state.mpc_u[r]
    for r in range(n):
        acc = 0.0
        for i in range(mt):
            acc += B[r, i] * cs.Tcmd[i]
        cs.Fc[r] = acc - cs.D[r]


@helper
def filter_into(f, zf, Xd):
    """The structural filters (pipeline.sim.filters) on the measured rates Xd, in place:
    each filtered channel through the cascade f.sos, its states zf (channels.size ns, 2)
    advanced one sample (transposed direct form II)."""
    ns = f.sos.shape[0]
    for i in range(f.channels.size):
        c = f.channels[i]
        u = Xd[c]
        for k in range(ns):
            row = i * ns + k
            y = f.sos[k, 0] * u + zf[row, 0]
            zf[row, 0] = f.sos[k, 1] * u - f.sos[k, 4] * y + zf[row, 1]
            zf[row, 1] = f.sos[k, 2] * u - f.sos[k, 5] * y
            u = y
        Xd[c] = u


@kernel
def control_step_into(ctrl, t, x, state, cs, als):
    """One controller sample at time t (s) and plant state x, into the scratch ``cs``: Tcmd
    (2 n_prop) the commanded T_xz, Tv (n_prop, 2) the applied thrust and sat its saturation
    flags, Fc (6 + nq), B the allocation matrix used, D the observer's estimate, Xc the
    reference, X the measured channels. The controller's ``state``
    (pipeline.sim.scratch.ControllerState) is read and advanced in place: the observer's
    state it estimates D from, the LQR's integral, the warm starts, the actuators'
    state; it ends holding this sample's applied thrust and saturation flags. An
    allocation failure is left in als.status[0] (the loop stops the case on it)."""
    model = ctrl.model
    nq = model.structure.K.shape[0]
    measured_into(x, nq, cs.X, cs.Xd, cs.R, cs.T)
    filter_into(ctrl.filter, state.filt, cs.Xd)
    reference_into(ctrl.reference, t, cs.Xc, cs.Xcd, cs.Xca)
    estimate_into(ctrl.observer, model.inertia.M, x, state.xi, nq, cs.D, cs.nu, cs.Mnu)
    allocation_matrix_into(model.mounts, x, MODES, ctrl.allocator.deformed, cs.B)
    law = ctrl.law
    if law.kind == OPEN_LOOP:  # the trim is not allocated: only the limits apply
        open_loop_into(law, cs)
        saturate_into(ctrl.limits, cs.Tcmd, cs.Tv, cs.sat)
    elif law.kind == MPC:  # the plan is inside the limits: no allocation, the saturation
        # only enforces what the QP's convex set leaves out (f_min > 0)
        mpc_into(law, ctrl.mpc, ctrl.limits, ctrl.reference, t, x, nq, state, cs)
        saturate_into(ctrl.limits, cs.Tcmd, cs.Tv, cs.sat)
        n_prop = cs.Tv.shape[0]
        for i in range(n_prop):  # at the disc's edge: saturated (the integral holds)
            if math.hypot(cs.Tv[i, 0], cs.Tv[i, 1]) >= ctrl.limits.f_max * (1.0 - 1e-6):
                cs.sat[i] = 1.0
    else:
        if law.kind == COMPUTED_TORQUE:
            computed_torque_into(law, model, t, x, cs)
        elif law.kind == LQR:
            lqr_into(law, ctrl.reference, x, nq, state, cs)
        allocate_into(ctrl.allocator, ctrl.limits, cs.B, cs.Fc, state, cs.Tcmd, cs.Tv, cs.sat,
                      als, cs.Tl)
    actuate_into(ctrl.limits, cs.Tv, state.Ta, ctrl.reference.Ts, 1 if t == 0.0 else 0)
    n_prop = cs.Tv.shape[0]
    for i in range(n_prop):
        state.T[i, 0], state.T[i, 1] = cs.Tv[i, 0], cs.Tv[i, 1]
        state.sat[i] = cs.sat[i]


def start_state(ctrl, x0):
    """The controller's state at t = 0 for the plant state x0 (pipeline.sim.scratch
    .ControllerState): the observer started with D(0) = 0, no integral, no thrust, no
    saturation, identity warm starts, the filters at rest, an MPC's plan at zero (what the
    loop starts from)."""
    nq = ctrl.model.structure.K.shape[0]
    xi = observer_init(ctrl.observer, ctrl.model.inertia.M, x0)
    return controller_state(xi, nq, ctrl.model.mounts.r.shape[0],
                            ctrl.filter.sos.shape[0] * ctrl.filter.channels.size,
                            ctrl.mpc.H.shape[1], ctrl.mpc.F.shape[2])


ControlStep = namedtuple("ControlStep", ["Tcmd", "Tv", "sat", "Fc", "B", "D", "Xc", "X"])
"""What :func:`control_step` returns, copies: the command T_xz (2 n_prop, N), the applied
thrust (n_prop, 2: [T_x, T_z], N), the saturation flags (n_prop), the demand F_c
(6 + nq: N, N m, N kg^-1/2), the allocation matrix B (6 + nq, 2 n_prop), the observer's
estimate D (6 + nq), the reference X_c and the measured channels X (6 + nq: m, rad,
m kg^1/2)."""


@wrapper
def control_step(ctrl, t, x, state, cs, als):
    """One controller sample for Python callers (the tests, the linear analysis): a
    :data:`ControlStep`. ``state`` (pipeline.sim.scratch.ControllerState) is advanced in
    place, as in the loop; ``cs`` and ``als`` are scratch."""
    als.status[0] = 0.0
    control_step_into(ctrl, t, x, state, cs, als)
    return ControlStep(cs.Tcmd.copy(), cs.Tv.copy(), cs.sat.copy(), cs.Fc.copy(), cs.B.copy(),
                       cs.D.copy(), cs.Xc.copy(), cs.X.copy())


@wrapper
def scheduled_gains(law, speed):
    """(K, z_trim, T_trim) of the LQR schedule at ``speed`` (m/s; linear in speed, clamped
    outside the schedule), as :func:`lqr_into` uses them: for Python callers."""
    j, a = _schedule(law.speeds, speed)
    if a < 0:
        return law.K[j].copy(), law.z_trim[j].copy(), law.T_trim[j].copy()
    return ((1 - a) * law.K[j] + a * law.K[j + 1], (1 - a) * law.z_trim[j] + a * law.z_trim[j + 1],
            (1 - a) * law.T_trim[j] + a * law.T_trim[j + 1])
