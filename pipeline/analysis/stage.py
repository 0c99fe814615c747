"""The analysis stage: every case of a dataset -> ``analysis/<case>.nc`` (one job per dataset,
so that cases sharing a plant share its builds and designs, and cases whose linear model is
the same, such as ``ttc`` and ``ttc_rest``, share one analysis)."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import xarray as xr

from ..io import provenance, write_netcdf
from ..provenance import input_record
from ..sim.stage import input_files, load_inputs
from .case import AnalysisOptions, analyse_case
from .model import analysis_key

log = logging.getLogger(__name__)


def run_stage(ingest_dir: str | Path, fit_dir: str | Path, cases: dict[str, dict],
              options: dict | None, out_dir: str | Path) -> list[Path]:
    """Analyse ``cases`` (name -> config dict) and write one NetCDF per case into
    ``out_dir``. Reads ingest/vehicle.json, fit/aero_table.nc and fit/modal_basis.nc."""
    out_dir = Path(out_dir)
    opts = AnalysisOptions.from_dict(options)
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    inputs = input_record(input_files(ingest_dir, fit_dir), out_dir)
    cache: dict = {}
    done: dict[str, tuple[str, xr.Dataset]] = {}
    written = []
    t0 = time.perf_counter()
    for name in sorted(cases):
        key = analysis_key(cases[name])
        if key in done:
            first, ds0 = done[key]
            ds = ds0.copy()
            ds.attrs.update({"case": name, "title": f"linear closed-loop analysis of case {name}",
                             "shared_with": first,
                             "case_options": json.dumps(cases[name], sort_keys=True)})
            log.info("case %s: the linear model of %s (they differ only in their start)",
                     name, first)
        else:
            ds = analyse_case(vehicle, table, basis, name, cases[name], opts, cache)
            done[key] = (name, ds)
            cross = ds.attrs["crossing_speed_m_s"]
            log.info("case %s: %s at %s m/s; first unstable at %s m/s; %.1f s", name,
                     ", ".join(map(str, ds["stability"].values)),
                     ", ".join(f"{v:g}" for v in ds["speed"].values),
                     f"{cross:.3g}" if cross == cross else "none", ds.attrs["wall_time_s"])
        meta = provenance("analysis", **inputs, case=name, options=cases[name],
                          analysis=opts.__dict__, dataset=up.get("dataset", vehicle.name),
                          dataset_sha256=up.get("dataset_sha256"))
        written.append(write_netcdf(ds, out_dir / f"{name}.nc", meta))
    log.info("analysis of %d case(s) (%d distinct linear models) in %.1f s", len(cases),
             len(done), time.perf_counter() - t0)
    return written


def run_report(ingest_dir: str | Path, fit_dir: str | Path, analysis_files: list[Path],
               sim_dir: str | Path, metrics: str | Path, cases: dict[str, dict],
               options: dict | None, out_predictions: str | Path, figures_dir: str | Path,
               out_html: str | Path) -> list[Path]:
    """The predictions against the nonlinear runs (``analysis/predictions.parquet`` and its
    report page) and the analysis figures (pipeline.analysis.figures)."""
    import pandas as pd

    from ..io import read_parquet_meta, write_parquet
    from ..options import CaseOptions
    from ..report import _page, _table, _write
    from ..sim.simulate import prepare
    from . import figures as fg
    from .predictions import predictions

    opts = AnalysisOptions.from_dict(options)
    sim_dir, figures_dir = Path(sim_dir), Path(figures_dir)
    analysis = {}
    for p in map(Path, analysis_files):
        with xr.open_dataset(p) as a:
            analysis[p.stem] = a.load()
    sims = {n: sim_dir / f"{n}.nc" for n in analysis}
    mt = pd.read_parquet(metrics)
    df = predictions(analysis, sims, mt, opts.saturation_threshold)
    files = {f"analysis/{p.name}": p for p in map(Path, analysis_files)}
    files["metrics/metrics.parquet"] = Path(metrics)
    files.update({f"sim/{p.name}": p for p in sims.values() if p.is_file()})
    meta = provenance("analysis", **input_record(files, Path(out_predictions).parent),
                      analysis=opts.__dict__, cases=sorted(analysis),
                      dataset=read_parquet_meta(metrics).get("dataset"))
    out = [write_parquet(df, out_predictions, meta)]
    intro = ("<p>Each case at its own speed: the linear model's prediction (stability of the "
             "sampled closed loop about its operating point, the worst eigenvalue's growth rate "
             "and the state it moves, the dominant oscillation) beside the nonlinear run "
             "(status, saturation, the envelope's growth rate and the dominant frequency of "
             "the same channel). A run saturated for more than "
             f"{100 * opts.saturation_threshold:.0f} % of its samples is outside the linear "
             "model; the note says whether the linear instability is what drives it there. "
             "docs/analysis.md.</p>")
    _write(Path(out_html), _page("Linear predictions against the nonlinear runs",
                                 intro + _table(df)))
    out.append(Path(out_html))
    key = [c for c in opts.key_cases if c in analysis]
    out.append(fg.campbell(analysis, key, figures_dir / "analysis_campbell.png"))
    out.append(fg.margins(analysis, key, figures_dir / "analysis_margins.png"))
    out.append(fg.sigma(analysis, key, figures_dir / "analysis_sigma.png"))
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    runs = {}
    for name in key:
        if name not in cases or not sims[name].is_file():
            continue
        co = CaseOptions.from_dict(cases[name], where=f"cases.{name}")
        if str(co.controller) == "open_loop":
            continue
        s = prepare(vehicle, table, basis, co.replace(duration_s=1.0))
        with xr.open_dataset(sims[name]) as sim:
            runs[name] = fg.allocation_along_run(sim[["q"]].load(), s.ctrl.model.mounts,
                                                 bool(s.ctrl.allocator.deformed),
                                                 int(s.ctrl.allocator.rows))
    out.append(fg.allocation(runs, analysis, key, figures_dir / "analysis_allocation.png"))
    for p in out:
        log.info("wrote %s", p)
    return out


def run_rigid_modes(ingest_dir: str | Path, fit_dir: str | Path, cases: dict[str, dict],
                    options: dict | None, out: str | Path) -> Path:
    """``analysis/rigid_modes.parquet``: the bare airframe's six rigid-body modes at the
    analysis speeds, named and against the literature's approximations
    (pipeline.analysis.rigid_modes), for every open-loop case of ``cases``."""
    from .rigid_modes import AGREEMENT, rigid_modes

    opts = AnalysisOptions.from_dict(options)
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    df = rigid_modes(vehicle, table, basis, cases, opts.speeds_m_s)
    if not len(df):
        log.warning("no open-loop case among %s: the rigid-mode table is empty (add an "
                    "open-loop case to the dataset's cases to get it)", sorted(cases))
    else:
        bad = df[~df["holds"]]
        log.info("rigid modes: %d rows, %d within %.0f %% of the literature's approximation%s",
                 len(df), int(df["holds"].sum()), 100 * AGREEMENT,
                 "" if not len(bad) else "; not: " + ", ".join(
                     f"{r.mode_name} at {r.speed_m_s:g} m/s" for r in bad.itertuples()))
    return _write_table(df, out, ingest_dir, fit_dir, opts, cases, up, vehicle)


def _write_table(df, out, ingest_dir, fit_dir, opts, cases, up: dict, vehicle) -> Path:
    """An analysis table (rigid modes, aeroelastic) written with its provenance: the
    inputs, the analysis options, the cases, the dataset as its fit recorded it."""
    from ..io import write_parquet

    meta = provenance("analysis", **input_record(input_files(ingest_dir, fit_dir),
                                                 Path(out).parent),
                      analysis=opts.__dict__, cases=sorted(cases),
                      dataset=up.get("dataset", vehicle.name),
                      dataset_sha256=up.get("dataset_sha256"))
    return write_parquet(df, out, meta)


def run_aeroelastic(ingest_dir: str | Path, fit_dir: str | Path, cases: dict[str, dict],
                    options: dict | None, out: str | Path) -> Path:
    """``analysis/aeroelastic.parquet``: the divergence and flutter dynamic pressures and
    speeds of the quasi-steady aeroelastic coupling, the restrained modes' and per
    controller of ``cases`` its representative case's loop (pipeline.analysis.aeroelastic;
    docs/analysis.md)."""
    from .aeroelastic import aeroelastic

    opts = AnalysisOptions.from_dict(options)
    vehicle, table, basis = load_inputs(ingest_dir, fit_dir)
    up = json.loads(table.attrs.get("pipeline_provenance", "{}"))
    t0 = time.perf_counter()
    df, s = aeroelastic(vehicle, table, basis, cases, opts.speeds_m_s,
                        opts.aeroelastic_mach_max, opts.neutral_growth_1_s,
                        opts.aeroelastic_nonlinear_check)
    cal = s["calibration"]
    log.info("aeroelastic: strip model g_fore/g_aft z %.4g/%.4g, y %.4g/%.4g (k2 - k1 = "
             "%.4g), calibration residual z %.2g, y %.2g; searched to q = %.4g Pa "
             "(%.4g m/s, Mach %g); det(K - q A_s) = 0 at %.4g Pa", cal.g_fore["z"],
             cal.g_aft["z"], cal.g_fore["y"], cal.g_aft["y"], cal.munk_k, cal.residual["z"],
             cal.residual["y"], s["q_max"], s["v_max"], opts.aeroelastic_mach_max,
             s["q_static"])
    for r in df.itertuples():
        log.info("aeroelastic %s %s: %s", r.controller, r.case or r.analysis, r.status)
    log.info("aeroelastic stage: %.1f s", time.perf_counter() - t0)
    return _write_table(df, out, ingest_dir, fit_dir, opts, cases, up, vehicle)
