"""The metrics of a run, defined once: accumulated at every sample inside the loop.

The single case (pipeline.sim.simulate, which stores them in its Dataset) and the
batch (pipeline.sim.batch, which keeps nothing else) read the same numbers, computed
by the same compiled code at the same samples (the last good one included, nothing
after a stop); pipeline.metrics.case_metrics adds what needs the histories.

Per sample k (t = k Ts) with the position error against the track p0 + v t (also
when a guidance command is tracked) and the yaw error against the track's heading:
RMS, final and largest position error; the RMS over the last 100 s (a ring buffer
of the squared error: the run's end is known only when it stops); RMS and final yaw
error; final and largest |pitch|; the altitude change (up positive) and its largest
magnitude; the fraction of samples with any propeller at a limit and the mean
fraction of propellers at a limit; the mean total applied thrust; the mount
displacements |d_i| (RMS over mounts and time, final mean over mounts, largest);
per mount the RMS and largest |d_i|; per modal coordinate the RMS and largest |q|;
after the transient (the first TRANSIENT_S seconds, or the first half of a run planned
shorter than 2 TRANSIENT_S), the RMS (over samples and components) of the thrust's
applied wrench, of the theoretical fault (what the controller's model of the thrust
misses) and of the observer's error against it (D minus the fault), each split into
forces (N), moments (N m) and modal forces (N kg^-1/2; 0 for a rigid plant, which has
none); NaN only when the run stopped before the window.
"""

from __future__ import annotations

import math

from ..core.geometry import modal_sum
from ..core.jit import helper
from ..core.layout import MODES

(M_STATUS, M_LAST, M_RMS_POS, M_RMS_POS_LAST, M_FINAL_POS, M_MAX_POS, M_RMS_YAW, M_FINAL_YAW,
 M_FINAL_PITCH, M_MAX_PITCH, M_ALT, M_MAX_ALT, M_SAT, M_SAT_PROP, M_THRUST, M_RMS_DISP,
 M_FINAL_DISP, M_MAX_DISP, M_WRENCH) = range(19)
"""The positions of the run-wide metrics in the metrics array; M_WRENCH starts the nine
wrench metrics (applied, fault, observer error; each forces, moments, modal forces)."""
METRICS = (
    (M_STATUS, "status_code", "1", "why the run stopped (pipeline.sim.loop.STATUS)"),
    (M_LAST, "last_index", "1", "the last good sample"),
    (M_RMS_POS, "rms_position_error_m", "m", "RMS position error against the track"),
    (M_RMS_POS_LAST, "rms_position_error_last100s_m", "m",
     "RMS position error over the last 100 s"),
    (M_FINAL_POS, "final_position_error_m", "m", "position error at the last sample"),
    (M_MAX_POS, "max_position_error_m", "m", "largest position error"),
    (M_RMS_YAW, "rms_yaw_error_rad", "rad", "RMS heading error against the track's"),
    (M_FINAL_YAW, "final_yaw_error_rad", "rad", "heading error at the last sample"),
    (M_FINAL_PITCH, "final_pitch_rad", "rad", "pitch at the last sample"),
    (M_MAX_PITCH, "max_abs_pitch_rad", "rad", "largest |pitch|"),
    (M_ALT, "altitude_change_m", "m", "altitude change, up positive, at the last sample"),
    (M_MAX_ALT, "max_altitude_change_m", "m", "largest |altitude change|"),
    (M_SAT, "saturation_fraction", "1", "fraction of samples with a propeller at a limit"),
    (M_SAT_PROP, "saturation_fraction_per_propeller", "1",
     "mean fraction of the propellers at a limit"),
    (M_THRUST, "thrust_effort_N", "N", "mean total applied thrust"),
    (M_RMS_DISP, "rms_disp_mean_m", "m", "RMS mount displacement over mounts and time"),
    (M_FINAL_DISP, "final_disp_mean_m", "m", "mean mount displacement at the last sample"),
    (M_MAX_DISP, "max_disp_m", "m", "largest mount displacement"),
    (M_WRENCH, "applied_rms_force_N", "N", "RMS applied thrust force after the transient"),
    (M_WRENCH + 1, "applied_rms_moment_N_m", "N m", "RMS applied thrust moment"),
    (M_WRENCH + 2, "applied_rms_modal", "N kg-1/2", "RMS applied modal thrust force"),
    (M_WRENCH + 3, "fault_rms_force_N", "N", "RMS force the controller's model misses"),
    (M_WRENCH + 4, "fault_rms_moment_N_m", "N m", "RMS moment the controller's model misses"),
    (M_WRENCH + 5, "fault_rms_modal", "N kg-1/2",
     "RMS modal force the controller's model misses"),
    (M_WRENCH + 6, "observer_rms_error_force_N", "N", "RMS observer error, forces"),
    (M_WRENCH + 7, "observer_rms_error_moment_N_m", "N m", "RMS observer error, moments"),
    (M_WRENCH + 8, "observer_rms_error_modal", "N kg-1/2", "RMS observer error, modal"),
)
"""The run-wide metrics, defined once: position in the metrics array, name, unit, meaning
(then per mount and per mode, :func:`names`). pipeline.metrics and the Datasets read the
names from here."""
FIXED = tuple(name for _, name, _, _ in METRICS)
"""The run-wide metrics' names, in the order of the metrics array."""
NF = len(FIXED)
WRENCH_NAMES = FIXED[M_WRENCH:]
"""The nine wrench metrics (after the transient)."""
LAST_S = 100.0
"""The window of ``rms_position_error_last100s_m`` (s)."""
TRANSIENT_S = 20.0
"""The wrench metrics (applied, fault, observer error) start after this (s), or after
half the planned run when that is shorter: the observer's own start-up (D(0) = 0) is
not its error."""

BIG = 1e150
"""Wrench components are clipped at this before they are squared (a diverging observer's
estimate reaches 1e300 before the loop stops it)."""

# accumulators (the array ``acc``), then per mount s_d, m_d (n_prop each), per mode s_q, m_q
(A_SPOS, A_MPOS, A_SYAW, A_MTH, A_MZ, A_NSATANY, A_NSAT, A_SF, A_POS, A_YAW, A_TH, A_DM, A_ZL,
 A_Z0, A_STATUS, A_LAST, A_TW, A_NW, A_W) = range(19)
NA = A_W + 9
"""A_TW: the start of the wrench window (s); A_NW: the samples in the wrench window;
A_W ..: the sums of squares of the applied wrench, the fault and the observer error
(forces, moments, modal forces each)."""


def names(propellers: list[str], modes: list[str]) -> list[str]:
    """Names of the metrics array's entries."""
    return [*FIXED, *[f"rms_disp_{p}_m" for p in propellers],
            *[f"max_disp_{p}_m" for p in propellers], *[f"rms_{m}" for m in modes],
            *[f"max_abs_{m}" for m in modes]]


@helper
def n_metrics(n_prop, nq):
    """The number of the loop's metrics for n_prop propellers and nq modes (METRICS, then
    per propeller and per mode)."""
    return NF + 2 * n_prop + 2 * nq


@helper
def n_accumulators(n_prop, nq):
    """The size of the loop's metric accumulators for n_prop propellers and nq modes."""
    return NA + 2 * n_prop + 2 * nq


@helper
def ring_size(Ts):
    """The length of the ring buffer holding the last LAST_S seconds of samples at Ts (s)."""
    return int(LAST_S / Ts) + 3


@helper
def transient_s(duration_s):
    """Start of the wrench window of a run planned for duration_s (s)."""
    return min(TRANSIENT_S, 0.5 * duration_s)


@helper
def metrics_start(acc, z0, duration_s):
    """Start the accumulators ``acc`` at the initial altitude z0 (m) for a run of
    duration_s (s): the transient window the steady metrics skip."""
    acc[A_Z0] = z0
    acc[A_ZL] = z0
    acc[A_TW] = transient_s(duration_s)


@helper
def metrics_update(acc, ring, k, t, reference, X, x, Tv, sat, phi, nq, W, D):
    """Add sample k (time t; measured channels X, plant state x, applied thrust Tv and its
    flags sat) to the accumulators; phi (n_prop, 3, nq): the plant's mount shapes; W (3,
    6 + nq): the applied wrench, the theoretical fault, (unused); D: the observer's
    estimate (zero without an observer)."""
    p0 = reference.p0
    v = reference.v
    e0 = (p0[0] + v[0] * t) - X[0]
    e1 = (p0[1] + v[1] * t) - X[1]
    e2 = (p0[2] + v[2] * t) - X[2]
    p2 = e0 * e0 + e1 * e1 + e2 * e2
    pos = math.sqrt(p2)
    acc[A_POS] = pos
    acc[A_SPOS] += p2
    acc[A_MPOS] = max(acc[A_MPOS], pos)
    ring[k % ring.size] = p2
    yaw = (reference.psi - X[5] + math.pi) % (2 * math.pi) - math.pi
    acc[A_YAW] = yaw
    acc[A_SYAW] += yaw * yaw
    acc[A_TH] = X[4]
    acc[A_MTH] = max(acc[A_MTH], abs(X[4]))
    zl = x[2]
    acc[A_ZL] = zl
    acc[A_MZ] = max(acc[A_MZ], abs(zl - acc[A_Z0]))
    n_prop = Tv.shape[0]
    any_sat = 0.0
    dm = 0.0
    for i in range(n_prop):
        acc[A_NSAT] += sat[i]
        if sat[i] != 0.0:
            any_sat = 1.0
        acc[A_SF] += math.hypot(Tv[i, 0], Tv[i, 1])
        d2 = 0.0
        for a in range(3):
            s = modal_sum(phi, i, a, x, MODES, nq)
            d2 += s * s
        acc[NA + i] += d2
        acc[NA + n_prop + i] = max(acc[NA + n_prop + i], math.sqrt(d2))
        dm += math.sqrt(d2)
    acc[A_DM] = dm
    acc[A_NSATANY] += any_sat
    o = NA + 2 * n_prop
    for j in range(nq):
        qj = x[MODES + j]
        acc[o + j] += qj * qj
        acc[o + nq + j] = max(acc[o + nq + j], abs(qj))
    if t >= acc[A_TW]:
        acc[A_NW] += 1.0
        for r in range(W.shape[1]):
            part = 0 if r < 3 else (1 if r < 6 else 2)
            # clipped at BIG, so that a diverging observer's squares stay finite
            e = max(-BIG, min(BIG, D[r] - W[1, r]))
            w0 = max(-BIG, min(BIG, W[0, r]))
            w1 = max(-BIG, min(BIG, W[1, r]))
            acc[A_W + part] += w0 * w0
            acc[A_W + 3 + part] += w1 * w1
            acc[A_W + 6 + part] += e * e
    acc[A_LAST] = k


@helper
def metrics_final(acc, ring, Ts, n_prop, nq, out):
    """The metrics array (FIXED, then per mount RMS and largest |d_i|, per mode RMS and
    largest |q|) from the accumulators, into out."""
    status = acc[A_STATUS]
    last = int(acc[A_LAST])
    cnt = max(last + 1.0, 1.0)  # a case that failed at its first sample completed none
    Wr = ring.size
    t_last = last * Ts
    s_late = 0.0
    n_late = 0
    for k in range(max(0, last - Wr + 1), last + 1):
        if k * Ts >= t_last - LAST_S:
            s_late += ring[k % Wr]
            n_late += 1
    n_late = max(n_late, 1)
    np_ = max(n_prop, 1)
    out[M_STATUS] = status
    out[M_LAST] = last
    out[M_RMS_POS] = math.sqrt(acc[A_SPOS] / cnt)
    out[M_RMS_POS_LAST] = math.sqrt(s_late / n_late)
    out[M_FINAL_POS] = acc[A_POS]
    out[M_MAX_POS] = acc[A_MPOS]
    out[M_RMS_YAW] = math.sqrt(acc[A_SYAW] / cnt)
    out[M_FINAL_YAW] = acc[A_YAW]
    out[M_FINAL_PITCH] = acc[A_TH]
    out[M_MAX_PITCH] = acc[A_MTH]
    out[M_ALT] = -(acc[A_ZL] - acc[A_Z0])
    out[M_MAX_ALT] = acc[A_MZ]
    out[M_SAT] = acc[A_NSATANY] / cnt
    out[M_SAT_PROP] = acc[A_NSAT] / (np_ * cnt)
    out[M_THRUST] = acc[A_SF] / cnt
    tot = 0.0
    mx = 0.0
    for i in range(n_prop):
        tot += acc[NA + i]
        out[NF + i] = math.sqrt(acc[NA + i] / cnt)
        out[NF + n_prop + i] = acc[NA + n_prop + i]
        mx = max(mx, acc[NA + n_prop + i])
    out[M_RMS_DISP] = math.sqrt(tot / (np_ * cnt))
    out[M_FINAL_DISP] = acc[A_DM] / np_
    out[M_MAX_DISP] = mx
    nw = acc[A_NW]
    for g in range(3):  # applied, fault, observer error
        for part in range(3):  # forces (3 rows), moments (3), modal forces (nq)
            rows = 3 if part < 2 else nq
            if nw <= 0:  # the run stopped before the window
                out[M_WRENCH + 3 * g + part] = math.nan
            elif rows == 0:  # a rigid plant has no modal forces
                out[M_WRENCH + 3 * g + part] = 0.0
            else:
                out[M_WRENCH + 3 * g + part] = math.sqrt(acc[A_W + 3 * g + part] / (nw * rows))
    o = NA + 2 * n_prop
    for j in range(nq):
        out[NF + 2 * n_prop + j] = math.sqrt(acc[o + j] / cnt)
        out[NF + 2 * n_prop + nq + j] = acc[o + nq + j]
