"""Benchmark: the MPC's QP solver (pipeline.sim.mpc) and a 300 s sec_mpc case.

On demand (not a test)::

    .venv/bin/python benchmarks/bench_mpc.py [--dataset reference] [--processed data/processed]
        [--problems 50] [--case sec_mpc]

Printed: (1) on random error states of the case's QP (its horizon, 6 propellers; the
states as tests/test_mpc.py draws them, large enough that discs and sectors are active),
the compiled FISTA solver's iterations and time per solve, from zero and from the
solution of a nearby state (the warm start the loop gives it), at the loop's tolerance
and at 1e-9 N, and Clarabel's (the thrust discs as second-order cones) time and the
objective gap; (2) the case run for 300 s (compiled loop, histories off): wall time and
the iterations per solve the run's controller state counted.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_mpc import _clarabel

from pipeline.config import dataset_config, load_config
from pipeline.options import CaseOptions
from pipeline.sim import mpc
from pipeline.sim.simulate import prepare, run
from pipeline.sim.stage import load_inputs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="reference")
    ap.add_argument("--processed", default="data/processed")
    ap.add_argument("--config", default="config.yaml")
    ap.add_argument("--case", default="sec_mpc")
    ap.add_argument("--problems", type=int, default=50)
    a = ap.parse_args()

    cfg = dataset_config(load_config(a.config), a.dataset)
    root = f"{a.processed}/{a.dataset}"
    vehicle, table, basis = load_inputs(f"{root}/ingest", f"{root}/fit")
    case = CaseOptions.from_dict(cfg["cases"][a.case], where=f"cases.{a.case}")
    s = prepare(vehicle, table, basis, case)
    P = s.ctrl.mpc
    H, F, L = P.H[0], P.F[0], float(P.L[0])
    N = int(P.horizon)
    Tt = s.design.T_trim
    n_prop = Tt.size // 2
    f_max = float(s.ctrl.limits.f_max)
    half = float(P.half_step)
    print(f"{a.case} on {a.dataset}: {H.shape[0]} variables (horizon {N}, {n_prop} "
          f"propellers), error state {F.shape[1]}, cond(H) "
          f"{np.linalg.cond(H):.1f}, sector half-step {math.degrees(half):.1f} deg")
    rng = np.random.default_rng(1)
    n = (F.shape[1] - 3 - (2 * n_prop if P.lag else 0)) // 2
    mpc.solve(H, np.zeros(H.shape[0]), L, np.zeros(H.shape[0]), Tt, f_max,
              np.zeros(n_prop), half, P.start, n_prop, 10, 1e-3)  # compiled (cached) first
    rows = []
    for _ in range(a.problems):
        st = np.zeros(F.shape[1])
        st[:3] = rng.uniform(-5.0, 5.0, 3)
        st[3:6] = rng.uniform(-0.1, 0.1, 3)
        st[n:n + 3] = rng.uniform(-0.5, 0.5, 3)
        if P.lag:
            st[-2 * n_prop:] = rng.uniform(-200.0, 200.0, 2 * n_prop)
        mu0 = rng.uniform(-math.pi, math.pi, n_prop)
        f = F @ st
        f2 = F @ (st * (1 + 0.01 * rng.standard_normal(st.size)))  # a nearby state
        out = {}
        for tol in (float(P.tol), 1e-9):
            t0 = time.perf_counter()
            U, it = mpc.solve(H, f, L, np.zeros(f.size), Tt, f_max, mu0, half, P.start, n_prop,
                              100000, tol)
            out[tol] = (U, it, time.perf_counter() - t0)
        U1 = out[1e-9][0]
        t0 = time.perf_counter()
        _, it_w = mpc.solve(H, f2, L, U1, Tt, f_max, mu0, half, P.start, n_prop, 100000,
                            float(P.tol))
        t_w = time.perf_counter() - t0
        t0 = time.perf_counter()
        Uc = _clarabel(H, f, Tt, f_max, mu0, half, N, n_prop)
        t_c = time.perf_counter() - t0

        def J(u, f=f):
            return 0.5 * u @ H @ u + f @ u
        rows.append((out[float(P.tol)][1], out[float(P.tol)][2], out[1e-9][1], out[1e-9][2],
                     it_w, t_w, t_c, abs(J(out[float(P.tol)][0]) - J(Uc)) / abs(J(Uc)),
                     abs(J(U1) - J(Uc)) / abs(J(Uc))))
    r = np.array(rows)
    med, mx = np.median(r, axis=0), r.max(axis=0)
    print(f"FISTA tol {P.tol:g} N, cold: iterations median {med[0]:.0f} max {mx[0]:.0f}, "
          f"{1e3 * med[1]:.2f} ms median, objective gap to Clarabel median {med[7]:.1e} "
          f"max {mx[7]:.1e}")
    print(f"FISTA tol 1e-9 N, cold: iterations median {med[2]:.0f} max {mx[2]:.0f}, "
          f"{1e3 * med[3]:.2f} ms median, objective gap median {med[8]:.1e} max {mx[8]:.1e}")
    print(f"FISTA tol {P.tol:g} N, warm (1 % away): iterations median {med[4]:.0f} max "
          f"{mx[4]:.0f}, {1e3 * med[5]:.2f} ms median")
    print(f"Clarabel (Python, 1e-11 tolerances): {1e3 * med[6]:.1f} ms median")
    run(s.__class__(**{**s.__dict__}), 0)  # the loop compiled (cached) first
    t0 = time.perf_counter()
    res = run(s, 0)
    wall = time.perf_counter() - t0
    info = res.controller.mpc_info
    print(f"{a.case} {case.duration_s:g} s: wall {wall:.2f} s, status {res.status}, "
          f"{int(info[3])} solves, iterations mean {info[2] / max(info[3], 1):.1f} max "
          f"{int(info[1])}")


if __name__ == "__main__":
    main()
