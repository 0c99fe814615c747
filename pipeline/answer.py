"""The report's first page: does a controller beat TTC on each vehicle, and by how much.

``answer.rst`` (data/processed/answer.rst) is included by the report's landing page
(workflow/report/workflow.rst): per dataset, every closed-loop case against TTC on the
tracking error over the last 100 s, the mount displacement, the saturation and the
region of attraction, the claims' verdict counts, and each sweep's summary per base
case. Everything is read from the metrics stage's tables (metrics.parquet, claims.parquet,
sweeps/<name>/metrics.parquet); nothing is recomputed here.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from .io import atomic_path

log = logging.getLogger(__name__)

REFERENCE_CASE = "ttc"
"""The case every other is compared with (the paper's baseline, traditional thrust control)."""
PAPER_CASE = "sec"
"""The paper's servo-elastic controller, as published."""
ERROR = "rms_position_error_last100s_m"
DISP = "rms_disp_mean_m"
FLOOR = 1e-12
"""Below this a reference value is no denominator (the ratio is left out, '-')."""


def _num(v: float, unit: str = "") -> str:
    if v is None or not np.isfinite(v):
        return "-"
    s = f"{v:.3g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"
    return f"{s} {unit}".strip()


def _times(v: float, ref: float) -> str:
    if not (np.isfinite(v) and np.isfinite(ref)) or abs(ref) < FLOOR:
        return "-"
    r = v / ref
    return f"{r:.3g} x" if r >= 1e-3 else f"{r:.1e} x"


def _words(v: float, ref: float) -> str:
    """'{r} times TTC's' in words a reader takes in at once."""
    if not (np.isfinite(v) and np.isfinite(ref)) or abs(ref) < FLOOR:
        return "not comparable"
    r = v / ref
    if r <= 0:
        return "zero"
    k = 1 / r if r < 1 else r
    k = f"{k:,.0f}" if k >= 1000 else f"{k:.3g}"
    return f"{k} times smaller than TTC's" if r < 1 else f"{k} times TTC's"


def _roa(row: pd.Series) -> str:
    n = int(row.get("roa_starts", 0) or 0)
    if n <= 0:
        return "-"
    return f"{int(row.get('roa_tracked', 0))} / {n}"


def _list_table(header: list[str], rows: list[list[str]], title: str) -> str:
    out = [f".. list-table:: {title}", "   :header-rows: 1", ""]
    for r in [header, *rows]:
        out.append("   * - " + (r[0] or " "))
        out += [f"     - {c or ' '}" for c in r[1:]]
    return "\n".join(out) + "\n"


def _heading(text: str, ch: str) -> str:
    return f"{text}\n{ch * len(text)}\n"


def verdict_counts(claims: pd.DataFrame | None) -> dict[str, int]:
    """How many of the paper's claims hold, fail and cannot be tested on a dataset."""
    if claims is None or "verdict" not in claims:
        return {}
    return {str(k): int(v) for k, v in claims["verdict"].value_counts().items()}


def sweep_lines(name: str, sweep: pd.DataFrame) -> str:
    """One line per base case of a sweep: the mean and worst RMS position error over its
    points, and how many points ended early."""
    if sweep is None or not len(sweep) or "base" not in sweep:
        return ""
    lines = []
    for base, g in sweep.groupby("base", sort=False):
        e = g["rms_position_error_m"].astype(float)
        bad = int((g["status"] != "ok").sum()) if "status" in g else 0
        lines.append(f"- ``{base}``: mean {_num(e.mean(), 'm')}, worst {_num(e.max(), 'm')} "
                     f"RMS position error over {len(g)} points"
                     + (f" ({bad} ended early)" if bad else ""))
    return f"Sweep ``{name}`` ({len(sweep)} cases; its summary figure is under *Sweeps*):\n\n" \
        + "\n".join(lines) + "\n"


def dataset_answer(name: str, metrics: pd.DataFrame, claims: pd.DataFrame | None = None,
                   sweeps: dict[str, pd.DataFrame] | None = None) -> str:
    """The landing page's section of one dataset (reStructuredText).

    ``metrics``: its metrics.parquet (one row per case); ``claims``: its claims.parquet;
    ``sweeps``: sweep name -> its sweeps/<name>/metrics.parquet.
    """
    m = metrics.set_index("case")
    closed = m[m["controller"] != "open_loop"] if "controller" in m else m
    parts = [_heading(f"Does a controller beat TTC on {name}?", "-"), ""]
    if REFERENCE_CASE not in m.index:
        parts.append(f"This dataset runs no ``{REFERENCE_CASE}`` case: nothing to compare "
                     "with (add it to its cases).\n")
        return "\n".join(parts)
    ref = m.loc[REFERENCE_CASE]
    e_ref, d_ref = float(ref[ERROR]), float(ref[DISP])
    ok = closed[(closed["status"] == "ok") & (closed.index != REFERENCE_CASE)]
    say = [f"TTC (``{REFERENCE_CASE}``): {_num(e_ref, 'm')} RMS position error over the last "
           f"100 s, {_num(float(ref['saturation_fraction']) * 100, '%')} of the samples with a "
           "propeller at its thrust limit."]
    if PAPER_CASE in m.index:
        p = m.loc[PAPER_CASE]
        say.append(f"The paper's SEC (``{PAPER_CASE}``): {_num(float(p[ERROR]), 'm')}, "
                   f"{_words(float(p[ERROR]), e_ref)}; its mount displacement "
                   f"{_words(float(p[DISP]), d_ref)}" + (
                       "" if p["status"] == "ok" else f"; it stopped: {p['status']}") + ".")
    if len(ok):
        best = ok[ERROR].astype(float).idxmin()
        b = ok.loc[best]
        roa = _roa(b)
        say.append(f"Best tracking here: ``{best}``, {_num(float(b[ERROR]), 'm')} "
                   f"({_words(float(b[ERROR]), e_ref)}), mount displacement "
                   f"{_words(float(b[DISP]), d_ref)}, "
                   f"{_num(float(b['saturation_fraction']) * 100, '%')} saturated"
                   + (f"; from perturbed starts of the region-of-attraction box it tracks "
                      f"{roa}" if roa != "-" else "") + ".")
    robust = closed[closed.get("roa_tracked_fraction", pd.Series(dtype=float)) >= 0.95] \
        if "roa_tracked_fraction" in closed else closed.iloc[:0]
    if "roa_tracked_fraction" in closed and closed["roa_starts"].astype(float).gt(0).any():
        if len(robust):
            say.append("Tracked from at least 95 % of the perturbed starts: "
                       + ", ".join(f"``{c}``" for c in robust.index) + ".")
        else:
            f = closed["roa_tracked_fraction"].astype(float)
            say.append(f"No controller tracks from 95 % of the perturbed starts (best: "
                       f"``{f.idxmax()}``, {f.max() * 100:.0f} %): each number above is "
                       "from the case's one configured start.")
    parts.append(" ".join(say) + "\n")
    counts = verdict_counts(claims)
    if counts:
        parts.append(f"The paper's claims tested on {name}: {counts.get('holds', 0)} hold, "
                     f"{counts.get('fails', 0)} fail, {counts.get('not testable', 0)} not "
                     "testable (*Tables*, claims.html: each with its evidence).\n")
    rows = []
    order = closed.assign(_e=closed[ERROR].astype(float)).sort_values("_e", na_position="last")
    for c, r in order.iterrows():
        rows.append([
            f"``{c}``", str(r["controller"]), str(r.get("initial", "")),
            "ok" if r["status"] == "ok" else f"stopped: {r['status']}",
            _num(float(r[ERROR])), _times(float(r[ERROR]), e_ref),
            _num(float(r[DISP])), _times(float(r[DISP]), d_ref),
            _num(float(r["saturation_fraction"]) * 100), _roa(r)])
    parts.append(_list_table(
        ["case", "controller", "start", "status", "RMS error, last 100 s (m)", "vs TTC",
         "RMS mount displacement (m)", "vs TTC", "saturated (% of samples)",
         "perturbed starts tracked"], rows,
        f"{name}: every closed-loop case against TTC (best tracking first)"))
    for s, df in (sweeps or {}).items():
        text = sweep_lines(s, df)
        if text:
            parts.append(text)
    return "\n".join(parts)


def answer_rst(datasets: list[tuple[str, Path]]) -> str:
    """The whole first page: (dataset name, its data/processed/<dataset>/ folder) each."""
    parts = [_heading("The answer, per dataset", "="), "",
             "Each closed-loop case of each dataset against TTC, from its own single run "
             "(300 s); *vs TTC* is the case's value over TTC's (below 1: better). The "
             "region of attraction counts the seeded perturbed starts after which the case "
             "tracks (docs/roa.md).\n"]
    for name, root in datasets:
        root = Path(root)
        metrics = pd.read_parquet(root / "metrics" / "metrics.parquet")
        claims_p = root / "metrics" / "claims.parquet"
        claims = pd.read_parquet(claims_p) if claims_p.is_file() else None
        sweeps = {p.parent.name: pd.read_parquet(p)
                  for p in sorted((root / "sweeps").glob("*/metrics.parquet"))}
        parts.append(dataset_answer(name, metrics, claims, sweeps))
    return "\n".join(parts)


def write_answer(datasets: list[tuple[str, Path]], out: str | Path) -> Path:
    """Write :func:`answer_rst` to ``out`` atomically."""
    text = answer_rst(datasets)
    with atomic_path(out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    log.info("the report's first page: %s (%d datasets)", out, len(datasets))
    return Path(out)


__all__ = ["answer_rst", "dataset_answer", "sweep_lines", "verdict_counts", "write_answer"]
