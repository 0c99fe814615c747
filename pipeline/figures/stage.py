"""The figures stage: every PNG under ``data/processed/<dataset>/figures/``.

Every figure is drawn from the artifacts of the earlier stages (ingest tables,
fit artifacts, simulated cases); the fit draws none itself. ``FIGURES`` lists
them with the cases each shows; the rule ``figures`` declares one output per entry.
"""

from __future__ import annotations

import logging
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import xarray as xr

from ..vehicle import load_vehicle
from . import results
from .fit import aero_fit_quality

log = logging.getLogger(__name__)

# figure -> the cases it shows (drawn with those that exist)
FIGURES = {
    "fsi_convergence.png": (),
    "monitor_deformation.png": (),
    "aero_table.png": (),
    "aero_fit_quality.png": (),
    "mode_shapes.png": (),
    "open_loop.png": ("open_loop_low", "open_loop_high"),
    "tracking.png": ("ttc", "sec"),
    "elastic_ttc_sec.png": ("ttc", "sec"),
    "thrust_ttc_sec.png": ("ttc", "sec"),
    "control_demand_ttc_sec.png": ("ttc", "sec"),
    "observer_sec.png": ("sec",),
    "pitch_control.png": ("sec", "sec_pitch"),
    "best_variant.png": ("ttc", "sec_lqr"),
    "from_rest.png": ("sec_lqr_rest", "sec_lqr_unguided_rest", "ttc_rest"),
}


def _placeholder(target: Path, text: str) -> Path:
    fig, ax = plt.subplots(figsize=(6, 2))
    ax.axis("off")
    ax.text(0.5, 0.5, text, ha="center", va="center")
    return results._save(fig, target)


def run_figures(ingest_dir, fit_dir, sim_dir, out_dir) -> list[Path]:
    """Draw every figure of ``FIGURES`` into ``out_dir`` from the ingest tables and vehicle
    (``ingest/vehicle.json``), the fit artifacts and the simulated cases in ``sim_dir``
    (a case figure whose cases are all missing is a placeholder that says so)."""
    ingest_dir, fit_dir, sim_dir, out_dir = map(Path, (ingest_dir, fit_dir, sim_dir, out_dir))
    vehicle = load_vehicle(ingest_dir)
    hist = pd.read_parquet(ingest_dir / "coefficient_histories.parquet")
    mon = pd.read_parquet(ingest_dir / "monitor_histories.parquet")
    steady = pd.read_parquet(fit_dir / "steady_coefficients.parquet")
    quality = pd.read_parquet(fit_dir / "aero_fit_quality.parquet")
    cv_points = pd.read_parquet(fit_dir / "aero_fit_points.parquet")
    shapes = pd.read_parquet(ingest_dir / "mode_shapes.parquet")
    modes = pd.read_parquet(ingest_dir / "modes.parquet")
    with xr.open_dataset(fit_dir / "aero_table.nc") as t, \
            xr.open_dataset(fit_dir / "modal_basis.nc") as b:
        table, basis = t.load(), b.load()
    cond = pd.read_parquet(ingest_dir / "conditions.parquet")
    # the paper's Fig. 5 condition (V = 10, alpha = 0, beta = 30) when present
    d = ((cond["V"] - 10) ** 2 + cond["alpha_deg"] ** 2 + (cond["beta_deg"] - 30) ** 2)
    pick = cond.loc[d.idxmin(), "condition"]
    out = [results.fsi_convergence(hist, steady, pick, out_dir / "fsi_convergence.png")]
    mon_conds = [c for c in cond.sort_values(["beta_deg", "alpha_deg", "V"])["condition"]
                 if c in set(mon["condition"].astype(str))]
    sel = mon_conds[:: max(1, len(mon_conds) // 6)][:6]
    out.append(results.monitor_deformation(mon, sel, out_dir / "monitor_deformation.png")
               if sel else _placeholder(out_dir / "monitor_deformation.png",
                                        "no monitor histories in this dataset"))
    out.append(results.aero_table(table, out_dir / "aero_table.png"))
    out.append(aero_fit_quality(quality, cv_points, str(table.attrs["method"]),
                                out_dir / "aero_fit_quality.png"))
    out.append(results.mode_shapes(shapes, modes, basis, out_dir / "mode_shapes.png"))
    f_max = float(vehicle.thrust_limits.f_max_N)
    cache: dict[str, xr.Dataset] = {}

    def cases(names):
        got = {}
        for n in names:
            p = sim_dir / f"{n}.nc"
            if p.is_file():
                if n not in cache:
                    with xr.open_dataset(p) as ds:
                        cache[n] = ds.load()
                got[n] = cache[n]
        return got

    for fname, names in FIGURES.items():
        if not names:
            continue
        cs = cases(names)
        target = out_dir / fname
        if not cs:
            out.append(_placeholder(target, f"cases {', '.join(names)} not configured"))
            continue
        if fname == "open_loop.png":
            out.append(results.open_loop(cs, target))
        elif fname in ("tracking.png", "pitch_control.png", "best_variant.png"):
            out.append(results.tracking(cs, target))
        elif fname == "elastic_ttc_sec.png":
            out.append(results.elastic(cs, target, "Modal coordinates and mount displacement, "
                                                   "TTC vs SEC"))
        elif fname == "thrust_ttc_sec.png":
            out.append(results.thrust(cs, target, f_max))
        elif fname == "control_demand_ttc_sec.png":
            out.append(results.control_demand(cs, target))
        elif fname == "from_rest.png":
            out.append(results.from_rest(cs, target))
        elif fname == "observer_sec.png":
            out.append(results.observer(next(iter(cs.values())), target, next(iter(cs))))
    log.info("%d figures in %s", len(out), out_dir)
    assert all(np.isfinite([p.stat().st_size for p in out]))
    return out
