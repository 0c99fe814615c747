"""Many cases integrated together: compiled, in parallel over cases, metrics only.

``run_batch(manifest, table, basis, cases)`` sets every case up as
:func:`pipeline.sim.simulate.prepare` does (plants and LQR designs shared
through its cache: one aerodynamic table in memory however many cases), then
runs all of them in one compiled call, ``numba.prange`` over the cases
(dynamic scheduling, one case per work item, so early-diverging cases do not
leave a thread idle). Each case runs the single-case loop itself
(:func:`pipeline.sim.loop.drive`, without its histories), so its trajectory
is the one :func:`pipeline.sim.simulate.simulate` computes, bit for bit.

No history is kept (1,000 cases x 300 s at 100 Hz would be gigabytes): the
metrics are accumulated at every sample inside the loop with the definitions
of :func:`pipeline.metrics.case_metrics` (listed in pipeline.sim.loop).

Not computed (they need the histories): observer-error metrics, correlations,
steady (last-50 s) means. ``on_divergence: fail`` does not fail a batch: the
status column says what happened.
"""

from __future__ import annotations

import time

import numba
import numpy as np
import pandas as pd
from numba.typed import List

from .loop import FIXED, OK, run_metrics
from .simulate import STATUS, CaseOptions, prepare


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
