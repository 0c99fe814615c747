"""Many cases integrated together: compiled, in parallel over cases, metrics only.

``run_batch(manifest, table, basis, cases)`` sets every case up as
:func:`pipeline.sim.simulate.prepare` does (plants and LQR designs shared
through its cache: one aerodynamic table in memory however many cases), then
runs them in a compiled loop over cases (:func:`_run_cases`, compiled without
the GIL), on one thread per core: each thread takes the next few cases of the
batch when it is free (dynamic scheduling, so early-diverging cases do not
leave a thread idle), and the run logs its progress. Each case runs the
single-case loop itself (:func:`pipeline.sim.loop.drive`, without its
histories), so its trajectory is the one
:func:`pipeline.sim.simulate.simulate` computes, bit for bit.

Threads over a ``nogil`` compiled loop rather than ``numba.prange``: 22-33 %
faster in A/B runs (docs/benchmarks.md), and the parallel kernel's first
compile took 140-180 s on top of the loop's. An interrupt (Ctrl-C) or a failing
thread stops the others after the cases they are running (a few seconds).

No history is kept (1,000 cases x 300 s at 100 Hz would be gigabytes): the
metrics are accumulated at every sample inside the loop with the definitions
of :func:`pipeline.metrics.case_metrics` (listed in pipeline.sim.loop).

Not computed (they need the histories): observer-error metrics, correlations,
steady (last-50 s) means. ``on_divergence: fail`` does not fail a batch: the
status column says what happened.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
import pandas as pd
from numba.typed import List

from .loop import FIXED, OK, drive
from .simulate import STATUS, CaseOptions, prepare

log = logging.getLogger(__name__)


@numba.njit(cache=True, nogil=True)
def _run_cases(Ps, Cs, X0, Ts, n_steps, n_sub, bounds, out, lo, hi):
    """Cases lo .. hi - 1 through the single-case loop (no histories), their metrics
    into the rows out[lo:hi]; runs without the GIL, so threads share one batch."""
    for i in range(lo, hi):
        out[i] = drive(Ps[i], Cs[i], X0[i], Ts[i], n_steps[i], n_sub[i], bounds[i], 0)[13]


def cores() -> int:
    """Cores this process may run on (a SLURM or taskset allocation included)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _run_parallel(args, out, threads: int) -> None:
    """:func:`_run_cases` over every row of out on ``threads`` threads, a few cases at a
    time each (dynamic scheduling), logging progress about every 10 %."""
    n = out.shape[0]
    _run_cases(*args, out, 0, 0)  # compiled (or loaded from the cache) here, once
    step = max(1, min(8, n // (4 * threads)))
    nxt = iter(range(0, n, step))
    lock = threading.Lock()
    stop = threading.Event()  # set on an interrupt or a failure: take no more cases
    done = [0, 0.0]  # cases finished, fraction last logged
    t0 = time.perf_counter()

    def work() -> None:
        try:
            while not stop.is_set():
                with lock:
                    lo = next(nxt, None)
                if lo is None:
                    return
                hi = min(n, lo + step)
                _run_cases(*args, out, lo, hi)
                with lock:
                    done[0] += hi - lo
                    if (n >= 20 and done[0] / n >= done[1] + 0.1) or done[0] == n:
                        done[1] = done[0] / n
                        el = time.perf_counter() - t0
                        log.info("batch: %d/%d cases, %.0f s, about %.0f s to go", done[0], n,
                                 el, el * (n - done[0]) / done[0])
        except BaseException:
            stop.set()
            raise

    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="batch") as ex:
        futures = [ex.submit(work) for _ in range(threads)]
        try:
            for f in futures:
                f.result()  # re-raised here if a thread failed
        except BaseException:  # KeyboardInterrupt included: the threads stop taking cases
            stop.set()
            raise


def columns(props: list[str], modes: list[str]) -> list[str]:
    """Names of the metrics :func:`pipeline.sim.loop.drive` returns (record 0)."""
    return [*FIXED, *[f"rms_disp_{p}_m" for p in props], *[f"max_disp_{p}_m" for p in props],
            *[f"rms_{m}" for m in modes], *[f"max_abs_{m}" for m in modes]]


def run_batch(manifest, table, basis, cases: list[CaseOptions], names: list[str] | None = None,
              threads: int | None = None) -> pd.DataFrame:
    """Metrics of many cases (one row each, in order), integrated by a compiled loop
    over cases on threads.

    Every case must use the same dataset (one modal basis). ``threads``: threads
    (default: one per core this process may use, :func:`cores`; never more than cases).
    The frame's ``attrs`` hold the setup and compiled-run wall times (s).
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
    threads = max(1, min(int(threads or cores()), len(cases)))
    t1 = time.perf_counter()
    out = np.zeros((len(cases), len(cols)))
    _run_parallel((Ps, Cs, np.array(x0s), np.array(ts, float), np.array(steps, np.int64),
                   np.array(subs, np.int64), np.array(bnds, float)), out, threads)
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
