"""Cross-dataset comparison: the datasets of one run side by side.

One row per dataset in ``compare/datasets.parquet`` (units in the column
names): the vehicle (``ingest/vehicle.json``; its altitude and air density), the FSI
conditions (count, levels, the dynamic pressure at the top speed, whether
they form a full grid, restarted files, files in the older format, record
length), the structural mesh and the
modes of the reduced basis, the fit (interpolant, steady estimators, leave-one-
out error of the interpolant used), key metrics of every case the datasets
have in common, and how many of the paper's claims hold. A PNG figure shows
the conditions, the basis frequencies, the fit error and the common cases'
metrics beside each other.

Run by the workflow rule ``compare`` (workflow/rules/compare.smk) as
``python -m pipeline.compare``; every input is an artifact of the per-dataset
stages.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import xarray as xr

from .errors import InputError, PipelineError
from .ingest.fluent import parse_report
from .io import atomic_path, provenance, read_parquet_meta, tree_sha256, write_parquet
from .manifest import load_manifest
from .vehicle import load_vehicle

log = logging.getLogger(__name__)

COEFS = ("cx", "cy", "cz", "cl", "cm", "cn")
CASE_METRICS = {  # metrics column -> short name in the comparison (unit kept in the name)
    "rms_position_error_m": "rms_position_error_m",
    "rms_disp_mean_m": "rms_mount_disp_m",
    "saturation_fraction": "saturation_fraction",
    "simulated_s": "simulated_s",
}


@dataclass(frozen=True)
class DatasetArtifacts:
    """Where one dataset's raw folder and processed artifacts are."""

    name: str
    raw_dir: Path
    processed_dir: Path

    def path(self, rel: str) -> Path:
        p = self.processed_dir / rel
        if not p.is_file():
            raise InputError("artifact missing; run the dataset's stages first", p)
        return p


def _conditions(a: DatasetArtifacts) -> dict:
    c = pd.read_parquet(a.path("ingest/conditions.parquet"))
    levels = {k: np.unique(c[k].to_numpy(float)) for k in ("V", "alpha_deg", "beta_deg")}
    full = int(np.prod([v.size for v in levels.values()]))
    return {
        "n_conditions": len(c),
        "n_V_levels": levels["V"].size, "n_alpha_levels": levels["alpha_deg"].size,
        "n_beta_levels": levels["beta_deg"].size,
        "full_grid": bool(len(c.drop_duplicates(["V", "alpha_deg", "beta_deg"])) == full),
        "grid_fill_fraction": len(c) / full,
        "V_min_m_s": float(levels["V"][0]), "V_max_m_s": float(levels["V"][-1]),
        "alpha_min_deg": float(levels["alpha_deg"][0]),
        "alpha_max_deg": float(levels["alpha_deg"][-1]),
        "beta_min_deg": float(levels["beta_deg"][0]),
        "beta_max_deg": float(levels["beta_deg"][-1]),
        "rows_per_condition": float(c["n_rows"].median()),
        "n_restarted_files": int((c["restarts"] > 0).sum()),
        "n_legacy_format_files": int(c["legacy_format"].sum()) + sum(
            parse_report(a.raw_dir / f).legacy for f in c["monitor_file"] if f),
    }, c


def _structure(a: DatasetArtifacts) -> tuple[dict, pd.DataFrame]:
    modes = pd.read_parquet(a.path("ingest/modes.parquet"))
    shapes = pd.read_parquet(a.path("ingest/mode_shapes.parquet"), columns=["node"])
    nodes = np.unique(shapes["node"].to_numpy())
    with xr.open_dataset(a.path("fit/modal_basis.nc")) as b:
        names = [str(v) for v in b["mode"].values]
        freq = b["frequency_hz"].values.astype(float)
        rank = int(b.attrs.get("B_rank", -1))
        unctrl = str(b.attrs.get("uncontrollable_channels", ""))
    out = {"n_surface_nodes": int(nodes.size), "node_id_min": int(nodes.min()),
           "node_id_max": int(nodes.max()),
           "node_ids_contiguous": bool(nodes.max() - nodes.min() + 1 == nodes.size),
           "n_modes_exported": len(modes), "basis_coordinates": ",".join(names),
           "B_rank": rank, "uncontrollable_channels": unctrl}
    for n, f in zip(names, freq):
        out[f"f_{n}_Hz"] = float(f)
    return out, pd.DataFrame({"coordinate": names, "frequency_hz": freq})


def _fit(a: DatasetArtifacts) -> tuple[dict, pd.DataFrame]:
    steady = pd.read_parquet(a.path("fit/steady_coefficients.parquet"))
    quality = pd.read_parquet(a.path("fit/aero_fit_quality.parquet"))
    with xr.open_dataset(a.path("fit/aero_table.nc")) as t:
        method = str(t.attrs.get("method", ""))
        n_missing = int(t.attrs.get("n_missing", -1))
        tab_err = float(t.attrs.get("fast_path_tabulation_error", np.nan))
    est = steady["estimator"].value_counts().to_dict()
    q = quality[quality["method"] == method]
    per_coef = q.groupby("coefficient")["rms_rel"].max().reindex(list(COEFS))
    out = {"aero_method": method, "table_points_missing": n_missing,
           "steady_last_period": int(est.get("last_period", 0)),
           "steady_damped_fit": int(est.get("damped_fit", 0)),
           "steady_not_converged": int((~steady["converged"].astype(bool)).sum()),
           "cv_rms_rel_max_pct": float(100 * per_coef.max()) if per_coef.notna().any()
           else np.nan,
           "fast_path_tabulation_error_pct": 100 * tab_err}
    return out, pd.DataFrame({"coefficient": list(COEFS),
                              "cv_rms_rel_pct": 100 * per_coef.to_numpy(float)})


def _vehicle(a: DatasetArtifacts) -> dict:
    """The vehicle's row entries, from ``ingest/vehicle.json``; the FSI coupling time step
    (not a vehicle quantity, and in no ingest artifact) from the manifest."""
    v = load_vehicle(a.path("ingest/vehicle.json"))
    props = v.propeller_positions()
    atm = v.atmosphere
    return {"length_m": float(v.length_m), "max_diameter_m": float(v.max_diameter_m),
            "volume_m3": float(v.volume_m3), "mass_kg": float(v.mass_kg),
            "cg_z_m": float(v.cg_m[2]), "Iyy_kg_m2": float(v.inertia_kg_m2[1][1]),
            "n_propellers": len(props),
            "propeller_x_span_m": float(np.ptp(props[:, 0])),
            "f_max_N": float(v.thrust_limits.f_max_N),
            "buoyancy_over_weight": float(atm.density_kg_m3 * v.volume_m3 / v.mass_kg),
            "altitude_m": np.nan if atm.altitude_m is None else float(atm.altitude_m),
            "density_kg_m3": float(atm.density_kg_m3),
            "time_step_s": float(load_manifest(a.raw_dir).data["aero"].get("time_step_s",
                                                                          np.nan))}


def _metrics(a: DatasetArtifacts) -> tuple[pd.DataFrame, dict]:
    m = pd.read_parquet(a.path("metrics/metrics.parquet")).set_index("case")
    claims = pd.read_parquet(a.path("metrics/claims.parquet"))
    return m, {"n_claims": len(claims), "n_claims_hold": int(claims["holds"].astype(bool).sum())}


def compare_datasets(datasets: list[DatasetArtifacts]) -> tuple[pd.DataFrame, dict]:
    """The comparison table (one row per dataset) and the series the figure draws."""
    if not datasets:
        raise InputError("no datasets to compare", "config.yaml", column="datasets")
    rows, series, metrics = [], {}, {}
    for a in datasets:
        row = {"dataset": a.name}
        veh = _vehicle(a)
        cond, cdf = _conditions(a)
        struct, freq = _structure(a)
        fit, cv = _fit(a)
        m, claims = _metrics(a)
        row.update(veh)
        row.update(cond)
        # the dynamic pressure the FSI conditions reach (the loads the structure carries)
        row["q_max_Pa"] = 0.5 * veh["density_kg_m3"] * cond["V_max_m_s"] ** 2
        row.update(struct)
        row.update(fit)
        row.update(claims)
        rows.append(row)
        metrics[a.name] = m
        series[a.name] = {"conditions": cdf, "frequencies": freq, "cv": cv}
    common = sorted(set.intersection(*(set(m.index) for m in metrics.values())))
    for row in rows:
        m = metrics[row["dataset"]]
        row["common_cases"] = ",".join(common)
        for case in common:
            row[f"{case}_status"] = str(m.loc[case, "status"])
            for col, short in CASE_METRICS.items():
                row[f"{case}_{short}"] = float(m.loc[case, col]) if col in m else np.nan
    table = pd.DataFrame(rows)
    series["_common"] = common
    series["_metrics"] = metrics
    return table, series


def figure(table: pd.DataFrame, series: dict, target: Path) -> Path:
    """Conditions, basis frequencies, fit error and common-case metrics per dataset."""
    names = list(table["dataset"])
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(2, 2, figsize=(13, 9))
    ax = axes[0, 0]
    for k, n in enumerate(names):
        c = series[n]["conditions"]
        ax.scatter(c["alpha_deg"], c["beta_deg"], s=12 + 3 * c["V"], alpha=0.6,
                   color=colors[k % len(colors)],
                   label=f"{n} ({len(c)} runs, marker size ~ V)")
    ax.set_xlabel("angle of attack alpha [deg]")
    ax.set_ylabel("sideslip beta [deg]")
    ax.set_title("FSI conditions")
    ax.legend(fontsize=8)
    w = 0.8 / max(len(names), 1)
    ax = axes[0, 1]
    coords = sorted({c for n in names for c in series[n]["frequencies"]["coordinate"]})
    for k, n in enumerate(names):
        f = series[n]["frequencies"].set_index("coordinate")["frequency_hz"].reindex(coords)
        ax.bar(np.arange(len(coords)) + k * w, f.to_numpy(float), w, label=n,
               color=colors[k % len(colors)])
    ax.set_xticks(np.arange(len(coords)) + w * (len(names) - 1) / 2, coords)
    ax.set_ylabel("natural frequency [Hz]")
    ax.set_title("reduced modal basis")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    for k, n in enumerate(names):
        cv = series[n]["cv"]
        method = table.loc[table["dataset"] == n, "aero_method"].iloc[0]
        ax.bar(np.arange(len(COEFS)) + k * w, cv["cv_rms_rel_pct"], w,
               label=f"{n} ({method})", color=colors[k % len(colors)])
    ax.set_xticks(np.arange(len(COEFS)) + w * (len(names) - 1) / 2, COEFS)
    ax.set_ylabel("leave-one-out RMS error [% of coefficient range]")
    ax.set_title("aerodynamic table: error of the interpolant used")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    common = series["_common"]
    for k, n in enumerate(names):
        m = series["_metrics"][n]
        vals = [float(m.loc[c, "rms_position_error_m"]) for c in common]
        ax.bar(np.arange(len(common)) + k * w, vals, w, label=n, color=colors[k % len(colors)])
    ax.set_xticks(np.arange(len(common)) + w * (len(names) - 1) / 2, common)
    ax.set_yscale("log")
    ax.set_ylabel("RMS position error [m] (log)")
    ax.set_title("cases the datasets have in common")
    ax.legend(fontsize=8)
    fig.suptitle("datasets side by side: " + ", ".join(names))
    fig.tight_layout()
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return target


def run_compare(datasets: list[DatasetArtifacts], out_dir: str | Path) -> list[Path]:
    """Write ``datasets.parquet`` and ``datasets.png`` into ``out_dir``."""
    out_dir = Path(out_dir)
    table, series = compare_datasets(datasets)
    from .provenance import input_record

    files, dsh = {}, {}
    for a in datasets:
        for rel in ("metrics/metrics.parquet", "metrics/claims.parquet",
                    "fit/aero_table.nc", "fit/modal_basis.nc", "ingest/conditions.parquet",
                    "ingest/vehicle.json"):
            files[f"{a.name}/{rel}"] = a.processed_dir / rel
        dsh[a.name] = read_parquet_meta(a.path("ingest/conditions.parquet")).get(
            "dataset_sha256", "")
    meta = provenance("compare", **input_record(files, out_dir), options={},
                      dataset=",".join(a.name for a in datasets),
                      dataset_sha256=tree_sha256(dsh), datasets_sha256=dsh)
    return [write_parquet(table, out_dir / "datasets.parquet", meta),
            figure(table, series, out_dir / "datasets.png")]


def main(argv: list[str] | None = None) -> int:
    """``python -m pipeline.compare``: the cross-dataset comparison from the command line."""
    p = argparse.ArgumentParser(prog="python -m pipeline.compare", description=__doc__.split(
        "\n")[0])
    p.add_argument("--log", type=Path, help="also write the log to this file")
    p.add_argument("--dataset", nargs=3, action="append", required=True,
                   metavar=("NAME", "RAW_DIR", "PROCESSED_DIR"),
                   help="one dataset: its name, raw folder and processed folder")
    p.add_argument("--out-dir", type=Path, required=True)
    a = p.parse_args(argv)
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if a.log is not None:
        a.log.parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(a.log, mode="w"))
    logging.basicConfig(level=logging.INFO, handlers=handlers, force=True,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        paths = run_compare([DatasetArtifacts(n, Path(r), Path(d)) for n, r, d in a.dataset],
                            a.out_dir)
    except PipelineError as exc:
        log.error("%s", exc)
        return 2
    for q in paths:
        log.info("wrote %s", q)
    log.info("%s", json.dumps({"datasets": [d[0] for d in a.dataset]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
