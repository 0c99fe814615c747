"""The comparison recording: several cases of one dataset side by side in one ``.rrd``
(issue 27 §1; ``docs/recordings.md``, "The comparison recording").

One Rerun recording holds every case of config.yaml ``recordings.comparison`` (by
default TTC ``ttc``, the paper's SEC ``sec`` and the recommended controller
``sec_lqr``) on one ``sim_time`` timeline, each under its own prefix
(``/<case>/world/...``: the same entities as its own recording, under the case's name).
The hull views stand next to each other, one per case, on one colour scale (the largest
of the cases' scales, so a colour is the same displacement in every view); the time
series are overlaid, one plot per quantity with one series per case
(``/timeseries/<quantity>/<case>``), in the case's colour. One blueprint is sent with it.

Two recordings opened in one viewer are two recordings, of which the viewer shows one at a
time; this file is one recording, so the cases share the views and the time cursor.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..errors import ConfigError, InputError
from ..io import atomic_path
from ..options import RecordingOptions
from ..vehicle import Vehicle, load_vehicle
from .recording import (
    APPLICATION_ID,
    TIMELINE,
    CaseData,
    _log_scene,
    _log_static,
    _send_series,
    _series_style,
    hull_eye,
    load_case,
)

log = logging.getLogger(__name__)

C_CASES = [(31, 119, 180, 255), (255, 127, 14, 255), (44, 160, 44, 255), (214, 39, 40, 255),
           (148, 103, 189, 255), (140, 86, 75, 255), (227, 119, 194, 255),
           (127, 127, 127, 255)]
"""The cases' colours, in the order of ``recordings.comparison`` (tab10)."""

COMPARISON_FILE = "comparison.rrd"


def comparison_cases(cases: list[str] | tuple[str, ...], dataset_cases, dataset: str,
                     source: str = "config.yaml") -> tuple[str, ...]:
    """The comparison's cases, each required to be one of the dataset's cases (its
    ``run_cases`` when it names them): else a ConfigError naming the missing ones."""
    have = sorted(dataset_cases)
    missing = [c for c in cases if c not in have]
    if missing:
        raise ConfigError(f"recordings.comparison of dataset {dataset!r} names case(s) "
                          f"{missing} the dataset does not run (its cases: {have}); remove "
                          "them from recordings.comparison or add them to the dataset's "
                          "cases (run_cases)", source, column="recordings.comparison")
    return tuple(cases)


def _quantities(c: CaseData) -> list[tuple[str, str, np.ndarray]]:
    """(entity under /timeseries, view title with unit, values (n,)) compared per case."""
    e = c.X[:, :3] - c.Xr[:, :3]
    yaw_err = (c.X[:, 5] - c.Xr[:, 5] + np.pi) % (2 * np.pi) - np.pi
    out = [("position_error", "Position error |p - p_ref| (m)", np.linalg.norm(e, axis=1)),
           ("roll", "Roll (deg)", np.degrees(c.X[:, 3])),
           ("pitch", "Pitch (deg)", np.degrees(c.X[:, 4])),
           ("yaw_error", "Yaw error psi - psi_ref (deg)", np.degrees(yaw_err))]
    out += [(f"modal/{m}", f"Modal coordinate {m} (m kg^1/2)", c.q[:, j])
            for j, m in enumerate(c.modes)]
    out += [("thrust_total", "Total thrust sum f (N)", c.f.sum(axis=1)),
            ("saturated", "Propellers at a limit (count)", c.sat.sum(axis=1).astype(float)),
            ("mount_displacement", "Largest mount displacement |d| (m, true scale)",
             np.linalg.norm(c.dm, axis=2).max(axis=1))]
    return out


def _summary_markdown(cases: list[CaseData], names, opts: RecordingOptions,
                      cmax: float) -> str:
    rows = []
    for c, name in zip(cases, names):
        e = np.linalg.norm(c.X[:, :3] - c.Xr[:, :3], axis=1)
        rows.append(f"| {name} | {c.sim.attrs.get('controller')} | {c.sim.attrs.get('status')} "
                    f"| {c.t[-1]:g} | {float(np.sqrt(np.mean(e ** 2))):.3g} | "
                    f"{float(e.max()):.3g} | {float(np.abs(c.q).max()):.3g} |")
    return f"""# {cases[0].vehicle.name}: {', '.join(names)}

One hull view per case (body axes, deformation drawn **x {opts.exaggeration:g}**, colour
= true |u| on one scale for all, blue 0 to red {1000 * cmax:.3g} mm); time series
overlaid, one colour per case (legend). Timeline `{TIMELINE}` (s).

| case | controller | status | end (s) | RMS position error (m) | max (m) | max abs q (m kg^1/2) |
|---|---|---|---|---|---|---|
{chr(10).join(rows)}

Each case's own recording (`recordings/<case>.rrd`) has every channel; its entities are
here too, under `/<case>/`.
"""


def comparison_blueprint(cases: list[CaseData], names, quantities) -> rrb.Blueprint:
    """The hull views side by side on top; the trajectories, the summary and a grid of
    overlaid time series below."""
    t0 = min(float(c.t[0]) for c in cases)
    t1 = max(float(c.t[-1]) for c in cases)
    eye = hull_eye(cases[0].v0)
    hulls = [rrb.Spatial3DView(origin=f"/{n}/world/body", name=f"Hull: {n}",
                               eye_controls=eye, background=(30, 30, 40)) for n in names]
    traj = rrb.Spatial3DView(
        origin="/", name="Trajectories", background=(30, 30, 40),
        contents=[f"/{n}/world/{e}" for n in names
                  for e in ("trajectory", "reference_trajectory", "body/hull")])
    axis = rrb.TimeAxis(view_range=rr.TimeRange(
        start=rr.TimeRangeBoundary.absolute(seconds=t0),
        end=rr.TimeRangeBoundary.absolute(seconds=t1)))
    series = [rrb.TimeSeriesView(origin=f"/timeseries/{key}", name=title, axis_x=axis,
                                 plot_legend=rrb.Corner2D.RightTop)
              for key, title in quantities]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(*hulls),
            rrb.Horizontal(
                rrb.Vertical(traj, rrb.TextDocumentView(origin="/info", name="Cases"),
                             row_shares=[3, 2]),
                rrb.Grid(*series, grid_columns=4),
                column_shares=[1, 3]),
            row_shares=[2, 3]),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )


def write_comparison(sims: dict[str, str | Path], basis_nc: str | Path,
                     mode_shapes_parquet: str | Path, vehicle: Vehicle | str | Path,
                     out_rrd: str | Path, options: RecordingOptions | None = None) -> dict:
    """Write the comparison recording of the cases ``sims`` (case name -> ``sim/<case>.nc``,
    in the order shown) of one dataset; returns what was written (path, cases, size, s).
    """
    t_start = time.perf_counter()
    opts = options or RecordingOptions()
    if not sims:
        raise InputError("no cases to compare; expected at least one sim/<case>.nc",
                         str(out_rrd))
    if not isinstance(vehicle, Vehicle):
        vehicle = load_vehicle(vehicle)
    out_rrd = Path(out_rrd)
    names = list(sims)
    cases = [load_case(sims[n], basis_nc, mode_shapes_parquet, vehicle, opts) for n in names]
    cmax = max(c.cmax for c in cases)
    per_case = [_quantities(c) for c in cases]
    quantities = [(k, title) for k, title, _ in per_case[0]]
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"{vehicle.name}/comparison",
                             send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    infos = {n: c.info(opts, cmax) for n, c in zip(names, cases)}
    with atomic_path(out_rrd) as tmp:
        rec.save(tmp, default_blueprint=comparison_blueprint(cases, names, quantities))
        rec.send_property("pipeline", rr.AnyValues(info=json.dumps(
            {"comparison": names, "dataset": vehicle.name, "color_max_m": cmax,
             "cases": infos}, sort_keys=True, default=str)))
        rec.log("/", rr.ViewCoordinates.FRD, static=True)  # x north, y east, z down
        rec.log("info", rr.TextDocument(_summary_markdown(cases, names, opts, cmax),
                                        media_type=rr.MediaType.MARKDOWN), static=True)
        for i, (n, c, qs) in enumerate(zip(names, cases, per_case)):
            color = C_CASES[i % len(C_CASES)]
            _log_static(rec, infos[n], opts, c, prefix=f"{n}/", traj_color=color)
            _log_scene(rec, c, opts, cmax, prefix=f"{n}/")
            for key, _, values in qs:
                path = f"timeseries/{key}/{n}"
                _series_style(rec, path, [n], [color], width=1.5)
                _send_series(rec, c, opts, path, values)
        rec.flush()
        rec.disconnect()
    size = out_rrd.stat().st_size
    wt = time.perf_counter() - t_start
    log.info("wrote %s: cases %s, %.1f MB in %.2f s", out_rrd, names, size / 1e6, wt)
    return {"path": out_rrd, "cases": names, "size_bytes": size, "write_time_s": wt,
            "color_max_m": cmax, "n_mesh_frames": {n: len(c.km) for n, c in zip(names, cases)}}
