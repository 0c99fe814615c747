"""The sampled-data loop (compiled): controller and observer at Ts, plant by RK4 between.

The one place the plant is integrated, for one case (:func:`run_loop`, every
history kept) and for a batch (``drive(..., record=0)``, metrics accumulated at
every sample, no histories): both are :func:`drive`, one compiled loop whose
samples run in :func:`loop_kernel` (compiled without numba's reference
counting; the controller, the observer and the RK4 step (its right-hand side
inlined once) are calls, the check is inlined, all writing into one
preallocated workspace, pipeline.sim.work), so a batch case follows the
single-case trajectory bit for bit. Classical fixed-step RK4 with ``n_sub``
steps per sample under the zero-order-held thrust; its accuracy is checked against a tight-tolerance
``scipy.integrate.solve_ivp`` solution of the same loop in the tests. A run
that produces a non-finite state, leaves the stated physical bounds, or
pitches to within 1 deg of +-90 deg (where the Euler-angle control law is
undefined) stops at that sample and reports why (``STATUS``). So does a
numerical failure inside a sample (issue 14): a non-finite observer estimate,
control demand or thrust command, or an allocation whose pseudo-inverse did
not converge. The loop never raises (numpy's error model, divisions guarded,
pipeline.sim.work): a failing case ends as a flagged stop at its last good
sample, and a job or a batch of many cases goes on.

Metrics of :func:`drive` (``FIXED``, then per mount RMS and max |d_i|
(6 each), per mode RMS and max |q| (nq each)), with the definitions of
:func:`pipeline.metrics.case_metrics` (same samples, the last good one
included, nothing after a stop): RMS/final/max position error against the
track (X_ref, also under guidance), RMS/final yaw error, final and max
|pitch|, altitude change, saturation fractions, thrust effort, mount
displacements and modal amplitudes, status and last sample. The RMS over the
last 100 s uses a ring buffer of the squared position error (the run's end
is known only when it stops).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .control import (
    ALLOC_DONE,
    control_into,
    faults_into,
    finish_allocation,
    observer_init,
    observer_update_into,
)
from .plant import _modal_sum, aero_into, model_forces_into, rk4_into
from .rigid import quat_to_R_into
from .work import JIT, inline, kernel, workspace

# status codes: why a run stopped (OK: it ran to the end)
(OK, NONFINITE, BOUNDS, GIMBAL, ALLOCATION, NONFINITE_D, NONFINITE_FC, NONFINITE_T,
 NONFINITE_TV, OBSERVER) = range(10)
STATUS = {OK: "ok", NONFINITE: "non-finite state", BOUNDS: "state beyond the stated bounds",
          GIMBAL: "pitch within 1 deg of +-90 deg (Euler-angle control undefined)",
          ALLOCATION: "numerical failure: the allocation's pseudo-inverse did not converge "
                      "or B is not finite",
          NONFINITE_D: "numerical failure: non-finite observer estimate D",
          NONFINITE_FC: "numerical failure: non-finite control demand F_c",
          NONFINITE_T: "numerical failure: non-finite thrust command T_xz",
          NONFINITE_TV: "numerical failure: non-finite applied thrust",
          OBSERVER: "numerical failure: non-finite observer state"}
"""What each status code means (the ``status`` of a Dataset and of a metrics row)."""
NUMERICAL = (ALLOCATION, NONFINITE_D, NONFINITE_FC, NONFINITE_T, NONFINITE_TV, OBSERVER)
"""The statuses of a numerical failure inside the loop (as opposed to a run that left
its physical bounds): the case stops there, flagged, and nothing raises."""

FIXED = ("status_code", "last_index", "rms_position_error_m", "rms_position_error_last100s_m",
         "final_position_error_m", "max_position_error_m", "rms_yaw_error_rad",
         "final_yaw_error_rad", "final_pitch_rad", "max_abs_pitch_rad", "altitude_change_m",
         "max_altitude_change_m", "saturation_fraction", "saturation_fraction_per_propeller",
         "thrust_effort_N", "rms_disp_mean_m", "final_disp_mean_m", "max_disp_m")
NF = len(FIXED)
LAST_S = 100.0


@inline
def check(P, C, x, t, bounds):
    """Status of the state x at time t: OK, or why the run stops (module docstring)."""
    for i in range(x.size):
        if not math.isfinite(x[i]):
            return NONFINITE
    p0 = C.p0
    v_ref = C.v_ref
    d0 = x[0] - (p0[0] + v_ref[0] * t)
    d1 = x[1] - (p0[1] + v_ref[1] * t)
    d2 = x[2] - (p0[2] + v_ref[2] * t)
    vmag = math.sqrt(x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
    wmag = math.sqrt(x[10] ** 2 + x[11] ** 2 + x[12] ** 2)
    qmax = 0.0
    for j in range(P.nq):
        qmax = max(qmax, abs(x[13 + j]))
    if (math.sqrt(d0 ** 2 + d1 ** 2 + d2 ** 2) > bounds[0] or vmag > bounds[1]
            or wmag > bounds[2] or qmax > bounds[3]):
        return BOUNDS
    s2 = 2 * (x[3] * x[5] - x[6] * x[4])
    if abs(s2) > math.sin(math.radians(89.0)):
        return GIMBAL
    return OK


@inline
def _all_finite(a):
    """Whether every entry of the 1-d array a is finite."""
    for i in range(a.size):
        if not math.isfinite(a[i]):
            return False
    return True


@inline
def _all_finite2(a):
    """Whether every entry of the 2-d array a is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@inline
def control_failure(W):
    """OK, or why the sample's controller output cannot be applied: the allocation
    reported a failure (W.st[0] < 0), or D, F_c, T_xz or the applied thrust is not
    finite (checked in that order: the first non-finite one names the cause)."""
    if W.st[0] < 0:
        return ALLOCATION
    if not _all_finite(W.D):
        return NONFINITE_D
    if not _all_finite(W.Fc):
        return NONFINITE_FC
    if not _all_finite(W.Tcmd):
        return NONFINITE_T
    if not _all_finite2(W.Tv):
        return NONFINITE_TV
    return OK


# metric accumulators (the array ``acc`` of loop_kernel), then s_d (6), m_d (6), s_q (nq), m_q (nq)
(A_SPOS, A_MPOS, A_SYAW, A_MTH, A_MZ, A_NSATANY, A_NSAT, A_SF, A_POS, A_YAW, A_TH, A_DM, A_ZL,
 A_Z0, A_STATUS, A_LAST) = range(16)
NA = 16


@kernel
def loop_kernel(P, C, Ts, N, n_sub, bounds, record, W, x, xi, H, acc, ring, k0, resume):
    """Samples k0, k0 + 1, ... of the loop, in place in x, xi, W, the histories H (when
    ``record``) and the metric accumulators acc, ring; compiled without reference counts.

    Returns (k, code): code -1 when the run has ended (status and last sample in acc);
    otherwise the controller of sample k left an allocation to do (ALLOC_*): the caller
    does it (:func:`pipeline.sim.control.finish_allocation`) and calls again with
    k0 = k, resume = 1, and the sample goes on from there.
    """
    nq = P.nq
    X, Xref, Xm, Tcmd, Tsat, sat, Fc, Dh, Ftf, Fse, Wap, eps, air = H
    Wx, Wtv, Wsat = W.X, W.Tv, W.sat
    phi_m = P.phi_m
    p0 = C.p0
    v_ref = C.v_ref
    nx = x.size
    n = 6 + nq
    Wr = ring.size
    z0 = acc[A_Z0]
    k = k0
    while k < N:
        t = k * Ts
        if resume == 0:
            W.st[0] = 0.0
            code = control_into(P, C, t, x, xi, W)
            if code != ALLOC_DONE:
                return k, code
        resume = 0
        status = control_failure(W)
        if status != OK:  # the thrust of sample k cannot be applied: the run ends at k - 1
            acc[A_STATUS] = status
            acc[A_LAST] = k - 1  # -1 at k = 0: no sample was completed
            if k == 0 and record == 1:  # the Dataset keeps the initial state as its sample
                for i in range(nx):
                    X[0, i] = x[i]
                for r in range(n):
                    Xref[0, r] = W.Xc[r]
                    Xm[0, r] = Wx[r]
            break
        if record == 1:
            for i in range(nx):
                X[k, i] = x[i]
            for i in range(12):
                Tcmd[k, i] = W.Tcmd[i]
            for i in range(6):
                Tsat[k, i] = Wtv[i, 0]
                Tsat[k, 6 + i] = Wtv[i, 1]
                sat[k, i] = Wsat[i]
            for r in range(n):
                Fc[k, r] = W.Fc[r]
                Dh[k, r] = W.D[r]
                Xref[k, r] = W.Xc[r]
                Xm[k, r] = Wx[r]
            faults_into(P, x, W.B, Wtv, W, Ftf[k], Fse[k], Wap[k], eps[k])
            quat_to_R_into(x, 3, W.R)
            V, alpha, beta, xcp = aero_into(P, x[7], x[8], x[9], W.R, t, W.c6, W.wa, W.Qa)
            air[k, 0], air[k, 1], air[k, 2], air[k, 3] = V, alpha, beta, xcp
        # the track (X_ref of the Dataset, also when a guidance command is tracked)
        e0 = (p0[0] + v_ref[0] * t) - Wx[0]
        e1 = (p0[1] + v_ref[1] * t) - Wx[1]
        e2 = (p0[2] + v_ref[2] * t) - Wx[2]
        p2 = e0 * e0 + e1 * e1 + e2 * e2
        pos = math.sqrt(p2)
        acc[A_POS] = pos
        acc[A_SPOS] += p2
        acc[A_MPOS] = max(acc[A_MPOS], pos)
        ring[k % Wr] = p2
        yaw = (C.psi_ref - Wx[5] + math.pi) % (2 * math.pi) - math.pi
        acc[A_YAW] = yaw
        acc[A_SYAW] += yaw * yaw
        acc[A_TH] = Wx[4]
        acc[A_MTH] = max(acc[A_MTH], abs(Wx[4]))
        zl = x[2]
        acc[A_ZL] = zl
        acc[A_MZ] = max(acc[A_MZ], abs(zl - z0))
        any_sat = 0.0
        dm = 0.0
        for i in range(6):
            acc[A_NSAT] += Wsat[i]
            if Wsat[i] != 0.0:
                any_sat = 1.0
            acc[A_SF] += math.hypot(Wtv[i, 0], Wtv[i, 1])
            d2 = 0.0
            for a in range(3):
                s = _modal_sum(phi_m, i, a, x, 13, nq)
                d2 += s * s
            acc[NA + i] += d2
            acc[NA + 6 + i] = max(acc[NA + 6 + i], math.sqrt(d2))
            dm += math.sqrt(d2)
        acc[A_DM] = dm
        acc[A_NSATANY] += any_sat
        for j in range(nq):
            acc[NA + 12 + j] += x[13 + j] * x[13 + j]
            acc[NA + 12 + nq + j] = max(acc[NA + 12 + nq + j], abs(x[13 + j]))
        acc[A_LAST] = k
        if k == N - 1:
            break
        # the observer's update, then the plant under the held thrust by n_sub RK4 steps;
        # the model forces at (t, x) serve both the observer and the first RK4 stage
        model_forces_into(P, t, x, 1, W.Fo, W)
        observer_update_into(P, C, x, xi, Ts, W)
        if not _all_finite(xi):
            acc[A_STATUS] = OBSERVER
            break
        h = Ts / n_sub
        for j in range(n_sub):
            rk4_into(P, t + j * h, x, Wtv, h, W, 1 if j == 0 else 0)
        status = check(P, C, x, t + Ts, bounds)
        if status != OK:
            acc[A_STATUS] = status
            break
        k += 1
    return k, -1


@numba.njit(**JIT, nogil=True)
def drive(P, C, x0, Ts, n_steps, n_sub, bounds, record):
    """Simulate n_steps samples from x0; ``record`` 1 keeps every history, 0 none.

    Parameters
    ----------
    bounds : (4,) float
        Limits on |p - reference| (m), |v| (m/s), |omega| (rad/s), |q| (modal units).

    Returns
    -------
    histories (X, Xref, Xm, Tcmd, Tsat, sat, Fc, Dh, Ftf, Fse, Wap, eps, air; length
    n_steps + 1 in time when recording, else 1; rows after a stop left zero), the
    metrics (module docstring), status, last good index and the final state.
    """
    nq = P.nq
    n = 6 + nq
    nx = x0.size
    N = n_steps + 1
    Hn = N if record == 1 else 1
    H = (np.zeros((Hn, nx)), np.zeros((Hn, n)), np.zeros((Hn, n)), np.zeros((Hn, 12)),
         np.zeros((Hn, 12)), np.zeros((Hn, 6)), np.zeros((Hn, n)), np.zeros((Hn, n)),
         np.zeros((Hn, n)), np.zeros((Hn, n)), np.zeros((Hn, n)), np.zeros((Hn, 6)),
         np.zeros((Hn, 4)))
    W = workspace(nq)
    x = x0.copy()
    xi = observer_init(P, C, x0)  # started so that D(0) = 0
    acc = np.zeros(NA + 12 + 2 * nq)
    acc[A_Z0] = x0[2]
    acc[A_ZL] = x0[2]
    ring = np.zeros(int(LAST_S / Ts) + 3)
    k, resume = 0, 0
    while True:
        k, code = loop_kernel(P, C, Ts, N, n_sub, bounds, record, W, x, xi, H, acc, ring, k,
                              resume)
        if code < 0:
            break
        finish_allocation(C, W, code)
        resume = 1
    status = int(acc[A_STATUS])
    last = int(acc[A_LAST])
    Wr = ring.size
    out = np.zeros(NF + 12 + 2 * nq)
    cnt = max(last + 1.0, 1.0)
    t_last = last * Ts
    s_late = 0.0
    n_late = 0
    for k in range(max(0, last - Wr + 1), last + 1):
        if k * Ts >= t_last - LAST_S:
            s_late += ring[k % Wr]
            n_late += 1
    n_late = max(n_late, 1)  # none when the case failed at its first sample
    out[0] = status
    out[1] = last
    out[2] = math.sqrt(acc[A_SPOS] / cnt)
    out[3] = math.sqrt(s_late / n_late)
    out[4] = acc[A_POS]
    out[5] = acc[A_MPOS]
    out[6] = math.sqrt(acc[A_SYAW] / cnt)
    out[7] = acc[A_YAW]
    out[8] = acc[A_TH]
    out[9] = acc[A_MTH]
    out[10] = -(acc[A_ZL] - acc[A_Z0])
    out[11] = acc[A_MZ]
    out[12] = acc[A_NSATANY] / cnt
    out[13] = acc[A_NSAT] / (6 * cnt)
    out[14] = acc[A_SF] / cnt
    tot = 0.0
    for i in range(6):
        tot += acc[NA + i]
    out[15] = math.sqrt(tot / (6 * cnt))
    out[16] = acc[A_DM] / 6
    mx = 0.0
    for i in range(6):
        out[NF + i] = math.sqrt(acc[NA + i] / cnt)
        out[NF + 6 + i] = acc[NA + 6 + i]
        mx = max(mx, acc[NA + 6 + i])
    out[17] = mx
    for j in range(nq):
        out[NF + 12 + j] = math.sqrt(acc[NA + 12 + j] / cnt)
        out[NF + 12 + nq + j] = acc[NA + 12 + nq + j]
    return (*H, out, status, last, x)


def run_loop(P, C, x0, Ts, n_steps, n_sub, bounds):
    """Simulate n_steps samples from x0, every history kept (see :func:`drive`).

    Returns
    -------
    tuple of arrays (length n_steps + 1 in time; rows after a stop are left zero)
    and (status, last_good_index, final state).
    """
    r = drive(P, C, x0, Ts, n_steps, n_sub, bounds, 1)
    return (*r[:13], *r[14:])

