"""Metrics of the simulated cases and the paper's claims tested on them (MODEL.md §5).

``metrics/metrics.parquet``: one row per case (with the chaos probe of the claim
cases, pipeline.ensembles). ``metrics/claims.parquet`` and ``metrics/claims.md``:
each claim of the paper judged against its tolerance and precondition, over an
ensemble of perturbed starts for chaotic cases (pipeline.claims).
``metrics/comparison.parquet``: the paper's SEC preset beside the best working
variant. The claims are hypotheses tested on a stand-in dataset, not targets:
nothing is tuned to make one hold.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .claims import (
    DISP_FLOOR_M,
    DISP_FLOOR_REL,
    FAILS,
    HOLDS,
    NOT_TESTABLE,
    VERDICTS,
    claims_markdown_table,
    claims_table,
    definitions_markdown,
    markdown_cell,
    ratio,
    split_ensembles,
)
from .io import atomic_path, provenance, write_parquet
from .options import ClaimsOptions
from .sim.summary import LOOP_METRICS, STEADY_S, WRENCH_METRICS, case_metrics  # noqa: F401

# case_metrics is a run's own summary, computed where the run is written (pipeline.sim.summary)
log = logging.getLogger(__name__)


VARIANTS = ("sec_prioritized", "sec_constrained", "sec_lqr")


def mount_ratios(g: pd.DataFrame, case: str, ref: str, props: list[str]) -> dict:
    """RMS mount displacement of ``case`` over ``ref``'s, per mount and over the mounts.

    A mount whose reference RMS displacement is below max(DISP_FLOOR_M, DISP_FLOOR_REL x
    the largest mount's) is left out of the per-mount ratios (it sits on the clamped span
    at the car: there is nothing to reduce, and a ratio to zero is undefined). ``rms``: the
    ratio of the RMS over all the mounts (always defined unless the reference's is below
    DISP_FLOOR_M), ``worst``: the largest per-mount ratio over the mounts kept (NaN when
    none is), ``excluded``: the mounts left out.
    """
    den = {p: float(g.loc[ref, f"rms_disp_{p}_m"]) for p in props}
    num = {p: float(g.loc[case, f"rms_disp_{p}_m"]) for p in props}
    floor = max(DISP_FLOOR_M, DISP_FLOOR_REL * max([abs(v) for v in den.values()], default=0))
    per = {p: ratio(num[p], den[p], floor) for p in props}
    kept = {p: r for p, r in per.items() if np.isfinite(r)}
    return {"per_mount": kept, "excluded": [p for p in props if p not in kept],
            "worst": max(kept.values()) if kept else float("nan"),
            "rms": ratio(float(g.loc[case, "rms_disp_mean_m"]),
                         float(g.loc[ref, "rms_disp_mean_m"]), DISP_FLOOR_M),
            "floor_m": floor}


def comparison_table(m: pd.DataFrame) -> pd.DataFrame:
    """The paper's SEC preset beside the best working variant and TTC, against targets.

    The best variant is the on-track case among sec_prioritized*, sec_constrained*,
    sec_lqr* that completed with the smallest RMS position error; its from-rest
    counterpart is the same name with ``_rest``. Ratios to TTC follow
    :func:`mount_ratios` (the definition is in each row's note).
    """
    g = m.set_index("case")
    cand = [c for c in g.index if c.startswith(VARIANTS) and not c.endswith("_rest")
            and g.loc[c, "completed"]]
    if not cand or "ttc" not in g.index:
        return pd.DataFrame(columns=["metric", "paper", "ttc", "sec_paper_preset",
                                     "best_variant", "best_value", "target", "meets_target",
                                     "note"])
    best = min(cand, key=lambda c: g.loc[c, "rms_position_error_m"])
    rest = best + "_rest" if best + "_rest" in g.index else None
    props = [c[len("rms_disp_"):-2] for c in g.columns if c.startswith("rms_disp_T")]
    rows = []

    def add(metric, paper, preset, value, target, ok, note="", ttc=np.nan):
        rows.append({"metric": metric, "paper": paper, "ttc": ttc, "sec_paper_preset": preset,
                     "best_variant": best, "best_value": value, "target": target,
                     "meets_target": bool(ok), "note": note})

    t = g.loc["ttc"]

    sec = g.loc["sec"] if "sec" in g.index else None
    v = g.loc[best, "rms_position_error_m"]
    add("RMS position error, on-track start, 300 s (m)", "19 % better than TTC",
        float(sec["rms_position_error_m"]) if sec is not None else np.nan, float(v), "< 1 m",
        v < 1.0, ttc=float(t["rms_position_error_m"]))
    if rest is not None:
        r = g.loc[rest]
        add("RMS position error over the last 100 s, from rest (m)", "not reported",
            float(g.loc["sec_rest", "rms_position_error_last100s_m"])
            if "sec_rest" in g.index else np.nan, float(r["rms_position_error_last100s_m"]),
            "< 1 m", bool(r["completed"]) and r["rms_position_error_last100s_m"] < 1.0,
            f"{rest}: {r['status']} at {r['simulated_s']:.0f} s",
            ttc=float(g.loc["ttc_rest", "rms_position_error_last100s_m"])
            if "ttc_rest" in g.index else np.nan)
    b = mount_ratios(g, best, "ttc", props)
    s = mount_ratios(g, "sec", "ttc", props) if sec is not None else None
    how = (f"RMS over time of |d_i| over TTC's, per mount; mounts where TTC's is below "
           f"{b['floor_m']:.3g} m (max of {DISP_FLOOR_M:g} m and {100 * DISP_FLOOR_REL:g} % of "
           "the largest) are left out: on the clamped span, nothing to reduce")
    excl = f"; left out: {', '.join(b['excluded'])}" if b["excluded"] else ""
    add("RMS mount displacement / TTC's, worst mount", "about 0.10",
        s["worst"] if s is not None else np.nan, b["worst"], "< 1 at every mount kept",
        np.isfinite(b["worst"]) and b["worst"] < 1.0,
        how + excl + "; per mount: " + ", ".join(f"{p} {r:.2f}"
                                                 for p, r in b["per_mount"].items()), ttc=1.0)
    add("RMS mount displacement / TTC's, RMS over the mounts", "about 0.10",
        s["rms"] if s is not None else np.nan, b["rms"], "< 1",
        np.isfinite(b["rms"]) and b["rms"] < 1.0,
        f"sqrt(mean over mounts and time of |d_i|^2), over TTC's; undefined when TTC's is "
        f"below {DISP_FLOOR_M:g} m", ttc=1.0)
    for metric, col, paper in (("final pitch (rad)", "final_pitch_rad", "-0.58"),
                               ("altitude change (m)", "altitude_change_m", "3.3"),
                               ("saturation fraction", "saturation_fraction", "saturates"),
                               ("observer RMS error / applied thrust", "observer_rms_error_rel",
                                "converges")):
        add(metric, paper, float(sec[col]) if sec is not None else np.nan,
            float(g.loc[best, col]), "report", True, ttc=float(t[col]))
    diverged = [c for c in (best, rest) if c is not None and not g.loc[c, "completed"]]
    add("runs of the best variant that diverged", "-", np.nan, float(len(diverged)), "0",
        not diverged, ", ".join(diverged))
    return pd.DataFrame(rows)


def claims_markdown(claims: pd.DataFrame, dataset: str,
                    comparison: pd.DataFrame | None = None,
                    chaos: pd.DataFrame | None = None) -> str:
    """claims.md: the claims table (pipeline.claims), the chaos probe of the claim cases
    (one row per case of ensembles.parquet) and the comparison."""
    v = claims["verdict"] if "verdict" in claims else claims["holds"].map(
        {True: HOLDS, False: FAILS})
    n = {k: int((v == k).sum()) for k in VERDICTS}
    lines = [f"# Paper claims on dataset `{dataset}`", "",
             "Each claim of Chen, Huang & Lin (2026) as MODEL.md section 5 states it, tested "
             "on this dataset. The dataset stands in for the paper's private FSI data, so a "
             "claim that fails here says something about the method on this vehicle, not "
             "about the paper's numbers.", "",
             "A claim is judged against its tolerance band once its precondition holds; "
             "otherwise it is *not testable*. A claim about a chaotic case (the chaos probe: "
             "the start moved by 1 um) is judged over an ensemble of perturbed starts: the "
             "fraction of the starts for which it holds, and the 10-90 % spread of the "
             "claimed quantity. docs/simulation.md, section Claims, says how.", "",
             f"{n[HOLDS]} hold, {n[FAILS]} fail, {n[NOT_TESTABLE]} not testable, of "
             f"{len(claims)} claims.", ""]
    if "tolerance" in claims:
        lines += claims_markdown_table(claims)
        lines += ["", "Quantities (a ratio whose denominator is below its stated floor is "
                  "undefined, and its claim not testable):", "", *definitions_markdown(claims)]
    else:  # a table from before issue 17
        lines += ["| claim | paper | this pipeline | holds | note |", "|---|---|---|---|---|"]
        lines += [f"| {r.claim} | {r.paper} | {r.pipeline} | {'yes' if r.holds else 'no'} | "
                  f"{r.note} |" for r in claims.itertuples()]
    if chaos is not None and len(chaos):
        lines += ["", "## Chaos probe of the claim cases", "",
                  "The start moved by 1 um and 1 urad (and a thousandth of that): the largest "
                  "relative change of a metric. Chaotic: above the threshold and not a linear "
                  "response (docs/simulation.md, section Claims).", "",
                  "| case | relative change | at a thousandth | metric | linear | chaotic | "
                  "ensemble |", "|---|---|---|---|---|---|---|"]
        for r in chaos.to_dict("records"):
            lines.append(f"| {r['case']} | {r['chaos_rel']:.3g} | {r['chaos_rel_small']:.3g} | "
                         f"{r['chaos_metric']} | {'yes' if r['linear'] else 'no'} | "
                         f"{'yes' if r['chaotic'] else 'no'} | {int(r['members'])} starts |")
    if comparison is not None and len(comparison):
        lines += ["", "## The paper's preset and the best working variant", "",
                  f"Best variant: `{comparison['best_variant'].iloc[0]}` (MODEL.md section 7: "
                  "saturation-aware allocation, restoring terms kept, designed gains; from rest "
                  "with the guidance layer; see docs/simulation.md).", "",
                  "| metric | paper | SEC (paper preset) | best variant | target | meets | note |",
                  "|---|---|---|---|---|---|---|"]
        for r in comparison.itertuples():
            cell = markdown_cell
            lines.append(f"| {cell(r.metric)} | {cell(r.paper)} | {r.sec_paper_preset:.4g} | "
                         f"{r.best_value:.4g} | {cell(r.target)} | "
                         f"{'yes' if r.meets_target else 'no'} | {cell(r.note)} |")
    return "\n".join(lines) + "\n"


def chaos_summary(ens: pd.DataFrame | None) -> pd.DataFrame | None:
    """One row per probed case of ensembles.parquet: its chaos measure and ensemble size."""
    if ens is None or not len(ens):
        return None
    first = ens.drop_duplicates("case")[["case", "chaos_rel", "chaos_rel_small",
                                         "chaos_metric", "linear", "chaotic"]]
    n = ens[ens["kind"] == "member"].groupby("case").size()
    return first.assign(members=[int(n.get(c, 0)) for c in first["case"]])


CHAOS_COLUMNS = ("chaos_rel", "chaos_rel_small", "chaos_metric", "linear", "chaotic")
"""The chaos probe's columns in metrics.parquet (NaN / empty for cases not probed)."""


ROA_COLUMNS = ("roa_starts", "roa_tracked", "roa_tracked_fraction")
"""The region of attraction's columns in metrics.parquet (pipeline.roa.tracked_fractions):
starts, starts tracked, their fraction; 0, 0 and NaN for a case not evaluated."""


STRUCTURAL_CUT = 0.5
"""The structural band of the mount displacement starts at this fraction of the basis's
lowest elastic natural frequency: above the rigid-body pendulum and roll motions (a few
hundredths to a tenth of a Hz on an airship), below every elastic mode."""
STAGE_COLUMNS = ("initial_pitch_rad", "structural_osc_last50s_m", "structural_osc_prev50s_m",
                 "structural_osc_freq_Hz", "mount_shapes", "model_mount_shapes")
"""The columns the metrics stage adds from the histories (:func:`stage_metrics`): not
stored with the run (pipeline.sim.summary) and not computed by the batch, so the
ensembles' members do not have them."""


def structural_band(t: np.ndarray, d: np.ndarray, f_low_hz: float) -> np.ndarray | None:
    """The mount displacement ``d`` (time, ...; m) in the structural band: a 4th-order
    Butterworth high-pass at STRUCTURAL_CUT x ``f_low_hz`` run forward and backward (no phase
    shift, 8th order: a rigid-body sway a decade below the cut is attenuated 1e-8). None
    when the record is too short to filter or no frequency is given."""
    from scipy.signal import butter, sosfiltfilt

    if t.size < 64 or not np.isfinite(f_low_hz) or f_low_hz <= 0:
        return None
    fs = 1.0 / float(np.median(np.diff(t)))
    cut = STRUCTURAL_CUT * f_low_hz
    if cut >= 0.5 * fs:
        return None
    sos = butter(4, cut, btype="highpass", fs=fs, output="sos")
    try:
        return sosfiltfilt(sos, np.asarray(d, float), axis=0)
    except ValueError:  # shorter than the filter's padding
        return None


def structural_oscillation(t: np.ndarray, band: np.ndarray | None,
                           window: np.ndarray) -> tuple[float, float]:
    """(RMS, peak frequency) over the samples ``window`` of the structural band of the mount
    displacement (:func:`structural_band`, time x mount x 3): the RMS is the largest over
    the mounts of sqrt(mean |d_band|^2), the frequency that of the spectral peak of that
    mount. NaN when there is no band or the window holds fewer than 64 samples."""
    if band is None or int(np.sum(window)) < 64:
        return np.nan, np.nan
    x = band[window]
    rms = np.sqrt(np.mean(np.sum(x**2, axis=2), axis=0))
    worst = int(np.argmax(rms))
    power = np.sum(np.abs(np.fft.rfft(x[:, worst, :], axis=0)) ** 2, axis=1)
    f = np.fft.rfftfreq(x.shape[0], float(np.median(np.diff(t[window]))))
    return float(rms[worst]), float(f[int(np.argmax(power))]) if power.max() > 0 else np.nan


def stage_metrics(ds: xr.Dataset, basis: xr.Dataset | None) -> dict:
    """What the claims read from a run's histories beside its stored metrics
    (:data:`STAGE_COLUMNS`): the pitch at the start; the structural oscillation of the
    mounts (:func:`structural_oscillation`) over the last 50 s and the 50 s before, and its
    frequency (in the band above half the basis's lowest elastic frequency, filtered over the
    whole run); the plant's and the controller's mount shapes (pipeline.options.MountShapes)."""
    t = ds["time"].values
    f_low = (float(np.min(basis["frequency_hz"].values))
             if basis is not None and "frequency_hz" in basis else np.nan)
    last = t >= t[-1] - STEADY_S
    prev = (t >= t[-1] - 2 * STEADY_S) & ~last
    band = structural_band(t, ds["mount_displacement"].values, f_low)
    a, fa = structural_oscillation(t, band, last)
    b, _ = structural_oscillation(t, band, prev)
    return {"initial_pitch_rad": float(ds["X"].sel(channel="theta").values[0]),
            "structural_osc_last50s_m": a, "structural_osc_prev50s_m": b,
            "structural_osc_freq_Hz": fa,
            "mount_shapes": str(ds.attrs.get("mount_shapes", "")),
            "model_mount_shapes": str(ds.attrs.get("model_mount_shapes", ""))}


def run_metrics(dataset_dir, fit_dir, sims, out_dir, ensembles=None,
                options: dict | None = None, roa=None) -> list[Path]:
    """The metrics stage: metrics.parquet, claims.parquet, claims.md, comparison.parquet.

    ``ensembles``: ensembles.parquet (pipeline.ensembles), optional: without it no case
    counts as probed for chaos and every claim is judged on its single run (the table says
    so). ``options``: config.yaml ``claims`` (pipeline.options.ClaimsOptions). ``roa``:
    roa.parquet (pipeline.roa), optional: each case's tracked fraction (:data:`ROA_COLUMNS`).
    """
    out_dir = Path(out_dir)
    opts = ClaimsOptions.from_dict(options)
    with xr.open_dataset(Path(fit_dir) / "modal_basis.nc") as b:
        basis = b.load()
    rows, up = [], {}
    for p in sims:
        with xr.open_dataset(p) as ds:
            ds = ds.load()
            rows.append({**case_metrics(ds), **stage_metrics(ds, basis)})
            up = up or json.loads(ds.attrs.get("pipeline_provenance", "{}"))
    m = pd.DataFrame(rows).sort_values("case").reset_index(drop=True)
    m["B_rank"] = int(basis.attrs.get("B_rank", -1))
    m["uncontrollable_channels"] = str(basis.attrs.get("uncontrollable_channels", ""))
    m["B_singular_values"] = json.dumps(
        [float(v) for v in basis["B_singular_values"].values]) \
        if "B_singular_values" in basis else ""
    ens = pd.read_parquet(ensembles) if ensembles is not None else None
    chaos, _ = split_ensembles(ens)
    first = ens.drop_duplicates("case").set_index("case") if ens is not None and len(ens) \
        else None
    for k in CHAOS_COLUMNS:
        m[k] = [first.loc[c, k] if first is not None and c in first.index
                else (np.nan if k.startswith("chaos_rel") else "") for c in m["case"]]
    for k in ("linear", "chaotic"):
        m[k] = m[k].map(lambda v: "" if v == "" else ("yes" if v else "no"))
    from .roa import tracked_fractions

    frac = tracked_fractions(pd.read_parquet(roa) if roa is not None else None)
    m["roa_starts"] = [int(frac.loc[c, "roa_starts"]) if c in frac.index else 0
                       for c in m["case"]]
    m["roa_tracked"] = [int(frac.loc[c, "roa_tracked"]) if c in frac.index else 0
                        for c in m["case"]]
    m["roa_tracked_fraction"] = [float(frac.loc[c, "roa_tracked_fraction"])
                                 if c in frac.index else np.nan for c in m["case"]]
    claims = claims_table(m, basis, ens, opts)
    comp = comparison_table(m)
    from .provenance import input_record

    files = {Path(p).name: Path(p) for p in sims}
    files["modal_basis.nc"] = Path(fit_dir) / "modal_basis.nc"
    if ensembles is not None:
        files["ensembles.parquet"] = Path(ensembles)
    if roa is not None:
        files["roa.parquet"] = Path(roa)
    meta = provenance("metrics", **input_record(files, out_dir),
                      options={"claims": asdict(opts)},
                      dataset=up.get("dataset", Path(dataset_dir).name),
                      dataset_sha256=up.get("dataset_sha256"))
    paths = [write_parquet(m, out_dir / "metrics.parquet", meta),
             write_parquet(claims, out_dir / "claims.parquet", meta),
             write_parquet(comp, out_dir / "comparison.parquet", meta)]
    with atomic_path(out_dir / "claims.md") as tmp:
        tmp.write_text(claims_markdown(claims, Path(dataset_dir).name, comp,
                                       chaos_summary(ens)))
    paths.append(out_dir / "claims.md")
    v = claims["verdict"]
    log.info("%d cases (chaotic: %s); claims: %d hold, %d fail, %d not testable", len(m),
             ", ".join(c for c, x in chaos.items() if x["chaotic"]) or "none",
             int((v == HOLDS).sum()), int((v == FAILS).sum()), int((v == NOT_TESTABLE).sum()))
    log.info("claims:\n%s", json.dumps(
        claims[["claim", "pipeline", "verdict", "judged_by"]].to_dict("records"), indent=1))
    return paths
