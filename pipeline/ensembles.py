"""Which claim cases are chaotic, and the ensembles of perturbed starts that judge them.

MODEL.md §8: "chaotic saturated cases are judged over an ensemble of slightly
perturbed starts". ``metrics/ensembles.parquet`` holds, for the claim cases a
dataset runs (pipeline.claims.CLAIM_CASES), every run of two batches
(pipeline.sim.batch.run_batch: the single case's compiled loop, metrics only):

1. **Chaos probe.** Each case as configured (``kind = nominal``), and four times
   with its start moved (``kind = probe``): by ``probe_m`` (1 um) in position and
   ``probe_rad`` (1 urad) in attitude along two seeded random directions, and by a
   thousandth of that along the same directions (the linearity check). The
   relative change of a metric is |change| / max(|nominal|, floor) with the
   floors of :data:`CHAOS_METRICS` (0.1 m, 0.01 rad, 1 mm: the scale below which
   a claim does not look); ``chaos_rel`` is the largest over the metrics and the
   two 1 um probes, ``chaos_rel_small`` the same at a thousandth. A case is
   ``chaotic`` when ``chaos_rel`` exceeds ``chaos_threshold`` (1 %: a
   micrometre moves a metric by a per cent) and the response is not
   ``linear`` (a thousandth of the probe moves the metrics by about a
   thousandth as much, :func:`is_linear`: an amplification, such as a heading
   error integrated over the run or the Euler angles near 90 deg of pitch,
   which the last bits of a machine cannot move by anything visible), or when
   a probe changes the run's status. A chaotic response saturates: the
   thousandth probe moves the metrics about as much as the full one.
2. **Ensemble.** Each chaotic case ``ensemble_size`` (32) more times
   (``kind = member``), its start moved by exactly ``offset_m`` (1 mm) in
   position and ``rotation_rad`` (1 mrad) in attitude, in directions uniform on
   the sphere drawn with ``numpy.random.default_rng(seed)``; member k of every
   case gets the same perturbation.

The perturbations add to the case's own ``initial_offset_m`` and
``initial_rotation_rad`` (pipeline.options). Every row carries its case's chaos
measure. Cost: 5 runs per claim case and 32 per chaotic one (on the reference
dataset about 6 x 5 + 2 x 32 runs of 300 s).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .claims import CLAIM_CASES
from .io import machine_record, provenance, write_parquet
from .options import ClaimsOptions

log = logging.getLogger(__name__)

CHAOS_METRICS = {
    "rms_position_error_m": 0.1, "rms_position_error_last100s_m": 0.1,
    "final_position_error_m": 0.1, "max_position_error_m": 0.1,
    "altitude_change_m": 0.1, "max_altitude_change_m": 0.1,
    "final_pitch_rad": 0.01, "max_abs_pitch_rad": 0.01, "final_yaw_error_rad": 0.01,
    "rms_yaw_error_rad": 0.01, "rms_disp_mean_m": 1e-3, "final_disp_mean_m": 1e-3,
}
"""The metrics the chaos probe compares, with the floor (SI units) of each relative change:
a change is relative to the nominal value, or to the floor when the value is smaller
(0.1 m of position, 0.01 rad, 1 mm of mount displacement: the resolution of the claims).
Counts of threshold crossings (the saturation fraction, the stop time) are left out: they
move by a sample under any perturbation; a changed status is recorded."""
SMALL = 1e-3
"""The linearity probe's size relative to probe_m and probe_rad."""
PERTURBATION = ("offset_x_m", "offset_y_m", "offset_z_m", "rotation_roll_rad",
                "rotation_pitch_rad", "rotation_yaw_rad")


def directions(n: int, rng: np.random.Generator) -> np.ndarray:
    """n unit vectors uniform on the sphere, (n, 3)."""
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators of the probe's and the members' directions from one seed."""
    a, b = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


def perturbations(n: int, offset_m: float, rotation_rad: float, seed: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The position offsets (n, 3; m) and Euler-angle offsets (n, 3; rad) of an ensemble's
    n starts: magnitudes exactly offset_m and rotation_rad, directions uniform on the
    sphere, from the members' stream of :func:`streams` (member k's perturbation is the
    same whatever n > k)."""
    v = streams(seed)[1].normal(size=(n, 6))
    unit = [v[:, s] / np.linalg.norm(v[:, s], axis=1, keepdims=True) for s in
            (slice(0, 3), slice(3, 6))]
    return offset_m * unit[0], rotation_rad * unit[1]


def perturbed(case, dp, dr):
    """The case with its start moved by dp (m, inertial) and its Euler angles by dr (rad)."""
    return case.replace(
        initial_offset_m=tuple(float(a + b) for a, b in zip(case.initial_offset_m, dp)),
        initial_rotation_rad=tuple(float(a + b) for a, b in zip(case.initial_rotation_rad, dr)))


def chaos_measure(nominal: Mapping, probes: list[tuple[float, Mapping]]) -> dict:
    """The chaos probe's verdict material for one case.

    Parameters
    ----------
    nominal : mapping
        The nominal run's metrics.
    probes : list of (size, metrics)
        Each probe's size (relative: 1 for probe_m/probe_rad, SMALL for a thousandth)
        and its metrics.

    Returns
    -------
    dict
        ``chaos_rel`` (largest relative change at size 1), ``chaos_rel_small`` (at SMALL),
        ``chaos_metric`` (the metric of chaos_rel), ``status_changed``.
    """
    out = {"chaos_rel": 0.0, "chaos_rel_small": 0.0, "chaos_metric": "",
           "status_changed": False}
    for size, r in probes:
        if r["status"] != nominal["status"]:
            out["status_changed"] = True
        key = "chaos_rel" if size == 1.0 else "chaos_rel_small"
        for m, floor in CHAOS_METRICS.items():
            a, b = float(nominal[m]), float(r[m])
            if not (math.isfinite(a) and math.isfinite(b)):
                rel = 0.0 if math.isfinite(a) == math.isfinite(b) else math.inf
            else:
                rel = abs(b - a) / max(abs(a), floor)
            if rel > out[key]:
                out[key] = rel
                if key == "chaos_rel":
                    out["chaos_metric"] = m
    return out


LINEAR_SLACK = 10.0
"""A response is linear when the thousandth probe moves the metrics by at most this many
times a thousandth of what the full probe does."""


def is_linear(c: Mapping) -> bool:
    """The probe's response scales with the perturbation (a thousandth of the probe moves
    the metrics by about a thousandth as much): an amplification, not chaos. Machine-level
    differences (far below a thousandth of a micrometre) then move the metrics by a
    correspondingly tiny amount, however large the amplification."""
    return c["chaos_rel_small"] <= LINEAR_SLACK * SMALL * c["chaos_rel"]


def is_chaotic(c: Mapping, threshold: float) -> bool:
    """Chaotic: the 1 um probe moves a metric by more than ``threshold`` (relative) and the
    response is not linear, or a probe changes the run's status."""
    return bool(c["status_changed"] or (c["chaos_rel"] > threshold and not c["linear"]))


def claim_cases(cases: Mapping[str, object]) -> dict[str, object]:
    """The dataset's cases that claims name, in CLAIM_CASES order."""
    return {c: cases[c] for c in CLAIM_CASES if c in cases}


def run_ensembles(vehicle, table: xr.Dataset, basis: xr.Dataset, cases: Mapping[str, object],
                  options: ClaimsOptions | None = None, threads: int | None = None
                  ) -> pd.DataFrame:
    """The chaos probe of every case given, then the ensemble of each chaotic one.

    Parameters
    ----------
    vehicle, table, basis
        The dataset (pipeline.vehicle.Vehicle, aero_table.nc, modal_basis.nc).
    cases : mapping name -> CaseOptions
        The cases to probe (normally :func:`claim_cases` of the dataset's).
    options : ClaimsOptions
    threads : int, optional
        Batch threads (default: every core, pipeline.sim.batch.cores).

    Returns
    -------
    DataFrame
        One row per run: case, kind (nominal, probe, member), member, size (the
        perturbation relative to probe or ensemble size), the six perturbation
        components, the batch's columns, and the case's chaos measure.
    """
    from .sim.batch import run_batch

    o = options or ClaimsOptions()
    rng = streams(o.seed)[0]
    dp, dr = directions(2, rng), directions(2, rng)
    specs: list[tuple[str, str, int, float, np.ndarray, np.ndarray]] = []
    for name in cases:
        specs.append((name, "nominal", -1, 0.0, np.zeros(3), np.zeros(3)))
        for size in (1.0, SMALL):
            for j in range(2):
                specs.append((name, "probe", j, size, size * o.probe_m * dp[j],
                              size * o.probe_rad * dr[j]))
    t0 = time.perf_counter()
    log.info("chaos probe: %d cases x 5 runs (%g m, %g rad and a thousandth of it)",
             len(cases), o.probe_m, o.probe_rad)
    probe = _batch(run_batch, vehicle, table, basis, cases, specs, threads)
    chaos = {}
    for name in cases:
        g = probe[probe.case == name]
        nom = g[g.kind == "nominal"].iloc[0]
        pr = [(float(r["size"]), r) for _, r in g[g.kind == "probe"].iterrows()]
        c = chaos_measure(nom, pr)
        c["linear"] = is_linear(c)
        c["chaotic"] = is_chaotic(c, o.chaos_threshold)
        chaos[name] = c
        log.info("chaos probe %s: relative change %.3g at %g (%s), %.3g at a thousandth "
                 "(%s response)%s: %s", name, c["chaos_rel"], o.probe_m,
                 c["chaos_metric"] or "-", c["chaos_rel_small"],
                 "linear" if c["linear"] else "not a linear", "; status changed"
                 if c["status_changed"] else "", "chaotic" if c["chaotic"] else "not chaotic")
    hot = [n for n in cases if chaos[n]["chaotic"]]
    ens = [probe]
    if hot and o.ensemble_size > 0:
        offs, rots = perturbations(o.ensemble_size, o.offset_m, o.rotation_rad, o.seed)
        specs = [(n, "member", k, 1.0, offs[k], rots[k]) for n in hot
                 for k in range(o.ensemble_size)]
        log.info("ensembles: %s, %d starts each (%g m, %g rad; seed %d)", ", ".join(hot),
                 o.ensemble_size, o.offset_m, o.rotation_rad, o.seed)
        ens.append(_batch(run_batch, vehicle, table, basis, cases, specs, threads))
    df = pd.concat(ens, ignore_index=True)
    for k in ("chaos_rel", "chaos_rel_small", "chaos_metric", "status_changed", "linear",
              "chaotic"):
        df[k] = [chaos[c][k] for c in df["case"]]
    df.attrs["wall_s"] = time.perf_counter() - t0
    log.info("ensembles done: %d runs in %.1f s", len(df), df.attrs["wall_s"])
    return df


def _batch(run_batch, vehicle, table, basis, cases, specs, threads) -> pd.DataFrame:
    opts = [perturbed(cases[n], p, r) for n, _, _, _, p, r in specs]
    labels = [f"{n}/{kind}/{k}/{size:g}" for n, kind, k, size, _, _ in specs]
    df = run_batch(vehicle, table, basis, opts, labels, threads=threads)
    log.info("batch of %d runs: setup %.1f s, compiled runs %.1f s", len(opts),
             df.attrs.get("setup_s", math.nan), df.attrs.get("run_s", math.nan))
    df = df.drop(columns=["case"])
    meta = pd.DataFrame(
        [(n, kind, k, size, *p, *r) for n, kind, k, size, p, r in specs],
        columns=["case", "kind", "member", "size", *PERTURBATION])
    return pd.concat([meta, df], axis=1)


def run_stage(ingest_dir: str | Path, fit_dir: str | Path, cases: Mapping[str, dict],
              options: Mapping | None, out: str | Path, threads: int | None = None) -> Path:
    """The ``ensembles`` rule: probe and ensembles of the dataset's claim cases.

    ``cases``: the dataset's case configurations (config.yaml ``cases``, name -> dict); those
    the claims name are run. ``options``: config.yaml ``claims``.
    """
    from .options import CaseOptions
    from .provenance import input_record
    from .sim.stage import input_files, load_inputs

    o = ClaimsOptions.from_dict(options)
    chosen = {n: CaseOptions.from_dict(d, where=f"cases.{n}")
              for n, d in claim_cases(cases).items()}
    if chosen:
        vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
        df = run_ensembles(vehicle, table, basis, chosen, o, threads)
        up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    else:
        log.info("no claim case (%s) among the dataset's cases: nothing to probe",
                 ", ".join(CLAIM_CASES))
        df = pd.DataFrame(columns=["case", "kind", "member", "size", *PERTURBATION, "status",
                                   "completed", "chaos_rel", "chaos_rel_small",
                                   "chaos_metric", "status_changed", "linear", "chaotic"])
        up = {}
    meta = provenance("ensembles", **input_record(input_files(ingest_dir, fit_dir),
                                                  Path(out).parent),
                      options={"claims": asdict(o), "cases": {n: c.to_dict()
                                                            for n, c in chosen.items()}},
                      dataset=up.get("dataset"), dataset_sha256=up.get("dataset_sha256"),
                      machine=machine_record(), wall_s=df.attrs.get("wall_s", 0.0))
    return write_parquet(df, out, meta)
