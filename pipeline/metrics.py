"""Metrics of the simulated cases and the paper's claims tested on them (MODEL.md §5).

``metrics/metrics.parquet``: one row per case. ``metrics/claims.parquet`` and
``metrics/claims.md``: each claim of the paper as a row with the paper's value,
this pipeline's value on the dataset, whether it holds, and why not. The claims
are hypotheses tested on a stand-in dataset, not targets: nothing is tuned to
make one hold.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .io import atomic_path, provenance, write_parquet
from .sim.run_metrics import TRANSIENT_S

log = logging.getLogger(__name__)
STEADY_S = 50.0


LOOP_METRICS = ("rms_position_error_m", "rms_position_error_last100s_m",
                "final_position_error_m", "max_position_error_m", "rms_yaw_error_rad",
                "final_yaw_error_rad", "final_pitch_rad", "max_abs_pitch_rad",
                "altitude_change_m", "max_altitude_change_m", "saturation_fraction",
                "saturation_fraction_per_propeller", "thrust_effort_N", "rms_disp_mean_m",
                "final_disp_mean_m", "max_disp_m")
"""The run-wide metrics the compiled loop accumulates (pipeline.sim.run_metrics): the
single case reads them from its Dataset's ``loop_metrics``, the batch computes the same."""
WRENCH_METRICS = ("applied_rms_force_N", "applied_rms_moment_N_m", "applied_rms_modal",
                  "fault_rms_force_N", "fault_rms_moment_N_m", "fault_rms_modal",
                  "observer_rms_error_force_N", "observer_rms_error_moment_N_m",
                  "observer_rms_error_modal")
"""The loop's wrench metrics after its transient (pipeline.sim.run_metrics.TRANSIENT_S)."""


def case_metrics(ds: xr.Dataset) -> dict:
    """Scalar metrics of one simulated case: the loop's (``loop_metrics``, defined once in
    pipeline.sim.run_metrics), and what needs the histories (steady means over the last
    50 s, the thrust impulse, the observer's error against the theoretical fault, the
    correlations of yaw and pitch with the modes)."""
    t = ds["time"].values
    e = (ds["X_ref"] - ds["X"]).values
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    late = t >= t[-1] - STEADY_S
    theta = ds["X"].sel(channel="theta").values
    d = np.linalg.norm(ds["mount_displacement"].values, axis=2)  # (time, prop)
    f = ds["f"].values
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    loop = ({str(k): float(v) for k, v in zip(ds["metric"].values, ds["loop_metrics"].values)}
            if "loop_metrics" in ds else {})
    row = {
        "case": ds.attrs["case"], "controller": ds.attrs["controller"],
        "status": ds.attrs["status"], "completed": bool(ds.attrs["completed"]),
        "simulated_s": float(t[-1]),
        "stopped_at_s": float(ds.attrs.get("stopped_at_s", np.nan)),
        "stop_reason": str(ds.attrs.get("stop_reason", "ok")),
        "feedforward": ds.attrs["feedforward"],
        "allocation": ds.attrs["allocation"], "initial": ds.attrs["initial"],
        **{k: loop.get(k, np.nan) for k in LOOP_METRICS},
        "steady_pitch_rad": float(theta[late].mean()),
        "pitch_std_last50s_rad": float(theta[late].std()),
        "thrust_impulse_N_s": float(f.sum(axis=1).sum() * dt),
        "rhs_evaluations": int(ds.attrs["rhs_evaluations"]),
        "wall_time_s": float(ds.attrs["wall_time_s"]),
        "integrator": ds.attrs["integrator"],
    }
    for i, p in enumerate(map(str, ds["propeller"].values)):
        row[f"rms_disp_{p}_m"] = loop.get(f"rms_disp_{p}_m", np.nan)
        row[f"max_disp_{p}_m"] = loop.get(f"max_disp_{p}_m", np.nan)
        row[f"steady_disp_{p}_m"] = float(d[late, i].mean())
    for m in map(str, ds["mode"].values):
        qm = ds["q"].sel(mode=m).values
        row[f"rms_{m}"] = loop.get(f"rms_{m}", np.nan)
        row[f"max_abs_{m}"] = loop.get(f"max_abs_{m}", np.nan)
        row[f"steady_{m}"] = float(qm[late].mean())
    # the thrust's wrenches after the transient (the loop's: applied, the theoretical
    # fault, the observer's error against it); the observer's error is NaN without one
    for k in WRENCH_METRICS:
        row[k] = loop.get(k, np.nan)
    if not ds.attrs.get("observer"):
        for k in WRENCH_METRICS:
            if k.startswith("observer_"):
                row[k] = float("nan")
    scale = row["applied_rms_force_N"] + row["applied_rms_moment_N_m"] / 10.0
    row["observer_rms_error_rel"] = float(
        (row["observer_rms_error_force_N"] + row["observer_rms_error_moment_N_m"] / 10.0)
        / max(scale, 1e-9))
    psi_e = e[:, 5]
    for m in map(str, ds["mode"].values):
        qm = ds["q"].sel(mode=m).values
        for name, sig in (("yaw", psi_e), ("pitch", theta)):
            c = np.corrcoef(sig, qm)[0, 1] if qm.std() > 0 and sig.std() > 0 else np.nan
            row[f"corr_{name}_{m}"] = float(c)
    return row


def _claim(claim, paper, value, holds, note, cases):
    return {"claim": claim, "paper": paper, "pipeline": value, "holds": bool(holds),
            "note": note, "cases": cases}


def claims_table(m: pd.DataFrame, basis: xr.Dataset) -> pd.DataFrame:
    """The paper's claims (MODEL.md §5) as rows: paper value, pipeline value, holds, note."""
    g = m.set_index("case")
    rows = []

    def get(case, col):
        return g.loc[case, col] if case in g.index else np.nan

    def done(*cases):
        bad = [c for c in cases if c in g.index and not g.loc[c, "completed"]]
        return "" if not bad else " Diverged before 300 s: " + ", ".join(
            f"{c} ({g.loc[c, 'status']} at {g.loc[c, 'simulated_s']:.0f} s)" for c in bad) + "."

    r = get("sec", "rms_disp_mean_m") / get("ttc", "rms_disp_mean_m")
    rows.append(_claim("SEC reduces the mount displacement to about 10 % of TTC's "
                       "(RMS over mounts and time)", "0.10", f"{r:.3f}", r <= 0.2,
                       ("holds within a factor 2 of the paper's 0.10" if r <= 0.2 else
                        "SEC does not suppress the mount displacement that much here")
                       + done("sec", "ttc"), "sec, ttc"))
    a, b = get("ttc", "rms_position_error_m"), get("sec", "rms_position_error_m")
    imp = (a - b) / a
    rows.append(_claim("SEC improves the RMS position error over TTC by 19 % (300 s)",
                       "+19 %", f"{100 * imp:+.1f} % (TTC {a:.3g} m, SEC {b:.3g} m)", imp > 0,
                       ("SEC tracks better" if imp > 0 else "SEC tracks worse than TTC")
                       + done("sec", "ttc"), "sec, ttc"))
    p = get("sec", "final_pitch_rad")
    rows.append(_claim("SEC pitch settles about -0.58 rad", "-0.58 rad", f"{p:.3f} rad",
                       abs(p + 0.58) < 0.2,
                       "within 0.2 rad" if abs(p + 0.58) < 0.2 else
                       "pitch is uncontrolled in SEC (K_P = 0 on theta); where it ends depends "
                       "on the dataset and the saturation history" + done("sec"), "sec"))
    h = get("sec", "altitude_change_m")
    rows.append(_claim("SEC altitude change about 3.3 m", "3.3 m", f"{h:.3g} m",
                       0.5 * 3.3 <= abs(h) <= 2 * 3.3,
                       "within a factor 2" if 0.5 * 3.3 <= abs(h) <= 2 * 3.3 else
                       "altitude change far from the paper's" + done("sec"), "sec"))
    pt, ps = get("ttc", "final_pitch_rad"), get("sec", "final_pitch_rad")
    rows.append(_claim("TTC and SEC end with pitch of opposite sign", "opposite",
                       f"TTC {pt:+.3f}, SEC {ps:+.3f} rad", np.sign(pt) != np.sign(ps),
                       "" + done("ttc", "sec"), "ttc, sec"))
    st, ss = get("ttc", "saturation_fraction"), get("sec", "saturation_fraction")
    rows.append(_claim("Thrust saturates in both TTC and SEC", "both saturate",
                       f"TTC {100 * st:.0f} %, SEC {100 * ss:.0f} % of samples", st > 0 and ss > 0,
                       "fraction of samples with at least one propeller at its limit",
                       "ttc, sec"))
    unc = str(basis.attrs.get("uncontrollable_channels", ""))
    names = [s.strip() for s in unc.split(",") if s.strip()]
    want = {"Fy", "q1y", "q2y"}
    rows.append(_claim("Channels 2, 7, 8 (y, q1y, q2y) have no control authority (zero rows "
                       "of B)", "y, q1y, q2y", ", ".join(names) or "none", set(names) == want,
                       f"detected from B0 (rank {basis.attrs.get('B_rank')}); with the paper's "
                       "axis-sampled shapes", "fit"))
    oe = get("sec", "observer_rms_error_rel")
    rows.append(_claim("The observer estimate converges to the theoretical fault after the "
                       "transient", "converges",
                       f"RMS error {get('sec', 'observer_rms_error_force_N'):.3g} N, "
                       f"{get('sec', 'observer_rms_error_moment_N_m'):.3g} N m after "
                       f"{TRANSIENT_S:.0f} s ({100 * oe:.1f} % of the applied thrust); fault "
                       f"RMS {get('sec', 'fault_rms_force_N'):.3g} N, "
                       f"{get('sec', 'fault_rms_moment_N_m'):.3g} N m", oe < 0.05,
                       "holds if the error is below 5 % of the applied thrust (moments over a "
                       "10 m arm). Lambda = I gives 1 rad/s bandwidth: it follows quasi-static "
                       "faults, not those at the modal frequencies. With the paper's thrust "
                       "model and SEC's deformed allocation the theoretical fault is zero by "
                       "construction: D then shows the loop's own sampling error"
                       + done("sec"), "sec"))
    for case in ("open_loop_low", "open_loop_high"):
        if case not in g.index:
            continue
        y = abs(get(case, "final_yaw_error_rad"))
        rows.append(_claim(f"Open loop ({case}): yaw diverges slowly", "diverges slowly",
                           f"final yaw error {np.degrees(y):.1f} deg", y > np.radians(5),
                           "constant trim thrust, no feedback" + done(case), case))
        sd = get(case, "pitch_std_last50s_rad")
        rows.append(_claim(f"Open loop ({case}): pitch settles at a new equilibrium",
                           "settles", f"{get(case, 'steady_pitch_rad'):+.4f} rad "
                           f"(std {sd:.2g} rad over the last 50 s)", sd < 0.01,
                           "" + done(case), case))
        cy = np.nanmax([abs(get(case, c)) for c in g.columns if c.startswith("corr_yaw_q")
                        and c.endswith("y")] or [np.nan])
        cz = np.nanmax([abs(get(case, c)) for c in g.columns if c.startswith("corr_pitch_q")
                        and c.endswith("z")] or [np.nan])
        rows.append(_claim(f"Open loop ({case}): yaw correlates with q_y, pitch with q_z",
                           "correlated", f"|corr| yaw-q_y {cy:.2f}, pitch-q_z {cz:.2f}",
                           cy > 0.5 and cz > 0.5, "Pearson correlation over the run", case))
        qz = get(case, "steady_q1z")
        rows.append(_claim(f"Open loop ({case}): steady q_z offset from gravity vs buoyancy "
                           "distribution", "non-zero", f"q1z {qz:+.4g} m kg1/2", abs(qz) > 1e-6,
                           "the gondola and tail are concentrated masses", case))
    if "sec_pitch" in g.index:
        e1, e0 = get("sec_pitch", "rms_position_error_m"), get("sec", "rms_position_error_m")
        rows.append(_claim("SEC with pitch control: tracking still fine", "fine",
                           f"RMS position error {e1:.3g} m (SEC {e0:.3g} m)", e1 <= 1.5 * e0,
                           "compared with SEC" + done("sec_pitch"), "sec_pitch, sec"))
        alt = get("sec_pitch", "max_altitude_change_m")
        rows.append(_claim("SEC with pitch control: altitude error about 1 m", "about 1 m",
                           f"max |altitude change| {alt:.3g} m", 0.5 <= alt <= 2.0,
                           "" + done("sec_pitch"), "sec_pitch"))
    a = get("ttc", "rms_position_error_m")
    rows.append(_claim("TTC tracks the trajectory", "tracks", f"RMS position error {a:.3g} m",
                       a < 5.0 and bool(get("ttc", "completed")),
                       "holds if the RMS position error stays below 5 m over 300 s"
                       + done("ttc"), "ttc"))
    return pd.DataFrame(rows)


VARIANTS = ("sec_prioritized", "sec_constrained", "sec_lqr")


def comparison_table(m: pd.DataFrame) -> pd.DataFrame:
    """The paper's SEC preset beside the best working variant (issue 5 targets).

    The best variant is the on-track case among sec_prioritized*, sec_constrained*,
    sec_lqr* that completed with the smallest RMS position error; its from-rest
    counterpart is the same name with ``_rest``.
    """
    g = m.set_index("case")
    cand = [c for c in g.index if c.startswith(VARIANTS) and not c.endswith("_rest")
            and g.loc[c, "completed"]]
    if not cand or "ttc" not in g.index:
        return pd.DataFrame(columns=["metric", "paper", "sec_paper_preset", "best_variant",
                                     "best_value", "target", "meets_target", "note"])
    best = min(cand, key=lambda c: g.loc[c, "rms_position_error_m"])
    rest = best + "_rest" if best + "_rest" in g.index else None
    props = [c[len("rms_disp_"):-2] for c in g.columns if c.startswith("rms_disp_T")]
    rows = []

    def add(metric, paper, preset, value, target, ok, note=""):
        rows.append({"metric": metric, "paper": paper, "sec_paper_preset": preset,
                     "best_variant": best, "best_value": value, "target": target,
                     "meets_target": bool(ok), "note": note})

    sec = g.loc["sec"] if "sec" in g.index else None
    v = g.loc[best, "rms_position_error_m"]
    add("RMS position error, on-track start, 300 s (m)", "19 % better than TTC",
        float(sec["rms_position_error_m"]) if sec is not None else np.nan, float(v), "< 1 m",
        v < 1.0)
    if rest is not None:
        r = g.loc[rest]
        add("RMS position error over the last 100 s, from rest (m)", "not reported",
            float(g.loc["sec_rest", "rms_position_error_last100s_m"])
            if "sec_rest" in g.index else np.nan, float(r["rms_position_error_last100s_m"]),
            "< 1 m", bool(r["completed"]) and r["rms_position_error_last100s_m"] < 1.0,
            f"{rest}: {r['status']} at {r['simulated_s']:.0f} s")
    ratios = [g.loc[best, f"rms_disp_{p}_m"] / g.loc["ttc", f"rms_disp_{p}_m"] for p in props]
    pr = [g.loc["sec", f"rms_disp_{p}_m"] / g.loc["ttc", f"rms_disp_{p}_m"] for p in props] \
        if sec is not None else [np.nan]
    add("RMS mount displacement / TTC's, worst mount", "about 0.10", float(np.max(pr)),
        float(np.max(ratios)), "< 1 at every mount", np.max(ratios) < 1.0,
        "per mount: " + ", ".join(f"{p} {r:.2f}" for p, r in zip(props, ratios)))
    for metric, col, paper in (("final pitch (rad)", "final_pitch_rad", "-0.58"),
                               ("altitude change (m)", "altitude_change_m", "3.3"),
                               ("saturation fraction", "saturation_fraction", "saturates"),
                               ("observer RMS error / applied thrust", "observer_rms_error_rel",
                                "converges")):
        add(metric, paper, float(sec[col]) if sec is not None else np.nan,
            float(g.loc[best, col]), "report", True)
    diverged = [c for c in (best, rest) if c is not None and not g.loc[c, "completed"]]
    add("runs of the best variant that diverged", "-", np.nan, float(len(diverged)), "0",
        not diverged, ", ".join(diverged))
    return pd.DataFrame(rows)


def claims_markdown(claims: pd.DataFrame, dataset: str,
                    comparison: pd.DataFrame | None = None) -> str:
    lines = [f"# Paper claims on dataset `{dataset}`", "",
             "Each claim of Chen, Huang & Lin (2026) as MODEL.md section 5 states it, tested "
             "on this dataset. The dataset stands in for the paper's private FSI data, so a "
             "claim that fails here says something about the method on this vehicle, not "
             "about the paper's numbers.", "",
             f"{int(claims['holds'].sum())} of {len(claims)} claims hold.", "",
             "| claim | paper | this pipeline | holds | note |", "|---|---|---|---|---|"]
    for r in claims.itertuples():
        lines.append(f"| {r.claim} | {r.paper} | {r.pipeline} | {'yes' if r.holds else 'no'} "
                     f"| {r.note} |")
    if comparison is not None and len(comparison):
        lines += ["", "## The paper's preset and the best working variant", "",
                  f"Best variant: `{comparison['best_variant'].iloc[0]}` (MODEL.md section 7: "
                  "saturation-aware allocation, restoring terms kept, designed gains; from rest "
                  "with the guidance layer; see docs/simulation.md).", "",
                  "| metric | paper | SEC (paper preset) | best variant | target | meets | note |",
                  "|---|---|---|---|---|---|---|"]
        for r in comparison.itertuples():
            lines.append(f"| {r.metric} | {r.paper} | {r.sec_paper_preset:.4g} | "
                         f"{r.best_value:.4g} | {r.target} | {'yes' if r.meets_target else 'no'}"
                         f" | {r.note} |")
    return "\n".join(lines) + "\n"


def run_metrics(dataset_dir, fit_dir, sims, out_dir) -> list[Path]:
    out_dir = Path(out_dir)
    rows, up = [], {}
    for p in sims:
        with xr.open_dataset(p) as ds:
            rows.append(case_metrics(ds.load()))
            up = up or json.loads(ds.attrs.get("pipeline_provenance", "{}"))
    m = pd.DataFrame(rows).sort_values("case").reset_index(drop=True)
    with xr.open_dataset(Path(fit_dir) / "modal_basis.nc") as b:
        basis = b.load()
    m["B_rank"] = int(basis.attrs.get("B_rank", -1))
    m["uncontrollable_channels"] = str(basis.attrs.get("uncontrollable_channels", ""))
    m["B_singular_values"] = json.dumps(
        [float(v) for v in basis["B_singular_values"].values]) \
        if "B_singular_values" in basis else ""
    claims = claims_table(m, basis)
    comp = comparison_table(m)
    from .provenance import input_record

    files = {Path(p).name: Path(p) for p in sims}
    files["modal_basis.nc"] = Path(fit_dir) / "modal_basis.nc"
    meta = provenance("metrics", **input_record(files, out_dir), options={},
                      dataset=up.get("dataset", Path(dataset_dir).name),
                      dataset_sha256=up.get("dataset_sha256"))
    paths = [write_parquet(m, out_dir / "metrics.parquet", meta),
             write_parquet(claims, out_dir / "claims.parquet", meta),
             write_parquet(comp, out_dir / "comparison.parquet", meta)]
    with atomic_path(out_dir / "claims.md") as tmp:
        tmp.write_text(claims_markdown(claims, Path(dataset_dir).name, comp))
    paths.append(out_dir / "claims.md")
    log.info("%d cases; %d/%d claims hold", len(m), int(claims["holds"].sum()), len(claims))
    log.info("claims:\n%s", json.dumps(claims[["claim", "pipeline", "holds"]].to_dict("records"),
                                        indent=1))
    return paths
