"""Benchmark: cost per call of the allocation methods (issue 5 §1).

On demand::

    .venv/bin/python benchmarks/bench_allocation.py

Uses the reference dataset's deformed allocation matrix and a sequence of
slowly varying demands that saturate the propellers (as the closed loop
produces them), the constrained method warm-started from the previous call
like the loop does. Prints microseconds per call and the iterations used.
"""

from __future__ import annotations

import time

import numba
import numpy as np
import xarray as xr

from pipeline.core.geometry import allocation_matrix
from pipeline.core.parts import Allocator, sizes
from pipeline.manifest import load_manifest
from pipeline.options import Allocation
from pipeline.sim.allocation import allocate_into
from pipeline.sim.build import allocation_weights, build_plant, limits_part
from pipeline.sim.scratch import alloc_scratch, controller_state
from pipeline.vehicle import vehicle_from_manifest


@numba.njit(cache=True)
def _run(allocator, limits, B, Fs, state, als):
    n_prop = B.shape[1] // 2
    Tcmd = np.zeros(2 * n_prop)
    Tv = np.zeros((n_prop, 2))
    sat = np.zeros(n_prop)
    for k in range(Fs.shape[0]):
        allocate_into(allocator, limits, B, Fs[k], state, Tcmd, Tv, sat, als, Tcmd)
        state.T[:] = Tv  # the next sample's warm start, as the loop carries it
    return Tv


def _state(nq, n_prop):
    return controller_state(np.zeros(3 * (6 + nq)), nq, n_prop, 0)


def main() -> None:
    v = vehicle_from_manifest(load_manifest("data/raw/reference"))
    table = xr.open_dataset("data/processed/reference/fit/aero_table.nc").load()
    basis = xr.open_dataset("data/processed/reference/fit/modal_basis.nc").load()
    P, _ = build_plant(v, table, basis)
    nq, n_prop = sizes(P)
    rng = np.random.default_rng(0)
    B = allocation_matrix(P.mounts, rng.normal(0, 0.2, nq), 1)
    B0 = allocation_matrix(P.mounts, np.zeros(nq), 0)
    limits = limits_part(v)
    n = 20000
    t = np.arange(n) * 0.01
    base = B @ rng.normal(0, 900, 2 * n_prop)
    Fs = base[None, :] * (1 + 0.3 * np.sin(0.5 * t))[:, None] \
        + (B @ rng.normal(0, 200, 2 * n_prop))[None, :] * np.cos(0.2 * t)[:, None]
    for kind in Allocation:
        allocator = Allocator(kind=kind.code, deformed=1, rows=B.shape[0],
                                    B0_pinv=np.linalg.pinv(B0),
                                    W=allocation_weights(B0), qp_iter=300, qp_tol=1e-7,
                              damping=0.1)
        _run(allocator, limits, B, Fs[:10], _state(nq, n_prop), alloc_scratch(nq, n_prop))
        als = alloc_scratch(nq, n_prop)
        t0 = time.perf_counter()
        _run(allocator, limits, B, Fs, _state(nq, n_prop), als)
        dt = (time.perf_counter() - t0) / n
        print(f"{kind!s:28s} {dt * 1e6:8.2f} us per call (warm, as the loop calls it)")


if __name__ == "__main__":
    main()
