"""Many cases integrated together: compiled, in parallel over cases, metrics only.

``run_batch(manifest, table, basis, cases)`` sets every case up as
:func:`pipeline.sim.simulate.prepare` does (plants and LQR designs shared
through its cache: one aerodynamic table in memory however many cases), then
runs them on one thread per core: each thread takes the next few cases when it
is free (dynamic scheduling, so early-stopping cases do not leave a thread
idle) and runs each through the single-case loop itself,
:func:`pipeline.sim.loop.drive` without its histories, which releases the GIL.
It is the very compiled function :func:`pipeline.sim.simulate.simulate` calls,
so a batch case's trajectory and metrics are the single case's, bit for bit, on
any machine (issue 14: no second compiled copy of the loop whose machine code
could differ). The run logs its progress. An interrupt (Ctrl-C) or a failing
thread stops the others after the cases they are running (a few seconds).

One case never takes the batch down (issue 14): a case that fails numerically
inside the loop ends as a flagged stop (its ``status`` and ``stop_reason``), and
a case whose setup fails numerically (:class:`pipeline.errors.NumericalError`:
an LQR design that does not exist at that parameter point) gets a row with its
reason and no simulation. Input errors (a misspelt option) still stop the
batch: they would fail every case alike.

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

import numpy as np
import pandas as pd

from ..errors import NumericalError
from ..options import CaseOptions
from .loop import OK, STATUS
from .run_metrics import names as metric_names
from .simulate import SETUP_FAILED, prepare, run, stop_reason

log = logging.getLogger(__name__)


def _run_case(setup) -> tuple[np.ndarray, int, int, np.ndarray]:
    """One prepared case through :func:`pipeline.sim.loop.drive` without histories:
    (metrics row, status, last good index, final state)."""
    r = run(setup, 0)
    return r.metrics, int(r.status), int(r.last), r.x


def cores() -> int:
    """Cores this process may run on (a SLURM or taskset allocation included)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _run_parallel(run, n: int, threads: int) -> None:
    """``run(i)`` for i in 0 .. n - 1 on ``threads`` threads, a few cases at a time
    each (dynamic scheduling), logging progress about every 10 %."""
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
                for i in range(lo, hi):
                    run(i)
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
    """Names of the metrics the loop returns (pipeline.sim.run_metrics)."""
    return metric_names(props, modes)


def run_batch(vehicle, table, basis, cases: list[CaseOptions], names: list[str] | None = None,
              threads: int | None = None) -> pd.DataFrame:
    """Metrics of many cases (one row each, in order), integrated by the compiled loop
    on threads.

    Every case must use the same dataset (one vehicle and modal basis). ``threads``:
    threads (default: one per core this process may use, :func:`cores`; never more
    than cases). The frame's ``attrs`` hold the setup and compiled-run wall times (s).
    """
    names = names or [f"case_{i}" for i in range(len(cases))]
    if len(names) != len(cases):
        raise ValueError("one name per case")
    t0 = time.perf_counter()
    cache: dict = {}
    setups: list = []
    failed: dict[int, str] = {}
    for i, c in enumerate(cases):
        try:
            setups.append(prepare(vehicle, table, basis, c, cache, name=names[i]))
        except NumericalError as exc:  # this case alone: flagged, the batch goes on
            failed[i] = f"{SETUP_FAILED}: {exc}"
            log.warning("case %s: %s", names[i], failed[i])
            setups.append(None)
    t_setup = time.perf_counter() - t0
    modes = [str(m) for m in basis["mode"].values]
    cols = columns(vehicle.propeller_names, modes)
    if not cases:
        return pd.DataFrame(columns=["case", *cols])
    threads = max(1, min(int(threads or cores()), len(cases)))
    out = np.full((len(cases), len(cols)), np.nan)
    status = np.full(len(cases), OK)
    last = np.zeros(len(cases), int)
    xf: list = [None] * len(cases)

    def one(i: int) -> None:
        if setups[i] is None:
            return
        out[i], status[i], last[i], xf[i] = _run_case(setups[i])

    t1 = time.perf_counter()
    first = next((s for s in setups if s is not None), None)
    if first is not None:  # the loop compiled (or loaded from the cache) here, once
        import dataclasses

        r = first.resolved
        run(dataclasses.replace(first, resolved=dataclasses.replace(r, n_steps=1)), 0)
    _run_parallel(one, len(cases), threads)
    t_run = time.perf_counter() - t1
    df = pd.DataFrame(out, columns=cols)
    df.pop("status_code")
    df.pop("last_index")
    Ts = np.array([c.Ts_s for c in cases], float)
    bad = np.array([i in failed for i in range(len(cases))])
    stat, reasons = [], []
    for i in range(len(cases)):
        if bad[i]:
            stat.append(SETUP_FAILED)
            reasons.append(failed[i])
        else:
            stat.append(STATUS[int(status[i])])
            reasons.append(stop_reason(int(status[i]), (last[i] + 1) * Ts[i], xf[i],
                                       setups[i].resolved))
    ok = ~bad & (status == OK)
    df.insert(0, "case", names)
    df.insert(1, "controller", [str(c.controller) for c in cases])
    df.insert(2, "status", stat)
    df.insert(3, "completed", ok)
    df.insert(4, "simulated_s", np.where(bad, 0.0, np.maximum(last, 0) * Ts))
    df.insert(5, "stopped_at_s", np.where(ok, np.nan, np.where(bad, 0.0, (last + 1) * Ts)))
    df.insert(6, "stop_reason", reasons)
    df.attrs.update({"setup_s": t_setup, "run_s": t_run})
    return df
