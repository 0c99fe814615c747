"""Many cases integrated together: compiled, in parallel over cases, metrics only.

``run_batch(manifest, table, basis, cases)`` sets every case up as
:func:`pipeline.sim.simulate.prepare` does (plants and LQR designs shared
through its cache: one aerodynamic table in memory however many cases), then
runs all of them in one compiled call, ``numba.prange`` over the cases
(dynamic scheduling, one case per work item, so early-diverging cases do not
leave a thread idle). Each case runs exactly the single-case loop's sample
body (``control_step_warm`` then :func:`pipeline.sim.loop.advance` and
:func:`pipeline.sim.loop.check`), so its trajectory is the one
:func:`pipeline.sim.simulate.simulate` computes, bit for bit.

No history is kept (1,000 cases x 300 s at 100 Hz would be gigabytes): the
metrics are accumulated at every sample inside the loop with the definitions
of :func:`pipeline.metrics.case_metrics` (same samples, the last good one
included, nothing after a stop): RMS/final/max position error (the track
X_ref, also under guidance), RMS/final yaw error, final and max |pitch|,
altitude change, saturation fractions, thrust effort, per-mount RMS and max
|d_i|, per-mode RMS and max |q|, status and divergence time. The RMS over
the last 100 s uses a ring buffer of the squared position error (the run's
end is known only when it stops).

Not computed (they need the histories): observer-error metrics, correlations,
steady (last-50 s) means. ``on_divergence: fail`` does not fail a batch: the
status column says what happened.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np
import pandas as pd
from numba.typed import List

from .control import control_step_warm, observer_init
from .loop import OK, advance, check
from .simulate import STATUS, CaseOptions, prepare

FIXED = ("status_code", "last_index", "rms_position_error_m", "rms_position_error_last100s_m",
         "final_position_error_m", "max_position_error_m", "rms_yaw_error_rad",
         "final_yaw_error_rad", "final_pitch_rad", "max_abs_pitch_rad", "altitude_change_m",
         "max_altitude_change_m", "saturation_fraction", "saturation_fraction_per_propeller",
         "thrust_effort_N", "rms_disp_mean_m", "final_disp_mean_m", "max_disp_m")
NF = len(FIXED)
LAST_S = 100.0


@numba.njit(cache=True)
def run_metrics(P, C, x0, Ts, n_steps, n_sub, bounds):
    """One case through the single-case sample body, metrics accumulated (FIXED, then
    per mount RMS |d| (6), max |d| (6), per mode RMS q (nq), max |q| (nq))."""
    nq = P.nq
    n = 6 + nq
    N = n_steps + 1
    out = np.zeros(NF + 12 + 2 * nq)
    W = int(LAST_S / Ts) + 3
    ring = np.zeros(W)
    x = x0.copy()
    xi = observer_init(P, C, x0)
    V = np.eye(n)
    tv = np.zeros((6, 2))
    status = OK
    last = 0
    z0 = x0[2]
    s_pos = 0.0
    m_pos = 0.0
    s_yaw = 0.0
    m_th = 0.0
    m_z = 0.0
    n_sat_any = 0.0
    n_sat = 0.0
    s_f = 0.0
    s_d = np.zeros(6)
    m_d = np.zeros(6)
    s_q = np.zeros(nq)
    m_q = np.zeros(nq)
    pos = 0.0
    yaw = 0.0
    th = 0.0
    dm = 0.0
    zl = z0
    for k in range(N):
        t = k * Ts
        _tc, tv, s, _fc, B, _D, _xc, xm, V = control_step_warm(P, C, t, x, xi, V, tv)
        # the track (X_ref of the Dataset, also when a guidance command is tracked)
        e0 = (C.p0[0] + C.v_ref[0] * t) - xm[0]
        e1 = (C.p0[1] + C.v_ref[1] * t) - xm[1]
        e2 = (C.p0[2] + C.v_ref[2] * t) - xm[2]
        p2 = e0 * e0 + e1 * e1 + e2 * e2
        pos = math.sqrt(p2)
        s_pos += p2
        m_pos = max(m_pos, pos)
        ring[k % W] = p2
        yaw = (C.psi_ref - xm[5] + math.pi) % (2 * math.pi) - math.pi
        s_yaw += yaw * yaw
        th = xm[4]
        m_th = max(m_th, abs(th))
        zl = x[2]
        m_z = max(m_z, abs(zl - z0))
        any_sat = 0.0
        dm = 0.0
        for i in range(6):
            n_sat += s[i]
            if s[i] != 0.0:
                any_sat = 1.0
            s_f += math.hypot(tv[i, 0], tv[i, 1])
            d2 = 0.0
            for a in range(3):
                acc = 0.0
                for j in range(nq):
                    acc += P.phi_m[i, a, j] * x[13 + j]
                d2 += acc * acc
            s_d[i] += d2
            m_d[i] = max(m_d[i], math.sqrt(d2))
            dm += math.sqrt(d2)
        n_sat_any += any_sat
        for j in range(nq):
            s_q[j] += x[13 + j] * x[13 + j]
            m_q[j] = max(m_q[j], abs(x[13 + j]))
        last = k
        if k == N - 1:
            break
        x, xi = advance(P, C, t, x, xi, B, tv, Ts, n_sub)
        status = check(P, C, x, t + Ts, bounds)
        if status != OK:
            break
    cnt = last + 1.0
    t_last = last * Ts
    s_late = 0.0
    n_late = 0
    for k in range(max(0, last - W + 1), last + 1):
        if k * Ts >= t_last - LAST_S:
            s_late += ring[k % W]
            n_late += 1
    out[0] = status
    out[1] = last
    out[2] = math.sqrt(s_pos / cnt)
    out[3] = math.sqrt(s_late / n_late)
    out[4] = pos
    out[5] = m_pos
    out[6] = math.sqrt(s_yaw / cnt)
    out[7] = yaw
    out[8] = th
    out[9] = m_th
    out[10] = -(zl - z0)
    out[11] = m_z
    out[12] = n_sat_any / cnt
    out[13] = n_sat / (6 * cnt)
    out[14] = s_f / cnt
    tot = 0.0
    for i in range(6):
        tot += s_d[i]
    out[15] = math.sqrt(tot / (6 * cnt))
    out[16] = dm / 6
    mx = 0.0
    for i in range(6):
        out[NF + i] = math.sqrt(s_d[i] / cnt)
        out[NF + 6 + i] = m_d[i]
        mx = max(mx, m_d[i])
    out[17] = mx
    for j in range(nq):
        out[NF + 12 + j] = math.sqrt(s_q[j] / cnt)
        out[NF + 12 + nq + j] = m_q[j]
    return out


@numba.njit(cache=True, parallel=True)
def _run_all(Ps, Cs, X0, Ts, n_steps, n_sub, bounds, ncol):
    n = X0.shape[0]
    out = np.zeros((n, ncol))
    for c in numba.prange(n):
        i = np.int64(c)  # prange's index is unsigned; the typed lists take a signed one
        out[i] = run_metrics(Ps[i], Cs[i], X0[i], Ts[i], n_steps[i], n_sub[i], bounds[i])
    return out


def columns(props: list[str], modes: list[str]) -> list[str]:
    """Names of run_metrics' outputs."""
    return [*FIXED, *[f"rms_disp_{p}_m" for p in props], *[f"max_disp_{p}_m" for p in props],
            *[f"rms_{m}" for m in modes], *[f"max_abs_{m}" for m in modes]]


def run_batch(manifest, table, basis, cases: list[CaseOptions], names: list[str] | None = None,
              threads: int | None = None) -> pd.DataFrame:
    """Metrics of many cases (one row each, in order), integrated in one compiled call.

    Every case must use the same dataset (one modal basis). ``threads``: numba threads
    (default and at most: numba's, every core or NUMBA_NUM_THREADS). The frame's
    ``attrs`` hold the setup and compiled-run wall times (s).
    """
    names = names or [f"case_{i}" for i in range(len(cases))]
    if len(names) != len(cases):
        raise ValueError("one name per case")
    t0 = time.perf_counter()
    cache: dict = {}
    Ps, Cs = List(), List()
    x0s, ts, steps, subs, bnds = [], [], [], [], []
    for c in cases:
        s = prepare(manifest, table, basis, c, cache)
        Ps.append(s.P)
        Cs.append(s.C)
        x0s.append(s.x0)
        ts.append(c.Ts_s)
        steps.append(s.n_steps)
        subs.append(c.substeps)
        bnds.append(s.bounds)
    t_setup = time.perf_counter() - t0
    props = [p["name"] for p in manifest.data["vehicle"]["propellers"]]
    nq = Ps[0].nq if len(cases) else 0
    modes = [str(m) for m in basis["mode"].values][:nq]
    cols = columns(props, modes)
    if not cases:
        return pd.DataFrame(columns=["case", *cols])
    if threads is not None:  # at most the threads numba started with (NUMBA_NUM_THREADS)
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    numba.set_parallel_chunksize(1)
    t1 = time.perf_counter()
    try:
        out = _run_all(Ps, Cs, np.array(x0s), np.array(ts, float), np.array(steps, np.int64),
                       np.array(subs, np.int64), np.array(bnds, float), len(cols))
    finally:
        numba.set_parallel_chunksize(0)
    t_run = time.perf_counter() - t1
    df = pd.DataFrame(out, columns=cols)
    code = df.pop("status_code").astype(int)
    last = df.pop("last_index").astype(int)
    Ts = np.array(ts, float)
    df.insert(0, "case", names)
    df.insert(1, "controller", [c.controller for c in cases])
    df.insert(2, "status", [STATUS[k] for k in code])
    df.insert(3, "completed", code.values == OK)
    df.insert(4, "simulated_s", last.values * Ts)
    df.insert(5, "diverged_at_s", np.where(code.values == OK, np.nan, (last.values + 1) * Ts))
    df.attrs.update({"setup_s": t_setup, "run_s": t_run})
    return df
