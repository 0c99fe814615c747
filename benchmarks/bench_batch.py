"""Benchmark: N cases of 300 s through the batched simulator (pipeline.sim.batch).

On demand (not a test)::

    .venv/bin/python benchmarks/bench_batch.py [--n 10 100 1000] [--duration 300]
        [--base sec_lqr] [--threads 2]

Cases: the base case (default ``sec_lqr``: LQR gains, constrained allocation,
keep_restoring feedforward, observer, deformed allocation) under a (1 - cos) gust
starting at 50 s, its amplitude (0-3 m/s), direction (0-360 deg) and length
(20-200 m) drawn per case with a fixed seed: the shape of the shipped
Monte Carlo sweep. The first call (numba's cache loaded, or the kernel
compiled when the cache is cold) is timed separately on 2 short cases.
For each N: wall time of ``run_batch`` (case setup, compiled run), per case,
the CPU time (both threads) per simulated sample, which a loaded
machine inflates less than the wall time, and the share of the machine's CPU
time the hypervisor took during the run (steal, Linux /proc/stat; a VM whose
host is busy runs everything slower, and the run is then not comparable).
The target of issue 7: 1,000 cases of 300 s in under 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import xarray as xr

from pipeline.manifest import load_manifest
from pipeline.options import CaseOptions
from pipeline.sim.batch import run_batch
from pipeline.vehicle import vehicle_from_manifest

BASES = {
    "sec_lqr": {"controller": "lqr", "allocation": "constrained",
                "feedforward": "keep_restoring"},
    "ttc": {"controller": "ttc"},
    "sec": {"controller": "sec"},
    "sec_constrained": {"controller": "sec_pitch", "allocation": "constrained",
                        "feedforward": "keep_restoring"},
}


def cases(base: str, n: int, duration: float, seed: int = 1) -> list[CaseOptions]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        wind = {"type": "gust", "start_s": min(50.0, duration / 3),
                "amplitude_m_s": float(rng.uniform(0, 3)),
                "azimuth_deg": float(rng.uniform(0, 360)), "length_m": float(rng.uniform(20, 200))}
        out.append(CaseOptions.from_dict({**BASES[base], "duration_s": duration, "wind": wind}))
    return out


def _cpu_ticks() -> list[int] | None:
    """The machine's CPU time counters (Linux /proc/stat, first line), or None."""
    try:
        with open("/proc/stat") as fh:
            return [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return None


def _steal(a: list[int] | None, b: list[int] | None) -> str:
    """Steal time between two _cpu_ticks readings, % of all CPU time."""
    if not a or not b or len(a) < 8:
        return "n/a"
    d = [y - x for x, y in zip(a, b)]
    return f"{100 * d[7] / max(1, sum(d)):.1f} %"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="data/raw/reference")
    ap.add_argument("--fit", default="data/processed/reference/fit")
    ap.add_argument("--n", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--base", default="sec_lqr", choices=sorted(BASES))
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    m = vehicle_from_manifest(load_manifest(a.dataset))
    with xr.open_dataset(f"{a.fit}/aero_table.nc") as t, \
            xr.open_dataset(f"{a.fit}/modal_basis.nc") as b:
        table, basis = t.load(), b.load()
    t0 = time.perf_counter()
    run_batch(m, table, basis, cases(a.base, 2, 1.0), threads=a.threads)
    print(f"first call (numba cache load or compile, 2 cases of 1 s): "
          f"{time.perf_counter() - t0:.1f} s")
    print(f"base {a.base}, {a.duration:g} s per case, threads {a.threads or 'numba default'}")
    print("| N | wall (s) | setup (s) | compiled run (s) | CPU, all threads (s) | per case, wall "
          "(s) | per sample, CPU (us) | completed | CPU steal |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in a.n:
        cs = cases(a.base, n, a.duration)
        t0, c0, k0 = time.perf_counter(), time.process_time(), _cpu_ticks()
        df = run_batch(m, table, basis, cs, threads=a.threads)
        wall, cpu, k1 = time.perf_counter() - t0, time.process_time() - c0, _cpu_ticks()
        samples = float((df["simulated_s"] / cs[0].Ts_s + 1).sum())
        print(f"| {n} | {wall:.1f} | {df.attrs['setup_s']:.1f} | {df.attrs['run_s']:.1f} | "
              f"{cpu:.1f} | {wall / n:.3f} | {1e6 * cpu / samples:.1f} | "
              f"{int(df['completed'].sum())}/{n} | {_steal(k0, k1)} |", flush=True)


if __name__ == "__main__":
    main()
