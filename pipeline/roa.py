"""The region of attraction: does a case's controller hold the track from the starts a
user would meet?

For each evaluated case (config.yaml ``roa``, :class:`pipeline.options.RoaOptions`;
docs/roa.md), N starts are drawn over a stated box by a Latin hypercube
(``scipy.stats.qmc.LatinHypercube``, scrambled, seeded: each perturbation's range cut
into N equal bins, one start in each), and every start is run through the batched
simulator (:func:`pipeline.sim.batch.run_batch`: the single case's compiled loop,
metrics only) for ``duration_s``. The perturbations, each added to the case's own start:

- ``heading_offset_deg``: the start's yaw (``initial_rotation_rad[2]``);
- ``lateral_offset_m``: horizontal, square to the track, starboard of it positive
  (written into ``initial_offset_m`` along the track's y axis: the inertial y when the
  track runs north);
- ``vertical_offset_m``: the inertial z, down positive (``initial_offset_m[2]``);
- ``sideslip_deg`` (``initial_sideslip_rad``) and ``speed_error_m_s``
  (``initial_speed_error_m_s``): a start on the track only; a start from rest has no
  velocity to turn or scale, so these are NaN in its rows (not applied).

A start is ``tracked`` when its run completes (``status`` ok) and its RMS position error
over the last 100 s (the loop's ``rms_position_error_last100s_m``, the whole run when it
is shorter) is below ``threshold_m``. A start that fails numerically is a row with its
status and stop reason, tracked False: one failure never takes the stage down (the
batch's rule, issue 14). The stage writes ``metrics/roa.parquet`` (one row per start)
and ``figures/roa.png`` (the outcome over the box, one panel per case); the metrics
stage adds each case's tracked fraction to ``metrics.parquet`` (:func:`tracked_fractions`).
"""

from __future__ import annotations

import copy
import json
import logging
import math
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import ConfigError
from .io import atomic_path, machine_record, provenance, write_parquet
from .options import ROA_BOX_UNITS, CaseOptions, Controller, Initial, RoaBox, RoaOptions

log = logging.getLogger(__name__)

PERTURBATIONS = {"heading_deg": "heading_offset_deg", "lateral_m": "lateral_offset_m",
                 "vertical_m": "vertical_offset_m", "sideslip_deg": "sideslip_deg",
                 "speed_error_m_s": "speed_error_m_s"}
"""Each key of ``roa.box`` and its column in roa.parquet (the unit in the name)."""
ON_TRACK_ONLY = ("sideslip_deg", "speed_error_m_s")
"""Perturbations of the velocity: a start from rest has none (NaN in its rows)."""
RMS = "rms_position_error_last100s_m"
KEPT = ("status", "stop_reason", "completed", "simulated_s", "rms_position_error_m",
        RMS, "final_position_error_m", "max_position_error_m", "rms_yaw_error_rad",
        "saturation_fraction")
"""The batch's columns kept per start."""
COLUMNS = ["case", "start", "controller", "initial", *PERTURBATIONS.values(), RMS, "status",
           "tracked", "stop_reason", "completed", "simulated_s", "rms_position_error_m",
           "final_position_error_m", "max_position_error_m", "rms_yaw_error_rad",
           "saturation_fraction"]
"""roa.parquet's columns, in order."""


def roa_options(d: Mapping | None, where: str = "roa") -> RoaOptions:
    """The ``roa`` section as options (:meth:`RoaOptions.from_dict`), its window checked
    against the loop's.

    Raises
    ------
    ConfigError
        Naming the key: a reversed range, fewer than one start, a window other than the
        loop's 100 s (pipeline.sim.run_metrics.LAST_S).
    """
    from .sim.run_metrics import LAST_S

    o = RoaOptions.from_dict(d, where)
    if o.last_s != LAST_S:
        raise ConfigError(f"{where}.last_s = {o.last_s:g} s; the loop accumulates the RMS "
                          f"position error over its last {LAST_S:g} s only "
                          "(pipeline.sim.run_metrics.LAST_S)", "config.yaml",
                          column=f"{where}.last_s", hint=f"write {LAST_S:g}")
    return o


def roa_cases(cfg: Mapping, dataset: str) -> dict[str, dict]:
    """The cases the region of attraction evaluates on one dataset, name -> case dict.

    Parameters
    ----------
    cfg : mapping
        The dataset's configuration (:func:`pipeline.config.dataset_config`: its
        overrides merged in).
    dataset : str
        Its name (for messages).

    Returns
    -------
    dict
        ``roa.cases`` among the cases the dataset runs (``run_cases``, else every case),
        in that order; without ``roa.cases``, every run case whose controller is closed
        loop, sorted. Empty when ``roa.enabled`` is false.

    Raises
    ------
    ConfigError
        ``roa.cases`` or ``roa.n_starts_by_case`` names a case config.yaml does not have;
        the roa section is not valid (:func:`roa_options`).
    """
    o = roa_options(cfg.get("roa"))
    cases = cfg.get("cases") or {}
    for key, names in (("cases", o.cases or ()), ("n_starts_by_case", o.n_starts_by_case),
                       ("duration_s_by_case", o.duration_s_by_case)):
        unknown = sorted(set(names) - set(cases))
        if unknown:
            raise ConfigError(f"roa.{key} of dataset {dataset!r} names unknown case(s) "
                              f"{unknown}; cases: {sorted(cases)}", "config.yaml",
                              column=f"roa.{key}")
    if not o.enabled:
        return {}
    run = cfg.get("run_cases")
    run = sorted(cases) if run is None else list(run)
    if o.cases is None:
        chosen = [c for c in sorted(run) if CaseOptions.from_dict(
            copy.deepcopy(cases[c]), where=f"cases.{c}").controller != Controller.OPEN_LOOP]
    else:
        chosen = [c for c in o.cases if c in run]
        skipped = [c for c in o.cases if c not in run]
        if skipped:
            log.info("roa: %s not run on %s (run_cases): left out", ", ".join(skipped),
                     dataset)
    return {c: copy.deepcopy(cases[c]) for c in chosen}


def draw_starts(box: RoaBox, n: int, seed: int) -> pd.DataFrame:
    """``n`` starts over ``box`` from a scrambled Latin hypercube.

    Parameters
    ----------
    box : RoaBox
        The range [lo, hi] of each perturbation (lo = hi fixes it).
    n : int
        Starts, at least 1.
    seed : int
        Seed of ``scipy.stats.qmc.LatinHypercube``: the same seed and n give the same
        starts on any machine.

    Returns
    -------
    DataFrame
        ``start`` (0 .. n - 1) and one column per perturbation (:data:`PERTURBATIONS`,
        in deg, m and m/s). Each perturbation's range is cut into n equal bins and holds
        exactly one start in each.
    """
    from scipy.stats import qmc

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ConfigError(f"roa.n_starts = {n!r}; expected a whole number of starts, at "
                          "least 1", "config.yaml", column="roa.n_starts")
    u = qmc.LatinHypercube(d=len(PERTURBATIONS), rng=np.random.default_rng(int(seed))
                           ).random(int(n))
    out = {"start": np.arange(int(n))}
    for j, (key, col) in enumerate(PERTURBATIONS.items()):
        lo, hi = map(float, getattr(box, key))
        if lo > hi:
            raise ConfigError(f"roa.box.{key}: [{lo:g}, {hi:g}] is a reversed range; "
                              "expected lo <= hi", "config.yaml", column=f"roa.box.{key}")
        out[col] = lo + (hi - lo) * u[:, j]
    return pd.DataFrame(out)


def start_case(case: CaseOptions, start: Mapping, duration_s: float) -> CaseOptions:
    """``case`` moved to one start (a row of :func:`draw_starts`), run for ``duration_s``.

    The heading offset is added to the yaw, the lateral offset along the track's
    starboard axis (the track's heading from ``reference_velocity_m_s``) and the
    vertical one along z to ``initial_offset_m``; on the track, the sideslip and the
    speed error are added to the case's own (a start from rest has no velocity: they
    are not applied).
    """
    vx, vy, _ = case.reference_velocity_m_s
    psi = math.atan2(vy, vx)
    lat = float(start["lateral_offset_m"])
    off = (-math.sin(psi) * lat, math.cos(psi) * lat, float(start["vertical_offset_m"]))
    roll, pitch, yaw = case.initial_rotation_rad
    changes = {
        "duration_s": float(duration_s),
        "initial_offset_m": tuple(float(a + b) for a, b in zip(case.initial_offset_m, off)),
        "initial_rotation_rad": (float(roll), float(pitch),
                                 float(yaw + math.radians(float(start["heading_offset_deg"])))),
    }
    if case.initial == Initial.ON_TRACK:
        changes["initial_sideslip_rad"] = float(
            case.initial_sideslip_rad + math.radians(float(start["sideslip_deg"])))
        changes["initial_speed_error_m_s"] = float(
            case.initial_speed_error_m_s + float(start["speed_error_m_s"]))
    return case.replace(**changes)


def run_starts(vehicle, table, basis, name: str, case: CaseOptions, starts: pd.DataFrame,
               options: RoaOptions, threads: int | None = None) -> pd.DataFrame:
    """Every start of one case through the batch: one row per start (:data:`COLUMNS`).

    Parameters
    ----------
    vehicle, table, basis
        The dataset (pipeline.vehicle.Vehicle, aero_table.nc, modal_basis.nc).
    name : str
        The case's name.
    case : CaseOptions
        The case as configured (its own start, which the perturbations move).
    starts : DataFrame
        :func:`draw_starts`'s table (or any with its columns).
    options : RoaOptions
        ``duration_of(name)`` and ``threshold_m`` are used.
    threads : int, optional
        Batch threads (default: every core this process may use).
    """
    from .sim.batch import run_batch

    opts = [start_case(case, r, options.duration_of(name)) for _, r in starts.iterrows()]
    labels = [f"{name}/roa/{int(s)}" for s in starts["start"]]
    t0 = time.perf_counter()
    df = run_batch(vehicle, table, basis, opts, labels, threads=threads)
    wall = time.perf_counter() - t0
    out = starts.reset_index(drop=True).copy()
    if case.initial != Initial.ON_TRACK:
        for k in ON_TRACK_ONLY:
            out[PERTURBATIONS[k]] = np.nan  # not applied: a start from rest has no velocity
    out.insert(0, "case", name)
    out.insert(2, "controller", str(case.controller))
    out.insert(3, "initial", str(case.initial))
    for k in KEPT:
        out[k] = df[k].to_numpy()
    rms = out[RMS].to_numpy(float)
    out["tracked"] = out["completed"].astype(bool).to_numpy() & np.isfinite(rms) & (
        rms < options.threshold_m)
    out = out[COLUMNS]
    out.attrs["wall_s"] = wall
    return out


def run_roa(vehicle, table, basis, cases: Mapping[str, CaseOptions],
            options: RoaOptions | None = None, threads: int | None = None) -> pd.DataFrame:
    """The region of attraction of every case given: :func:`draw_starts` (the case's
    number of starts, the options' box and seed), then :func:`run_starts`, one batch per
    case, its progress and outcome logged.

    Returns
    -------
    DataFrame
        One row per start of every case (:data:`COLUMNS`), cases in the order given;
        ``attrs["wall_s"]``: the wall time per case (s).
    """
    o = options or RoaOptions()
    parts, walls = [], {}
    total = sum(o.starts_of(c) for c in cases)
    done = 0
    log.info("roa: %d case(s), %d starts of %g s (by case %s; seed %d; box %s)", len(cases),
             total, o.duration_s, o.duration_s_by_case, o.seed,
             {k: list(getattr(o.box, k)) for k in ROA_BOX_UNITS})
    for name, case in cases.items():
        n = o.starts_of(name)
        df = run_starts(vehicle, table, basis, name, case, draw_starts(o.box, n, o.seed), o,
                        threads)
        done += n
        walls[name] = df.attrs["wall_s"]
        failed = int((df["status"] != "ok").sum())
        log.info("roa %s: %d/%d tracked (%.0f %%), %d not ok; %.1f s (%d/%d starts done)",
                 name, int(df["tracked"].sum()), n, 100 * df["tracked"].mean(), failed,
                 walls[name], done, total)
        parts.append(df)
    out = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=COLUMNS)
    out.attrs["wall_s"] = walls
    return out


def tracked_fractions(roa: pd.DataFrame) -> pd.DataFrame:
    """Per case of roa.parquet: ``roa_starts``, ``roa_tracked`` (starts) and
    ``roa_tracked_fraction`` (1), indexed by case."""
    if roa is None or not len(roa):
        return pd.DataFrame(columns=["roa_starts", "roa_tracked", "roa_tracked_fraction"],
                            index=pd.Index([], name="case"))
    g = roa.groupby("case", sort=False)["tracked"]
    return pd.DataFrame({"roa_starts": g.size().astype(int),
                         "roa_tracked": g.sum().astype(int),
                         "roa_tracked_fraction": g.mean().astype(float)})


def roa_figure(roa: pd.DataFrame, options: RoaOptions, path: str | Path) -> Path:
    """The outcome over the box, one panel per case: each start at its heading offset
    (deg) and lateral offset (m), coloured by its RMS position error over the last 100 s
    (log scale), a filled circle when tracked, a cross when not (a failed start, not
    ok, a black cross); the tracked fraction in the panel's title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    cases = list(dict.fromkeys(roa["case"])) if len(roa) else []
    ncol = min(4, max(1, len(cases)))
    nrow = max(1, math.ceil(len(cases) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol + 1.2, 3.3 * nrow + 0.6),
                             squeeze=False, layout="constrained")
    thr = options.threshold_m
    norm = LogNorm(vmin=min(1e-3, thr / 10), vmax=max(1e3, thr * 100))
    cmap = plt.get_cmap("viridis")
    sc = None
    for ax, case in zip(axes.flat, cases):
        g = roa[roa["case"] == case]
        rms = g[RMS].to_numpy(float).clip(norm.vmin, norm.vmax)
        ok = g["status"].to_numpy() == "ok"
        tr = g["tracked"].to_numpy(bool)
        x, y = g["heading_offset_deg"].to_numpy(float), g["lateral_offset_m"].to_numpy(float)
        if tr.any():
            sc = ax.scatter(x[tr], y[tr], c=rms[tr], cmap=cmap, norm=norm, marker="o", s=28,
                            edgecolors="k", linewidths=0.4)
        lost = ok & ~tr
        if lost.any():
            sc = ax.scatter(x[lost], y[lost], c=rms[lost], cmap=cmap, norm=norm, marker="X",
                            s=40)
        if (~ok).any():
            ax.scatter(x[~ok], y[~ok], color="k", marker="x", s=30)
        n, k = len(g), int(tr.sum())
        extra = f", {int((~ok).sum())} not ok" if (~ok).any() else ""
        ax.set_title(f"{case}\n{k}/{n} tracked ({100 * k / max(n, 1):.0f} %){extra}",
                     fontsize=9)
        ax.set(xlim=_lim(options.box.heading_deg), ylim=_lim(options.box.lateral_m),
               xlabel="heading offset (deg)", ylabel="lateral offset, starboard + (m)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(cases):]:
        ax.axis("off")
    if not cases:
        axes.flat[0].text(0.5, 0.5, "no case evaluated (roa.cases, roa.enabled)",
                          ha="center", va="center", transform=axes.flat[0].transAxes)
    if sc is not None:
        cb = fig.colorbar(sc, ax=axes, shrink=0.8)
        cb.set_label("RMS position error, last 100 s (m)")
        cb.ax.axhline(thr, color="r", lw=1.5)
    runs = f"{options.duration_s:g} s runs" + "".join(
        f", {c} {t:g} s" for c, t in options.duration_s_by_case.items() if c in cases)
    fig.suptitle(f"region of attraction: {runs}; tracked = status ok "
                 f"and RMS below {thr:g} m over the last {options.last_s:g} s\n"
                 "o tracked, X completed but lost, black x stopped (not ok)", fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    return Path(path)


def _lim(rng) -> tuple[float, float]:
    lo, hi = map(float, rng)
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    return lo - pad, hi + pad


def run_stage(ingest_dir: str | Path, fit_dir: str | Path, cases: Mapping[str, dict],
              options: Mapping | None, out: str | Path, figure: str | Path,
              threads: int | None = None) -> list[Path]:
    """The ``roa`` rule: every start of the given cases, roa.parquet and roa.png.

    Parameters
    ----------
    ingest_dir, fit_dir
        The dataset's ingest and fit folders (vehicle.json, aero_table.nc, modal_basis.nc).
    cases : mapping
        name -> case dict (config.yaml ``cases``): the cases to evaluate
        (:func:`roa_cases` chooses them for the workflow).
    options : mapping or None
        config.yaml ``roa``.
    out, figure
        metrics/roa.parquet and figures/roa.png, each written whole or not at all.
    threads : int, optional
        Batch threads.
    """
    from .provenance import input_record
    from .sim.stage import input_files, load_inputs

    o = roa_options(options)
    chosen = {n: CaseOptions.from_dict(copy.deepcopy(d), where=f"cases.{n}")
              for n, d in cases.items()}
    t0 = time.perf_counter()
    if chosen:
        vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
        df = run_roa(vehicle, table, basis, chosen, o, threads)
        up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    else:
        log.info("roa: no case to evaluate")
        df, up = pd.DataFrame(columns=COLUMNS), {}
    wall = time.perf_counter() - t0
    meta = provenance("roa", **input_record(input_files(ingest_dir, fit_dir), Path(out).parent),
                      options={"roa": o.to_dict(),
                               "cases": {n: c.to_dict() for n, c in chosen.items()}},
                      dataset=up.get("dataset"), dataset_sha256=up.get("dataset_sha256"),
                      machine=machine_record(), wall_s=wall,
                      wall_s_per_case=dict(df.attrs.get("wall_s", {})))
    # each written atomically; the figure first, removed again if the table cannot be
    # written: the pair is there whole or not at all
    fig = roa_figure(df, o, figure)
    try:
        paths = [write_parquet(df, out, meta), fig]
    except BaseException:
        Path(fig).unlink(missing_ok=True)
        raise
    log.info("roa: %d starts of %d case(s) in %.1f s", len(df), len(chosen), wall)
    return paths
