"""Benchmark: the compiled loop of the 300 s cases, one at a time (issues 5, 14, 15).

On demand::

    .venv/bin/python benchmarks/bench_cases.py [--cases sec ttc ...] [--repeat 5] [--duration 300]
        [--options '{"thrust_model": "paper", ...}']

``--options`` (JSON) is merged into every case: the same physics on an older commit and
this one (tests/test_behaviour_kept.py's LEGACY options give the physics before issue 17).

Needs the fitted reference artifacts (``data/processed/reference/fit``). Each
case of ``config.yaml`` named is simulated through :func:`pipeline.sim.simulate.simulate`
(the path a ``sim`` job runs) after a warm-up that loads the numba cache; the
figure is the loop's own wall time (``wall_time_s``: the compiled loop, not the
setup or the Dataset), median and best of ``--repeat``, and the CPU time per
sample. Prints the status too, so a case that stops early is not mistaken for a
fast one.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import xarray as xr

from pipeline.config import dataset_config, load_config
from pipeline.manifest import load_manifest
from pipeline.options import CaseOptions
from pipeline.sim.simulate import simulate
from pipeline.vehicle import vehicle_from_manifest

DEFAULT = ("ttc", "sec", "sec_no_elastic_gains", "sec_constrained", "sec_lqr", "sec_lqr_rest")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(DEFAULT))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--options", default="{}", help="JSON merged into every case")
    a = ap.parse_args()
    extra = json.loads(a.options)
    cfg = dataset_config(load_config("config.yaml"), "reference")
    m = vehicle_from_manifest(load_manifest("data/raw/reference"))
    table = xr.open_dataset("data/processed/reference/fit/aero_table.nc").load()
    basis = xr.open_dataset("data/processed/reference/fit/modal_basis.nc").load()
    print(f"{'case':24s} {'status':10s} {'loop median':>12s} {'best':>8s} {'per sample':>11s}")
    for name in a.cases:
        case = {**extra, **cfg["cases"][name], "duration_s": a.duration}
        if case.get("controller") == "lqr" and "lqr" in extra:
            case["lqr"] = {**cfg["cases"][name].get("lqr", {}), **extra["lqr"]}
        opts = CaseOptions.from_dict(case)
        simulate(m, table, basis, opts, name=name).to_xarray()  # warm-up: the numba cache
        walls, cpus = [], []
        for _ in range(a.repeat):
            c0 = time.process_time()
            ds = simulate(m, table, basis, opts, name=name).to_xarray()
            cpus.append(time.process_time() - c0)
            walls.append(float(ds.attrs["wall_time_s"]))
        n = ds.sizes["time"]
        print(f"{name:24s} {ds.attrs['status'][:10]:10s} {np.median(walls):11.2f}s "
              f"{min(walls):7.2f}s {min(walls) / n * 1e6:9.2f}us")


if __name__ == "__main__":
    main()
