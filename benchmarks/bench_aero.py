"""Benchmark: evaluation cost of all six aerodynamic coefficients (issue 3 §4).

On demand::

    .venv/bin/python benchmarks/bench_aero.py [--table data/processed/reference/fit/aero_table.nc]

Times, per call for all six coefficients at one (V, alpha, beta):
- scipy's RegularGridInterpolator (the table's method), one point per call;
- the simulation's path, FastAero: the compiled trilinear look-up, called
  from Python (allocates its output) and from compiled code in a loop (how
  the simulation's right-hand side calls it).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
import xarray as xr
from scipy.interpolate import RegularGridInterpolator

from pipeline.core.table import trilinear6
from pipeline.fit.aero_table import COEFFICIENTS, AeroInterpolant, FastAero


@numba.njit(cache=True)
def _loop(vax, aax, bax, table, pts, out):
    acc = 0.0
    for k in range(pts.shape[0]):
        trilinear6(vax, aax, bax, table, pts[k, 0], pts[k, 1], pts[k, 2], out)
        acc += out[0]
    return acc


def per_call(fn, pts, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for p in pts:
            fn(p)
        best = min(best, (time.perf_counter() - t0) / len(pts))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--table", default="data/processed/reference/fit/aero_table.nc")
    ap.add_argument("--n", type=int, default=20000)
    a = ap.parse_args()
    table = xr.open_dataset(a.table).load()
    method = table.attrs.get("method", "cubic")
    interp = AeroInterpolant(table, method=method)
    fast = FastAero.from_interpolant(interp)
    rng = np.random.default_rng(1)
    pts = rng.uniform(interp.lo, interp.hi, size=(a.n, 3))
    axes = tuple(table[c].values for c in ("V", "alpha", "beta"))
    vals = np.stack([table[c].values for c in COEFFICIENTS], axis=-1)
    rgi = RegularGridInterpolator(axes, vals, method=method)
    t_rgi = per_call(lambda p: rgi(p), pts[:2000])
    rgi_lin = RegularGridInterpolator(axes, vals, method="linear")
    t_rgi_lin = per_call(lambda p: rgi_lin(p), pts[:2000])
    fast(*pts[0])
    t_py = per_call(lambda p: fast(p[0], p[1], p[2]), pts)
    out = np.empty(6)
    _loop(fast.V, fast.alpha, fast.beta, fast.values, pts[:10], out)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        _loop(fast.V, fast.alpha, fast.beta, fast.values, pts, out)
        best = min(best, (time.perf_counter() - t0) / len(pts))
    print(f"table method {method}; fast-path grid {fast.values.shape[:3]}, "
          f"tabulation error {fast.tabulation_error:.2e} (max over 500 random points, "
          "fraction of each coefficient's range)")
    print(f"RegularGridInterpolator ({method}), one point per call: {t_rgi * 1e6:9.2f} us")
    print(f"RegularGridInterpolator (linear), one point per call: {t_rgi_lin * 1e6:9.2f} us")
    print(f"FastAero called from Python:                          {t_py * 1e6:9.3f} us "
          f"(ratio {t_rgi / t_py:.0f}x)")
    print(f"FastAero inside compiled code (the simulation's path): {best * 1e6:9.3f} us "
          f"(ratio {t_rgi / best:.0f}x)")


if __name__ == "__main__":
    main()
