"""Warm numba's cache before the simulation jobs run in parallel.

A cold cache (a fresh clone, or any edit to the compiled code: the cache is keyed by its
sources, pipeline._numba_cache_dir) makes every parallel job compile the same kernels,
on every core at once. The workflow's ``warm_cache`` job runs first instead: a few
samples of one case per compiled path (the single-case loop with and without the
controller's own model, the constrained allocator, the LQR, the batch) and one
linearisation of the analysis stage (the Python-facing steps it calls: the controller's
sample, the observer's update, an RK4 step), so that every later job loads the compiled
code from disk.

The first path compiles nearly everything (about a minute on one core): each compiled
function is logged as it finishes, so the log shows progress while it runs.
"""

from __future__ import annotations

import logging
import time

from numba.core import event

from .options import CaseOptions
from .sim.batch import run_batch
from .sim.simulate import simulate

log = logging.getLogger(__name__)

CASES = {
    "sec": {"controller": "sec"},
    "ttc_paper_plant": {"controller": "ttc", "thrust_model": "paper", "mount_shapes": "axis"},
    "constrained": {"controller": "sec", "allocation": "constrained"},
    "prioritized": {"controller": "sec", "allocation": "prioritized"},
    "lqr": {"controller": "lqr", "allocation": "constrained"},
    "eso": {"controller": "sec", "observer_type": "eso"},
}
"""One case per compiled path of the loop (a few samples each)."""
DURATION_S = 0.05
ANALYSIS = "analysis"
"""The path of the linear analysis (pipeline.analysis.model.linearize of one case)."""
ANALYSIS_CASE = {"controller": "sec"}
ANALYSIS_SPEED_M_S = 5.0


class _Progress(event.Listener):
    """Logs each function numba compiles (not those it loads from the cache) as it
    finishes, with its compile time (nested: a kernel's time includes its callees')."""

    def __init__(self) -> None:
        self.started: dict[int, float] = {}
        self.count = 0

    def on_start(self, ev) -> None:
        self.started[id(ev.data["dispatcher"])] = time.perf_counter()

    def on_end(self, ev) -> None:
        d = ev.data["dispatcher"]
        t = time.perf_counter() - self.started.pop(id(d), time.perf_counter())
        self.count += 1
        log.info("compiled %s.%s (%.1f s)", d.py_func.__module__.rsplit(".", 1)[-1],
                 d.py_func.__name__, t)


def _analysis(vehicle, table, basis) -> str:
    """One linearisation of the analysis stage: the Python-facing steps it calls."""
    from .analysis.model import linearize, operating_point

    op = operating_point(vehicle, table, basis, CaseOptions.from_dict(ANALYSIS_CASE),
                         ANALYSIS_SPEED_M_S, "redesign", {})
    lin = linearize(op)
    return f"{lin.A.shape[0]} states"


def warm(vehicle, table, basis) -> dict[str, float]:
    """Run each of :data:`CASES` for a few samples, singly and batched, and one
    linearisation (:data:`ANALYSIS`); the wall time of each (s), which is the compile
    time on a cold cache."""
    out: dict[str, float] = {}
    # a warm-up, not a study: flown at the default track's speed whatever the table's
    # range (a case outside it would be refused at setup, pipeline.sim.table_range)
    opts = {n: CaseOptions.from_dict({**d, "duration_s": DURATION_S, "outside_table": "flag"})
            for n, d in CASES.items()}
    progress = _Progress()
    t_all = time.perf_counter()
    log.info("compiling the simulation's paths (or loading them from the cache): %s, "
             "batch, %s", ", ".join(opts), ANALYSIS)
    with event.install_listener("numba:compile", progress):
        for name, o in opts.items():
            log.info("path %s ...", name)
            t0 = time.perf_counter()
            res = simulate(vehicle, table, basis, o, name=name)
            out[name] = time.perf_counter() - t0
            log.info("compiled path %s: %.1f s (%s)", name, out[name], res.status)
        log.info("path batch ...")
        t0 = time.perf_counter()
        run_batch(vehicle, table, basis, list(opts.values()), list(opts), threads=1)
        out["batch"] = time.perf_counter() - t0
        log.info("compiled path batch: %.1f s", out["batch"])
        log.info("path %s ...", ANALYSIS)
        t0 = time.perf_counter()
        what = _analysis(vehicle, table, basis)
        out[ANALYSIS] = time.perf_counter() - t0
        log.info("compiled path %s: %.1f s (%s)", ANALYSIS, out[ANALYSIS], what)
    log.info("%d functions compiled, the rest loaded from the cache; %.1f s in all",
             progress.count, time.perf_counter() - t_all)
    return out
