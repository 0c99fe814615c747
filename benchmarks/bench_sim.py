"""Benchmark: one SEC case as the pipeline runs it, against a plain-Python baseline.

On demand (not a test)::

    .venv/bin/python benchmarks/bench_sim.py [--duration 300] [--baseline-duration 300]

1. The pipeline: ``simulate(vehicle, table, basis, CaseOptions(controller="sec",
   duration_s=...)).to_xarray()`` end to end (plant build, compiled loop, Dataset), best of
   ``--repeat`` after a warm-up call that loads (or compiles) the numba cache;
   and the compiled loop alone (``ds.attrs["wall_time_s"]``).
2. Accuracy match. The same sampled-data loop (compiled ``control_step`` and
   ``observer_step`` at Ts, zero-order-held thrust) integrated between the
   samples by a tight reference (``solve_ivp`` DOP853, rtol 1e-11, atol 1e-12,
   compiled right-hand side), by the pipeline's RK4 (``drive`` with the
   plant, controller and initial state ``simulate`` builds; the Python loop
   with the same RK4 is checked to reproduce it), and by ``solve_ivp`` RK45 with the plain-NumPy
   right-hand side (``tests/oracle_rhs.py``, ``rhs_python``) over a ladder
   of tolerances, loosest first. Two measures, per state group (position,
   body velocity [v, omega], modal q, modal q_dot; largest component error):

   - global: the closed loop over the first ``--accuracy-duration`` s, the
     error largest over the samples and at the end. The SEC closed loop
     amplifies any perturbation (about tenfold every 0.5 s after 3-4 s: the
     allocation's pseudo-inverse inverts a nearly singular B and the thrust
     saturates most of the time), so beyond a few seconds two accurate
     solutions, even the reference at rtol 1e-11 and 1e-13, part company and
     the comparison measures chaos, not the integrator. The span is kept
     short (3 s) and the reference's own spread (rtol 1e-13 against 1e-11)
     is printed beside the errors as the floor of the comparison;
   - local: over the first ``--local-duration`` s of the pipeline's own
     trajectory, each sample interval integrated from the same state under
     the same held thrust by each integrator (every ``--local-stride``-th
     interval), the error after one interval, largest over the intervals.
     Immune to the closed loop's sensitivity.

   The chosen RK45 tolerance is the loosest of the ladder whose errors are,
   in every group and both measures, no larger than RK4's.
3. The baseline: that loop with RK45 at the chosen tolerance for
   ``--baseline-duration`` s (linearly extrapolated to ``--duration`` if
   shorter, and said so); pipeline time, baseline time and their ratio.

The controller is the same compiled code in both loops, so the comparison is
about the integration of the plant (the baseline does not record the
pipeline's diagnostics, which only favours the baseline).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.integrate import solve_ivp

from pipeline.core.codes import MODELLED
from pipeline.core.parts import sizes
from pipeline.manifest import load_manifest
from pipeline.options import CaseOptions
from pipeline.sim.control import control_step, start_state
from pipeline.sim.forces import generalized_forces
from pipeline.sim.loop import OK, drive
from pipeline.sim.observer import observer_step
from pipeline.sim.plant import rhs, rk4_step
from pipeline.sim.scratch import alloc_scratch, control_scratch
from pipeline.sim.simulate import prepare, simulate
from pipeline.vehicle import vehicle_from_manifest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracle_rhs import rhs_python


def run_loop(P, C, x0, Ts, n_steps, n_sub, bounds):
    """(X history, status) of the compiled loop."""
    r = drive(P, C, x0, Ts, n_steps, n_sub, bounds, 1, 1)
    return r.history.X, r.history.T_applied, r.status


# RK45 tolerance ladder, loosest first: (rtol, atol)
LADDER = [(r, r * 1e-3) for r in (1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6,
                                  3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9)]
REF_TOL = (1e-11, 1e-12)
REF_TIGHT = (1e-13, 1e-14)


def groups(nq: int) -> dict[str, slice]:
    """State groups whose errors are compared (columns of x)."""
    return {"position m": slice(0, 3), "[v, omega] m/s, rad/s": slice(7, 13),
            "modal q": slice(13, 13 + nq), "modal q_dot": slice(13 + nq, 13 + 2 * nq)}


def capture(vehicle, table, basis, case: CaseOptions):
    """Plant, controller, initial state, substeps and bounds exactly as ``simulate`` builds
    them for ``case`` (pipeline.sim.simulate.prepare)."""
    s = prepare(vehicle, table, basis, case)
    return s.plant, s.ctrl, s.x0, int(case.substeps), s.bounds


def python_loop(P, C, x0, Ts: float, n_steps: int, integrate) -> np.ndarray:
    """The sampled-data loop of ``run_loop`` in Python: the same compiled controller,
    observer at each sample (observer started at D = 0, the
    allocation's warm starts carried), ``integrate(t, x, Tv, Ts)`` between samples.
    States at the samples (N, nx)."""
    X = np.zeros((n_steps + 1, x0.size))
    x = x0.copy()
    state = start_state(C, x0)
    nq, n_prop = sizes(P)
    cs, als = control_scratch(nq, n_prop), alloc_scratch(nq, n_prop)
    for k in range(n_steps + 1):
        t = k * Ts
        X[k] = x
        if k == n_steps:
            break
        out = control_step(C, t, x, state, cs, als)
        tv = out.Tv
        Fo = generalized_forces(P, t, x, tv, MODELLED)
        state.xi[:] = observer_step(C.observer, P.inertia.M, x, state.xi, Ts, Fo, out.B, tv)
        x = integrate(t, x, tv, Ts)
    return X


def ivp(fun, method: str, rtol: float, atol: float, stats: dict | None = None,
        first_step: bool = False):
    """``integrate(t, x, Tv, Ts)``: one sample interval by ``solve_ivp`` (its own initial
    step selection, or a first step of the whole interval)."""
    def integrate(t, x, tv, Ts):
        kw = {"first_step": (t + Ts) - t} if first_step else {}
        sol = solve_ivp(fun, (t, t + Ts), x, method=method, rtol=rtol, atol=atol, args=(tv,),
                        **kw)
        if not sol.success:
            raise RuntimeError(f"solve_ivp {method} failed at t = {t}: {sol.message}")
        if stats is not None:
            stats["nfev"] = stats.get("nfev", 0) + sol.nfev
            stats["steps"] = stats.get("steps", 0) + sol.t.size - 1
            stats["intervals"] = stats.get("intervals", 0) + 1
        x = sol.y[:, -1].copy()
        x[3:7] /= np.linalg.norm(x[3:7])  # as rk4_step does
        return x
    return integrate


def rk4(P, n_sub: int = 1):
    """``integrate(t, x, Tv, Ts)``: the pipeline's RK4, n_sub steps per interval."""
    def integrate(t, x, tv, Ts):
        h = Ts / n_sub
        for j in range(n_sub):
            x = rk4_step(P, t + j * h, x, tv, h)
        return x
    return integrate


def numba_fun(P):
    return lambda t, y, tv: rhs(P, t, y, tv)


def python_fun(P):
    return lambda t, y, tv: rhs_python(P, t, y, tv)


def local(P, X, Tv, Ts: float, idx, integrate) -> np.ndarray:
    """States after one interval from X[k] under Tv[k] for k in idx (len(idx), nx)."""
    out = np.empty((len(idx), X.shape[1]))
    for r, k in enumerate(idx):
        out[r] = integrate(k * Ts, X[k].copy(), Tv[k], Ts)
    return out


def errors(X, Xref, nq: int, final: bool) -> dict[str, tuple[float, float]]:
    """Per group: (largest error over the rows, error in the last row or nan)."""
    out = {}
    for name, sl in groups(nq).items():
        e = np.abs(X[:, sl] - Xref[:, sl]).max(axis=1)
        out[name] = (float(e.max()), float(e[-1]) if final else math.nan)
    return out


def no_worse(e: dict, e_rk4: dict) -> bool:
    return all(e[k][0] <= e_rk4[k][0] and not e[k][1] > e_rk4[k][1] for k in e)


def row(label: str, e: dict, extra: str = "") -> str:
    cells = "".join(f"{v[0]:10.2e}" + (" " * 9 if math.isnan(v[1]) else f"/{v[1]:8.2e}")
                    for v in e.values())
    return f"    {label:28s}{cells}  {extra}"


def time_pipeline(manifest, table, basis, case: CaseOptions, repeat: int):
    simulate(manifest, table, basis, case).to_xarray()  # warm-up: loads the numba cache
    # (manifest: the Vehicle)
    best, best_loop = np.inf, np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        ds = simulate(manifest, table, basis, case).to_xarray()
        best = min(best, time.perf_counter() - t0)
        best_loop = min(best_loop, float(ds.attrs["wall_time_s"]))
    return best, best_loop, ds


def accuracy(P, C, x0, n_sub, bounds, Ts, a) -> tuple[float, float]:
    """Print the errors of RK4 and the RK45 ladder; return the chosen (rtol, atol)."""
    nq = sizes(P)[0]
    names = list(groups(nq))
    head = "    " + " " * 28 + "".join(f"{n[:18]:>19s}" for n in names)

    # global: the closed loop over a short span
    n_g = int(round(a.accuracy_duration / Ts))
    X_rk4, _, status = run_loop(P, C, x0, Ts, n_g, n_sub, bounds)
    assert status == OK, "the SEC case left its bounds in the accuracy span"
    # the Python loop reproduces the compiled one when it integrates with the same RK4
    same = float(np.abs(python_loop(P, C, x0, Ts, n_g, rk4(P, n_sub)) - X_rk4).max())
    t0 = time.perf_counter()
    X_ref = python_loop(P, C, x0, Ts, n_g, ivp(numba_fun(P), "DOP853", *REF_TOL))
    t_ref = time.perf_counter() - t0
    X_ref2 = python_loop(P, C, x0, Ts, n_g, ivp(numba_fun(P), "DOP853", *REF_TIGHT))
    print(f"\naccuracy, global: the closed loop over the first {a.accuracy_duration:g} s "
          f"({n_g} samples) against DOP853 rtol {REF_TOL[0]:.0e} atol {REF_TOL[1]:.0e} "
          f"(compiled rhs, {t_ref:.1f} s)")
    print(f"  the Python loop with the pipeline's RK4 reproduces run_loop to {same:.1e} (largest "
          f"state difference){'' if same < 1e-8 else ': NOT the same loop, check python_loop'}")
    print("  largest component error over the samples / at the end:")
    print(head)
    print(row(f"reference at rtol {REF_TIGHT[0]:.0e}", errors(X_ref2, X_ref, nq, True),
              "(the floor: the reference's own spread)"))
    eg_rk4 = errors(X_rk4, X_ref, nq, True)
    print(row("pipeline RK4, h = Ts", eg_rk4))
    # local: one interval at a time on the pipeline's own trajectory
    n_l = int(round(a.local_duration / Ts))
    X, Ta, _ = run_loop(P, C, x0, Ts, n_l, n_sub, bounds)
    n_prop = Ta.shape[1] // 2
    Tv = np.stack([Ta[:, :n_prop], Ta[:, n_prop:]], axis=2)  # (N, n_prop, 2) held thrust
    idx = range(0, n_l, a.local_stride)
    L_ref = local(P, X, Tv, Ts, idx, ivp(numba_fun(P), "DOP853", *REF_TOL))
    L_ref2 = local(P, X, Tv, Ts, idx, ivp(numba_fun(P), "DOP853", *REF_TIGHT))
    el_rk4 = errors(local(P, X, Tv, Ts, idx, rk4(P, n_sub)), L_ref, nq, False)

    def local_rows():
        print(f"\naccuracy, local: one sample interval from each of {len(idx)} states of the "
              f"pipeline's trajectory over the first {a.local_duration:g} s, the same held "
              "thrust; largest component error:")
        print(head)
        print(row(f"reference at rtol {REF_TIGHT[0]:.0e}", errors(L_ref2, L_ref, nq, False),
                  "(the floor)"))
        print(row("pipeline RK4, h = Ts", el_rk4))

    results = []
    for rtol, atol in LADDER:
        stats = {}
        X45 = python_loop(P, C, x0, Ts, n_g, ivp(python_fun(P), "RK45", rtol, atol, stats,
                                                 first_step=a.first_step))
        eg = errors(X45, X_ref, nq, True)
        el = errors(local(P, X, Tv, Ts, idx, ivp(python_fun(P), "RK45", rtol, atol,
                                                  first_step=a.first_step)), L_ref, nq, False)
        ok = no_worse(eg, eg_rk4) and no_worse(el, el_rk4)
        results.append((rtol, atol, eg, el, ok, stats["nfev"] / stats["intervals"]))
        if ok:
            break
    for rtol, atol, eg, _el, _ok, nfev in results:
        print(row(f"RK45 rtol {rtol:.0e} atol {atol:.0e}", eg,
                  f"{nfev:4.1f} rhs/sample{'  <= RK4' if no_worse(eg, eg_rk4) else ''}"))
    local_rows()
    for rtol, atol, _eg, el, _ok, _nfev in results:
        print(row(f"RK45 rtol {rtol:.0e} atol {atol:.0e}", el,
                  "<= RK4" if no_worse(el, el_rk4) else ""))
    if not results[-1][4]:
        raise SystemExit("no RK45 tolerance of the ladder matches RK4's accuracy")
    rtol, atol = results[-1][:2]
    print(f"\n  chosen: RK45 rtol {rtol:.0e}, atol {atol:.0e}: the loosest of the ladder whose "
          "errors (every group, global and local) are all <= RK4's")
    return rtol, atol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", default="data/raw/reference")
    ap.add_argument("--fit", default="data/processed/reference/fit",
                    help="directory holding aero_table.nc and modal_basis.nc")
    ap.add_argument("--duration", type=float, default=300.0, help="case duration, s")
    ap.add_argument("--baseline-duration", type=float, default=None,
                    help="span of the baseline run, s (default: --duration); a shorter span "
                         "is extrapolated linearly to --duration")
    ap.add_argument("--accuracy-duration", type=float, default=3.0,
                    help="span of the global (closed-loop) accuracy comparison, s")
    ap.add_argument("--local-duration", type=float, default=30.0,
                    help="span of the one-interval (local) accuracy comparison, s")
    ap.add_argument("--local-stride", type=int, default=3,
                    help="compare every n-th sample interval in the local comparison")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=None,
                    help="skip the accuracy match and use this RK45 rtol (atol = 1e-3 rtol)")
    ap.add_argument("--first-step", action="store_true",
                    help="give the RK45 runs solve_ivp first_step = Ts (skips its initial step "
                         "selection, one rhs evaluation per sample)")
    a = ap.parse_args()

    manifest = vehicle_from_manifest(load_manifest(a.dataset))
    with xr.open_dataset(f"{a.fit}/aero_table.nc") as t, \
            xr.open_dataset(f"{a.fit}/modal_basis.nc") as b:
        table, basis = t.load(), b.load()
    case = CaseOptions.from_dict({"controller": "sec", "duration_s": a.duration})
    Ts = case.Ts_s

    # 1. the pipeline
    t_pipe, t_loop, ds = time_pipeline(manifest, table, basis, case, a.repeat)
    print(f"pipeline: SEC case, {a.duration:g} s simulated, status {ds.attrs['status']!r}, "
          f"{ds.attrs['integrator']}, {ds.attrs['rhs_evaluations']} rhs evaluations")
    print(f"  simulate().to_xarray() end to end (build, loop, Dataset), best of {a.repeat}: "
          f"{t_pipe:.3f} s")
    print(f"  compiled loop alone (wall_time_s), best of {a.repeat}: {t_loop:.3f} s")

    # 2. accuracy match
    P, C, x0, n_sub, bounds = capture(manifest, table, basis, case)
    if a.rtol is None:
        rtol, atol = accuracy(P, C, x0, n_sub, bounds, Ts, a)
    else:
        rtol, atol = a.rtol, a.rtol * 1e-3
        print(f"\naccuracy match skipped: RK45 rtol {rtol:.0e}, atol {atol:.0e} as given")

    # 3. the baseline
    span = a.duration if a.baseline_duration is None else min(a.baseline_duration, a.duration)
    n_base = int(round(span / Ts))
    stats = {}
    t0 = time.perf_counter()
    python_loop(P, C, x0, Ts, n_base, ivp(python_fun(P), "RK45", rtol, atol, stats,
                                           first_step=a.first_step))
    t_run = time.perf_counter() - t0
    t_base = t_run * a.duration / span
    fs = ", first_step = Ts" if a.first_step else ""
    print(f"\nbaseline: the loop in Python, solve_ivp RK45 (rtol {rtol:.0e}, atol {atol:.0e}{fs}) "
          f"over each sample with the plain-NumPy rhs: {span:g} s simulated in {t_run:.2f} s "
          f"({stats['nfev'] / n_base:.1f} rhs evaluations, {stats['steps'] / n_base:.2f} steps "
          "per sample)")
    if span < a.duration:
        print(f"  extrapolated linearly to {a.duration:g} s: {t_base:.1f} s")
    print(f"\npipeline (simulate, end to end) {t_pipe:.3f} s; baseline {t_base:.2f} s"
          f"{' (extrapolated)' if span < a.duration else ''}; ratio {t_base / t_pipe:.1f}x "
          f"(against the compiled loop alone: {t_base / t_loop:.1f}x)")
    met = t_base / t_pipe >= 20 and t_pipe < 2
    print(f"target (>= 20x and < 2 s): {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
