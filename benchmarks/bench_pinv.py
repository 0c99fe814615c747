"""Benchmark: the loop's pseudo-inverse solve along a real trajectory (issue 14 §1).

On demand::

    .venv/bin/python benchmarks/bench_pinv.py [--case sec_no_elastic_gains] [--repeat 5]

Needs ``data/processed/reference/sim/<case>.nc`` (run the pipeline first). The
deformed allocation matrix B(q_k) is rebuilt at every sample of the case's
modal history (30,001 samples for 300 s), and each solver computes B^+ F_k for
a demand F_k that saturates the propellers, warm-started like the loop:

- ``loop path``: what the controller runs (pivoted QR of B's nonzero rows when
  they have full row rank, else the warm one-sided Jacobi SVD);
- ``jacobi``: the warm Jacobi SVD and its solve on every sample;
- ``lapack pinv``: ``np.linalg.pinv`` inside compiled code (LAPACK gesdd; it
  allocates, so it cannot run in the loop's reference-count-free kernels);
- ``lapack svd``: ``np.linalg.svd`` + the same tolerance, inside compiled code.

Prints microseconds per call (median of ``--repeat``) and the largest relative
difference of each against ``numpy.linalg.pinv`` in float64.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
import xarray as xr

from pipeline.core.geometry import allocation_matrix
from pipeline.core.linalg import jacobi_into, minnorm_into, pinv_solve_into
from pipeline.manifest import load_manifest
from pipeline.sim.build import build_plant
from pipeline.vehicle import vehicle_from_manifest


@numba.njit(cache=True)
def _loop_path(Bs, Fs, out, jacobi_only):
    m, n = Bs.shape[1], Bs.shape[2]
    V = np.eye(m)
    G = np.zeros((n, m))
    sig = np.zeros(m)
    act = np.zeros(m)
    qa = np.zeros(m * n)
    qp, qb, qy = np.zeros(m), np.zeros(m), np.zeros(m)
    svd = 0
    for k in range(Bs.shape[0]):
        if jacobi_only or not minnorm_into(Bs[k], Fs[k], out[k], qa, qp, qb, qy, act):
            _, tol, scale = jacobi_into(Bs[k], V, G, sig, act, 30)
            pinv_solve_into(G, sig, V, tol, scale, Fs[k], out[k], act)
            svd += 1
    return svd


@numba.njit(cache=True)
def _lapack_pinv(Bs, Fs, out):
    for k in range(Bs.shape[0]):
        out[k] = np.linalg.pinv(Bs[k]) @ Fs[k]


@numba.njit(cache=True)
def _lapack_svd(Bs, Fs, out):
    m, n = Bs.shape[1], Bs.shape[2]
    for k in range(Bs.shape[0]):
        U, s, Vt = np.linalg.svd(Bs[k], full_matrices=False)
        tol = max(m, n) * 2.220446049250313e-16 * s[0]
        y = U.T @ Fs[k]
        for j in range(s.size):
            y[j] = y[j] / s[j] if s[j] > tol else 0.0
        out[k] = Vt.T @ y


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="sec_no_elastic_gains")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    m = vehicle_from_manifest(load_manifest("data/raw/reference"))
    table = xr.open_dataset("data/processed/reference/fit/aero_table.nc").load()
    basis = xr.open_dataset("data/processed/reference/fit/modal_basis.nc").load()
    P = build_plant(m, table, basis)[0]
    with xr.open_dataset(f"data/processed/reference/sim/{a.case}.nc") as ds:
        q = ds["q"].values
        Fc = ds["F_c"].values
    Bs = np.ascontiguousarray(np.stack([allocation_matrix(P.mounts, qk, 1) for qk in q]))
    Fs = np.ascontiguousarray(Fc)
    N = Bs.shape[0]
    ref = np.stack([np.linalg.pinv(B) @ f for B, f in zip(Bs, Fs)])
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-300
    print(f"{a.case}: {N} samples, B {Bs.shape[1]} x {Bs.shape[2]}, numba target "
          f"{numba.config.CPU_NAME or __import__('llvmlite.binding').binding.get_host_cpu_name()}")
    runs = {
        "loop path (QR, else Jacobi)": lambda out: _loop_path(Bs, Fs, out, False),
        "jacobi (warm)": lambda out: _loop_path(Bs, Fs, out, True),
        "lapack pinv (np.linalg.pinv)": lambda out: _lapack_pinv(Bs, Fs, out),
        "lapack svd (np.linalg.svd)": lambda out: _lapack_svd(Bs, Fs, out),
    }
    for name, f in runs.items():
        out = np.zeros((N, Bs.shape[2]))
        f(np.zeros((N, Bs.shape[2])))  # compile, or load the cache
        times = []
        for _ in range(a.repeat):
            out[:] = 0.0
            t0 = time.perf_counter()
            f(out)
            times.append(time.perf_counter() - t0)
        err = float(np.max(np.abs(out - ref) / scale))
        print(f"{name:32s} {np.median(times) / N * 1e6:7.2f} us per call (best "
              f"{min(times) / N * 1e6:.2f}), max rel. difference to numpy {err:.1e}")


if __name__ == "__main__":
    main()
