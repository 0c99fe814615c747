"""Tables for the Snakemake report (``snakemake --report``): self-contained HTML pages.

The report embeds every figure with its caption (``workflow/report/``) and
these pages: the per-case metrics, the paper's claims tested on the dataset,
the paper's preset beside the best working variant, and the dataset's
provenance (manifest, raw files and their SHA-256, the code that ran).
"""

from __future__ import annotations

import html
import json
import logging
from pathlib import Path

import pandas as pd

from . import SOURCE_HASH, __version__
from .io import atomic_path, read_parquet_meta
from .manifest import load_manifest
from .vehicle import load_vehicle, statics

log = logging.getLogger(__name__)

TABLES = ("metrics.html", "claims.html", "comparison.html", "controllers.html",
          "provenance.html")

CONTROLLER_CASES = ("ttc", "sec_lqr", "sec_robust", "sec_mpc", "ttc_rest", "sec_robust_rest",
                    "sec_mpc_rest")
"""The controllers page (issue 25 §4): TTC, the designed LQR, the robust law (the
recommended controller: docs/simulation.md) and the MPC, on track and from rest, those
of them the dataset runs."""
CONTROLLER_COLUMNS = [
    "case", "controller", "initial", "status", "rms_position_error_m",
    "rms_position_error_last100s_m", "rms_disp_mean_m", "max_disp_m", "saturation_fraction",
    "thrust_effort_N", "roa_starts", "roa_tracked_fraction", "loop_ms_per_simulated_s",
]

_STYLE = """<style>
body{font-family:sans-serif;font-size:13px;margin:1em}
table{border-collapse:collapse;max-width:100%}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right;vertical-align:top;
overflow-wrap:anywhere;max-width:28em}
th{background:#eee}td:first-child,th:first-child{text-align:left}
</style>"""

METRIC_COLUMNS = [
    "case", "controller", "allocation", "feedforward", "initial", "status",
    "rms_position_error_m", "rms_position_error_last100s_m", "final_position_error_m",
    "saturation_fraction", "rms_disp_mean_m", "final_pitch_rad", "outside_table_fraction",
    "outside_table_flagged", "roa_starts", "roa_tracked_fraction", "wall_time_s",
]

CLAIM_COLUMNS = [
    "claim", "paper", "tolerance", "precondition", "pipeline", "verdict", "judged_by",
    "ensemble_testable", "ensemble_fraction", "ensemble_spread", "note",
]
"""The claims page's columns (claims.parquet holds more: pipeline.claims.COLUMNS)."""


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
            f"</title>{_STYLE}</head><body><h2>{html.escape(title)}</h2>{body}</body></html>")


def _write(target: Path, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _table(df: pd.DataFrame) -> str:
    return df.to_html(index=False, float_format=lambda v: f"{v:.4g}", border=0,
                      na_rep="-", escape=True)


def controllers_table(metrics: pd.DataFrame) -> pd.DataFrame:
    """The rows of CONTROLLER_CASES the metrics hold, in that order, with the loop's cost
    (wall time per simulated second, ms: the compiled loop alone, the case's setup and
    the MPC's QP designs not counted)."""
    m = metrics.set_index("case")
    rows = m.loc[[c for c in CONTROLLER_CASES if c in m.index]].reset_index()
    if {"wall_time_s", "simulated_s"} <= set(rows.columns):
        span = rows["simulated_s"].where(rows["simulated_s"] > 0)
        rows["loop_ms_per_simulated_s"] = 1e3 * rows["wall_time_s"] / span
    return rows[[c for c in CONTROLLER_COLUMNS if c in rows.columns]]


def controllers_body(metrics: pd.DataFrame) -> str:
    """The controllers page's HTML body."""
    intro = ("<p>TTC (the paper's baseline), the designed LQR on the full model (sec_lqr), "
             "the robust servo-elastic law (sec_robust: the recommended controller, "
             "docs/simulation.md) and the constrained MPC (sec_mpc) on the same actuators "
             "(20 deg/s vectoring, 0.25 s thrust lag for sec_robust and sec_mpc; none for "
             "ttc and sec_lqr), from the on-track start and from rest (the _rest cases). "
             "Tracking: RMS position error (m), over the whole run and its last 100 s; "
             "mount displacement: the mean over the mounts of its RMS, and its largest (m); "
             "saturation: fraction of samples with a propeller at its limit; thrust effort "
             "(N); region of attraction: seeded starts over the box of docs/roa.md and the "
             "fraction tracked; cost: the compiled loop's wall time per simulated second "
             "(ms; the MPC's QP solved in it).</p>")
    df = controllers_table(metrics)
    if df.empty:
        return intro + "<p>This dataset runs none of these cases.</p>"
    return intro + _table(df)


def write_tables(dataset_dir: str | Path, ingest_dir: str | Path, metrics_dir: str | Path,
                 out_dir: str | Path) -> dict[str, Path]:
    """Write the report's HTML tables for one dataset into ``out_dir``."""
    dataset_dir, metrics_dir, out_dir = Path(dataset_dir), Path(metrics_dir), Path(out_dir)
    out: dict[str, Path] = {}
    name = dataset_dir.name

    metrics = pd.read_parquet(metrics_dir / "metrics.parquet")
    cols = [c for c in METRIC_COLUMNS if c in metrics.columns]
    disp = [c for c in metrics.columns if c.startswith("rms_disp_") and c != "rms_disp_mean_m"]
    body = ("<p>One row per simulated case (300 s at 100 Hz unless configured). Position "
            "errors against the track (m); saturation: fraction of samples with any "
            "propeller at its limit; displacements at the mounts (m); pitch (rad); region "
            "of attraction: the seeded perturbed starts run (roa_starts) and the fraction "
            "of them that tracked (RMS position error over the last 100 s below the "
            "threshold, docs/roa.md; empty when not evaluated); wall time of the "
            "integration loop (s).</p>" + _table(metrics[cols + disp]))
    out["metrics"] = out_dir / "metrics.html"
    _write(out["metrics"], _page(f"Metrics per case: {name}", body))

    for key, title, intro in (
            ("claims", f"The paper's claims on {name}",
             "Each claim of the paper with its value there, its tolerance band and "
             "precondition, this dataset's value and the verdict (holds, fails, or not "
             "testable when the precondition fails); a claim about a chaotic case is judged "
             "over an ensemble of perturbed starts (the fraction for which it holds, the "
             "10-90 % spread of the quantity). docs/simulation.md, section Claims."),
            ("comparison", f"The paper's SEC preset beside the best working variant: {name}",
             "TTC, the paper's SEC preset and the best of the remedies beyond the paper "
             "(saturation-aware allocation, restoring terms kept, designed gains, guidance "
             "from rest; MODEL.md section 7) against the targets: below 1 m of tracking "
             "error, below TTC's mount displacement at every mount, no divergence.")):
        df = pd.read_parquet(metrics_dir / f"{key}.parquet")
        if key == "claims":
            if "verdict" in df:
                n = df["verdict"].value_counts()
                intro = (f"<b>{int(n.get('holds', 0))} hold, {int(n.get('fails', 0))} fail, "
                         f"{int(n.get('not testable', 0))} not testable</b>, of {len(df)} "
                         "claims. " + intro)
            df = df[[c for c in CLAIM_COLUMNS if c in df.columns] or list(df.columns)]
        out[key] = out_dir / f"{key}.html"
        _write(out[key], _page(title, f"<p>{intro}</p>" + _table(df)))

    out["controllers"] = out_dir / "controllers.html"
    _write(out["controllers"], _page(f"The controllers side by side: {name}",
                                     controllers_body(metrics)))

    manifest = load_manifest(dataset_dir)  # shown below (to MANIFEST_CHARS): the raw index
    vehicle = load_vehicle(ingest_dir)
    meta, inputs = _ingest_inputs(Path(ingest_dir))
    files = pd.DataFrame([(f, h, ", ".join(arts)) for f, (h, arts) in sorted(inputs.items())],
                         columns=["raw file", "sha256", "read into"])
    facts = pd.DataFrame([
        ("dataset", name),
        ("dataset content hash (sha256)", meta.get("dataset_sha256", "")),
        ("description", vehicle.description),
        ("manifest", str(dataset_dir / "manifest.yaml")),
        ("package version", __version__),
        ("code (source hash)", SOURCE_HASH),
        ("raw files", str(len(files))),
        *[(f"{k.replace('_N', '')} (N)" if k.endswith("_N") else k,
           f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in statics(vehicle).items()],
    ], columns=["item", "value"])
    body = (_table(facts) + "<h3>Manifest</h3><pre>"
            + html.escape(bounded_json(manifest.data, MANIFEST_CHARS))
            + "</pre><h3>Raw files</h3>" + _table(files))
    out["provenance"] = out_dir / "provenance.html"
    _write(out["provenance"], _page(f"Provenance: {name}", body))
    for k, p in out.items():
        log.info("wrote %s (%s)", p, k)
    return out


MANIFEST_CHARS = 20000
"""The provenance page shows the manifest up to this many characters."""


def bounded_json(obj, limit: int) -> str:
    """``json.dumps(obj, indent=1)`` cut to ``limit`` characters, built only as far as the
    cut: the encoder's pieces are joined until the limit is passed, so a large manifest
    (up to pipeline.safety's limits) costs ``limit`` characters, not its whole text. A
    value that cannot be serialised (a recursive structure) gives a note instead."""
    out: list[str] = []
    n = 0
    try:
        for piece in json.JSONEncoder(indent=1, default=str).iterencode(obj):
            out.append(piece)
            n += len(piece)
            if n > limit:
                return ("".join(out)[:limit]
                        + f"\n... (cut at {limit} characters; the whole is in manifest.yaml)")
    except (ValueError, RecursionError) as exc:  # a cycle, or nested too deep
        return "".join(out)[:limit] + f"\n... (not shown in full: {type(exc).__name__})"
    return "".join(out)


INGEST_ARTIFACTS = ("conditions.parquet", "modes.parquet", "vehicle.json")
"""The ingest artifacts whose provenance lists raw files (aerodynamic, structural, vehicle)."""


def _ingest_inputs(ingest_dir: Path) -> tuple[dict, dict[str, tuple[str, list[str]]]]:
    """The aerodynamic ingest's provenance record, and every raw file any ingest artifact
    read: {file: (sha256, [artifacts])}."""
    first: dict = {}
    inputs: dict[str, tuple[str, list[str]]] = {}
    for art in INGEST_ARTIFACTS:
        path = ingest_dir / art
        if not path.exists():
            continue
        meta = (read_parquet_meta(path) if art.endswith(".parquet")
                else json.loads(path.read_text()).get("pipeline_provenance", {}))
        first = first or meta
        for f, h in (meta.get("inputs") or {}).items():
            inputs.setdefault(f, (h, []))[1].append(art)
    return first, inputs

