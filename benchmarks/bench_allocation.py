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

from pipeline.manifest import load_manifest
from pipeline.sim.allocation import constrained, prioritized
from pipeline.sim.control import allocation_matrix
from pipeline.sim.linalg import pinv_jacobi
from pipeline.sim.model import PlantOptions, allocation_weights, build_plant


@numba.njit(cache=True)
def _run(B, Fs, W, fmax, method):
    T = np.zeros(12)
    V = np.eye(B.shape[0])
    iters = 0
    for k in range(Fs.shape[0]):
        if method == 0:
            Bi, V, _ = pinv_jacobi(B, V)
            T = Bi @ Fs[k]
        elif method == 1:
            T = prioritized(B, Fs[k], 6)[0]
        else:
            T, _, it = constrained(B, Fs[k], W, fmax, T, 300, 1e-7)
            iters += it
    return T, iters


def main() -> None:
    m = load_manifest("data/raw/reference")
    table = xr.open_dataset("data/processed/reference/fit/aero_table.nc").load()
    basis = xr.open_dataset("data/processed/reference/fit/modal_basis.nc").load()
    P, _ = build_plant(m, table, basis, PlantOptions())
    rng = np.random.default_rng(0)
    B = allocation_matrix(P, rng.normal(0, 0.2, P.nq), 1)
    W = allocation_weights(allocation_matrix(P, np.zeros(P.nq), 0))
    n = 20000
    t = np.arange(n) * 0.01
    base = B @ rng.normal(0, 900, 12)
    Fs = base[None, :] * (1 + 0.3 * np.sin(0.5 * t))[:, None] \
        + (B @ rng.normal(0, 200, 12))[None, :] * np.cos(0.2 * t)[:, None]
    for name, k in (("pinv (Jacobi, warm)", 0), ("prioritized", 1),
                    ("constrained (FISTA, warm)", 2)):
        _run(B, Fs[:10], W, 500.0, k)
        t0 = time.perf_counter()
        _, iters = _run(B, Fs, W, 500.0, k)
        dt = (time.perf_counter() - t0) / n
        extra = f", {iters / n:.1f} iterations per call" if k == 2 else ""
        print(f"{name:28s} {dt * 1e6:8.2f} us per call{extra}")


if __name__ == "__main__":
    main()
