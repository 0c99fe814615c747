"""Warm numba's cache before the simulation jobs run in parallel.

A cold cache (a fresh clone, or any edit to the compiled code: the cache is keyed by its
sources, pipeline._numba_cache_dir) makes every parallel job compile the same kernels,
on every core at once. The workflow's ``warm_cache`` job runs first instead: a few
samples of one case per compiled path (the single-case loop with and without the
controller's own model, the constrained allocator, the LQR, the batch), so that every
later job loads the compiled code from disk.
"""

from __future__ import annotations

import logging
import time

from ..options import CaseOptions
from .batch import run_batch
from .simulate import simulate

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


def warm(vehicle, table, basis) -> dict[str, float]:
    """Run each of :data:`CASES` for a few samples, singly and batched; the wall time of
    each (s), which is the compile time on a cold cache."""
    out: dict[str, float] = {}
    # a warm-up, not a study: flown at the default track's speed whatever the table's
    # range (a case outside it would be refused at setup, pipeline.sim.table_range)
    opts = {n: CaseOptions.from_dict({**d, "duration_s": DURATION_S, "outside_table": "flag"})
            for n, d in CASES.items()}
    for name, o in opts.items():
        t0 = time.perf_counter()
        res = simulate(vehicle, table, basis, o, name=name)
        out[name] = time.perf_counter() - t0
        log.info("compiled path %s: %.1f s (%s)", name, out[name], res.status)
    t0 = time.perf_counter()
    run_batch(vehicle, table, basis, list(opts.values()), list(opts), threads=1)
    out["batch"] = time.perf_counter() - t0
    log.info("compiled path batch: %.1f s", out["batch"])
    return out
