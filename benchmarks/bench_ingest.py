"""Benchmark: ingest of the paper-size structural mesh (31,664 nodes, 8 modes).

On demand, not part of the test suite::

    .venv/bin/python benchmarks/bench_ingest.py [--nodes 31664] [--repeat 5]

Generates the reference dataset at the requested mesh size into a temporary
folder (not timed), then times the whole ingest stage (parse, check, convert,
write the five Parquet tables) and prints the median and best wall time.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import pandas as pd

from airship_datasets.generate import generate
from pipeline.ingest.stage import ingest, write_ingest


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--nodes", type=int, default=31664)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--modes", type=int, default=8, help="modes with exported shapes")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        raw = generate(Path(tmp) / "big", n_nodes=a.nodes, n_shape_modes=a.modes)
        times, parse_times = [], []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            res = ingest(raw)
            t1 = time.perf_counter()
            write_ingest(res, Path(tmp) / "out", "big")
            t2 = time.perf_counter()
            times.append(t2 - t0)
            parse_times.append(t1 - t0)
        shapes = pd.read_parquet(Path(tmp) / "out" / "mode_shapes.parquet")
        n_nodes = shapes.node.nunique()
        n_modes = shapes["mode"].nunique()
        n_files = len(list((raw / "mechanical").glob("mode_*.txt")))
        n_cond = len(list((raw / "fluent").glob("*.out")))
    print(f"mesh: {n_nodes} nodes, {n_modes} modes, {n_files} Mechanical files, "
          f"{n_cond} Fluent + {n_cond} monitor files")
    print(f"ingest (parse + check + write): median {statistics.median(times):.3f} s, "
          f"best {min(times):.3f} s over {a.repeat} runs")
    print(f"  of which parse + check: median {statistics.median(parse_times):.3f} s")


if __name__ == "__main__":
    main()
