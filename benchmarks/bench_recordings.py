"""Benchmark: write the Rerun recording of a 300 s case (issue 6 §1 target: < 5 s, < 50 MB;
issue 27: < 10 MB with the defaults).

On demand, not part of the test suite::

    .venv/bin/python benchmarks/bench_recordings.py [--case sec] [--repeat 3]
        [--dataset reference] [--dir data/processed/reference] [--max-vertices 300]
        [--mesh-rate 10] [--full]

``--full``: the full-rate, unrounded file of before issue 27 (``series_rate_hz: null``,
``quantize: false``, 600 vertices unless --max-vertices says otherwise).

Needs the processed artifacts of the dataset (ingest/, fit/, sim/<case>.nc;
``snakemake --cores 2`` makes them). Times :func:`write_recording` end to end
(read the NetCDF and Parquet inputs, decimate and triangulate the hull, build
every column, encode and write the .rrd), after one warm-up call that loads
the libraries, and prints the wall and CPU time of each run, the file size and
the machine's load average (other processes on the two cores slow the wall
time; the CPU time is the process's own work).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from pipeline.options import RecordingOptions
from pipeline.recordings import write_recording


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="reference")
    ap.add_argument("--case", default="sec")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dir", type=Path, help="the dataset's processed folder (default "
                    "data/processed/<dataset>)")
    ap.add_argument("--max-vertices", type=int)
    ap.add_argument("--mesh-rate", type=float, default=RecordingOptions.mesh_rate_hz)
    ap.add_argument("--full", action="store_true", help="every sample, values unrounded")
    a = ap.parse_args()
    proc = a.dir or Path("data/processed") / a.dataset
    sim = proc / "sim" / f"{a.case}.nc"
    full = {"series_rate_hz": None, "quantize": False} if a.full else {}
    nv = a.max_vertices or (600 if a.full else RecordingOptions.max_vertices)
    opts = RecordingOptions(max_vertices=nv, mesh_rate_hz=a.mesh_rate, **full)
    args = (sim, proc / "fit" / "modal_basis.nc", proc / "ingest" / "mode_shapes.parquet",
            proc / "ingest")
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"{a.case}.rrd"
        write_recording(*args, out, opts)  # warm-up: imports, caches
        for _ in range(a.repeat):
            load = os.getloadavg()[0]
            t0, c0 = time.perf_counter(), time.process_time()
            s = write_recording(*args, out, opts)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            print(f"  wall {walls[-1]:.2f} s, cpu {cpus[-1]:.2f} s, load average {load:.1f}")
    print(f"{sim}: {s.n_samples} samples ({s.t_end - s.t_start:g} s), {s.n_mesh_frames} mesh "
          f"frames at {s.mesh_rate_hz:.3g} Hz x {s.n_vertices} vertices "
          f"({s.n_triangles} triangles; {s.n_surface_nodes} surface nodes)")
    print(f"write: median {statistics.median(walls):.2f} s wall (best {min(walls):.2f} s), "
          f"median {statistics.median(cpus):.2f} s cpu; size {s.size_bytes / 1e6:.1f} MB "
          f"(target < 5 s; < 10 MB with the defaults)")


if __name__ == "__main__":
    main()
