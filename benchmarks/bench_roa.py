"""Benchmark: the region of attraction's cost, N seeded starts of 300 s through the batch.

On demand (not a test)::

    .venv/bin/python benchmarks/bench_roa.py [--cases sec_lqr ttc] [--n 64] [--duration 300]
        [--threads 2] [--repeat 1]

Each case as config.yaml gives it for the dataset, its starts drawn as the stage draws
them (pipeline.roa.draw_starts: config.yaml's roa box and seed), run by
pipeline.roa.run_starts (pipeline.sim.batch.run_batch). The numba cache is loaded (or
the loop compiled) first, on one short start, not timed. Printed per case and run: wall
time, the batch's setup and compiled-run times, the CPU time of the process (both
threads) per simulated sample, the tracked fraction, and the hypervisor's steal during
the run (Linux /proc/stat; a VM whose host is busy runs everything slower). The issue's
target (issue 24): 64 starts x 300 s in at most 15 s on 2 cores.
"""

from __future__ import annotations

import argparse
import copy
import time
from dataclasses import replace

import yaml
from bench_batch import _cpu_ticks as _ticks  # the same /proc/stat readings (benchmarks/)
from bench_batch import _steal

from pipeline.config import dataset_config, load_config
from pipeline.options import CaseOptions
from pipeline.roa import draw_starts, roa_options, run_starts
from pipeline.sim.stage import load_inputs


def _overridden(case: dict, sets: list[str]) -> dict:
    """The case's options with each KEY=VALUE of ``--set`` applied (dotted keys into the
    nested options, values parsed as YAML)."""
    out = copy.deepcopy(case)
    for kv in sets:
        key, sep, value = kv.partition("=")
        if not sep:
            raise SystemExit(f"--set {kv!r}: expected KEY=VALUE (e.g. mpc.prediction_lag=true)")
        *path, last = key.split(".")
        node = out
        for p in path:
            node = node.setdefault(p, {})
        node[last] = yaml.safe_load(value)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="reference")
    ap.add_argument("--processed", default="data/processed")
    ap.add_argument("--config", default="config.yaml")
    ap.add_argument("--cases", nargs="+", default=["sec_lqr"])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="override the cases' options (dotted keys, YAML values), e.g. "
                         "mpc.prediction_lag=true: an ablation without editing config.yaml")
    a = ap.parse_args()

    cfg = dataset_config(load_config(a.config), a.dataset)
    root = f"{a.processed}/{a.dataset}"
    vehicle, table, basis = load_inputs(f"{root}/ingest", f"{root}/fit")
    o = roa_options(cfg.get("roa"))
    o = replace(o, duration_s=a.duration)
    starts = draw_starts(o.box, a.n, o.seed)
    for name in a.cases:
        case = CaseOptions.from_dict(_overridden(cfg["cases"][name], a.set),
                                     where=f"cases.{name}")
        warm = replace(o, duration_s=1.0)
        run_starts(vehicle, table, basis, name, case, starts.iloc[:1], warm, threads=1)
        for r in range(a.repeat):
            t0, c0, s0 = time.perf_counter(), time.process_time(), _ticks()
            df = run_starts(vehicle, table, basis, name, case, starts, o, threads=a.threads)
            wall, cpu, s1 = time.perf_counter() - t0, time.process_time() - c0, _ticks()
            samples = a.n * round(a.duration / case.Ts_s)
            print(f"{name} run {r + 1}: {a.n} x {a.duration:g} s, wall {wall:.1f} s, CPU "
                  f"{cpu:.1f} s ({1e6 * cpu / samples:.1f} us per sample), tracked "
                  f"{int(df['tracked'].sum())}/{a.n}, not ok "
                  f"{int((df['status'] != 'ok').sum())}, steal {_steal(s0, s1)}", flush=True)


if __name__ == "__main__":
    main()
