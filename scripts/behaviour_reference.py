"""The behaviour reference of the default physics and each metric's measured sensitivity.

Writes ``tests/data/behaviour_default.parquet`` (tests/test_behaviour_kept.py): for every
case each shipped dataset runs (config.yaml's ``run_cases``), 300 s through the batch,

- ``value``: the metric on this machine, this commit (a regression reference: what a
  restructuring of the code must keep, not an oracle of the physics);
- ``sens_start``: the largest change of the metric when the start is moved at the
  rounding level (1e-9 m and 1e-9 rad, in two random directions);
- ``sens_cpu``: its change under the second rounding configuration (tests/other_cpu.py:
  other BLAS kernels, numpy without its wider SIMD paths, numba for a generic x86-64),
  run in a subprocess that ingests and fits the datasets again under it (the fitted
  tables differ too: the aerodynamic table by up to 1.5e-9 in cy);
- ``sensitivity``: the larger of the two.

The test's tolerance is a multiple of ``sensitivity`` (docs/testing.md). A case whose RMS
position error has a relative sensitivity above 1e-4 is chaotic (its single trajectory is
not reproducible: the ensembles judge it) and is marked so; so is, per metric, one whose
own relative sensitivity is above it.

    .venv/bin/python scripts/behaviour_reference.py            # about 2 minutes
    .venv/bin/python scripts/behaviour_reference.py --physics legacy --compare other.parquet
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

import other_cpu  # noqa: E402  (tests/other_cpu.py)

DATASETS = ("reference", "skyship_b")
DELTA = 1e-9
"""Start perturbation (m, rad): the rounding level of a position of order 1 m and 10 km."""
CHAOTIC = 1e-4
"""Relative sensitivity of the RMS position error above which a case's single trajectory
is not a reproducible quantity (with the test's factor of 100, a tolerance of 1 %)."""
LEGACY = {"thrust_model": "paper", "mount_shapes": "axis", "open_loop_thrust": "drag",
          "mass_model": "table1", "added_mass": "manifest", "heaviness_N": 0.0}
"""The physics of the core before issue 15 (its lqr options below)."""


def load(dataset: str, processed: Path):
    """(vehicle, table, basis) of a dataset, ingested and fitted into ``processed`` when
    its artifacts are not there."""
    import xarray as xr

    from pipeline.config import dataset_config, load_config
    from pipeline.fit.stage import run_aero, run_modal
    from pipeline.ingest.stage import run as run_ingest
    from pipeline.options import aero_options, modal_basis_options, steady_options
    from pipeline.vehicle import load_vehicle

    root = processed / dataset
    raw = REPO / "data" / "raw" / dataset
    if not (root / "fit" / "modal_basis.nc").is_file():
        fit = dataset_config(load_config(REPO / "config.yaml"), dataset).get("fit", {})
        run_ingest(raw, root / "ingest")
        run_aero(root / "ingest", root / "fit", steady_options(fit.get("steady")),
                 aero_options(fit.get("aero")), dataset_dir=raw)
        run_modal(root / "ingest", root / "fit", modal_basis_options(fit.get("modal_basis")))
    return (load_vehicle(root / "ingest"), xr.load_dataset(root / "fit" / "aero_table.nc"),
            xr.load_dataset(root / "fit" / "modal_basis.nc"))


def case_dicts(dataset: str, physics: str) -> dict[str, dict]:
    """The configured cases a dataset runs, with the physics asked for."""
    from pipeline.config import dataset_config, load_config

    cfg = dataset_config(load_config(REPO / "config.yaml"), dataset)
    names = cfg.get("run_cases") or list(cfg["cases"])
    out = {}
    for n in names:
        d = dict(cfg["cases"][n])
        if physics == "legacy":
            d = {**LEGACY, **d}
            if d.get("controller") == "lqr":
                d["lqr"] = {**d.get("lqr", {}), "integral_time_s": 0.0, "trim": "drag"}
        out[n] = d
    return out


def metrics(dataset: str, physics: str, processed: Path, offset=(0.0, 0.0, 0.0),
            rotation=(0.0, 0.0, 0.0)) -> pd.DataFrame:
    """Every configured case's batch metrics (one row per case, indexed by case)."""
    from pipeline.options import CaseOptions
    from pipeline.sim.batch import run_batch

    cases = case_dicts(dataset, physics)
    opts = []
    for d in cases.values():
        o = CaseOptions.from_dict(d)
        opts.append(o.__class__.from_dict({
            **d, "initial_offset_m": [a + b for a, b in zip(o.initial_offset_m, offset)],
            "initial_rotation_rad": [a + b for a, b in zip(o.initial_rotation_rad, rotation)]}))
    return run_batch(*load(dataset, processed), opts, list(cases), threads=2).set_index("case")


def numeric_columns(df: pd.DataFrame) -> list[str]:
    return [c for c in df.columns if df[c].dtype.kind == "f" and c != "setup_s"]


def _child(args) -> None:
    """Metrics of both datasets as JSON on stdout (the second configuration's run)."""
    out = {}
    for ds in DATASETS:
        m = metrics(ds, args.physics, Path(args.processed))
        out[ds] = m[numeric_columns(m)].to_dict(orient="index")
    print("JSON:" + json.dumps(out))


def sensitivity_table(physics: str, processed: Path) -> pd.DataFrame:
    """value, sens_start, sens_cpu, sensitivity, chaotic per (dataset, case, metric)."""
    rng = np.random.default_rng(20261224)
    env = other_cpu.environment()
    with tempfile.TemporaryDirectory() as own:  # ingested and fitted under it too
        r = subprocess.run([sys.executable, __file__, "--child", "--physics", physics,
                            "--processed", own], capture_output=True, text=True,
                           env=env, check=False, timeout=3600)
    if r.returncode != 0:
        raise SystemExit(f"second configuration failed:\n{r.stderr[-3000:]}")
    other = json.loads(r.stdout.split("JSON:", 1)[1])
    rows = []
    for ds in DATASETS:
        base = metrics(ds, physics, processed)
        cols = numeric_columns(base)
        pert = []
        for _ in range(2):
            u = rng.standard_normal(6)
            u /= np.linalg.norm(u)
            pert.append(metrics(ds, physics, processed, DELTA * u[:3], DELTA * u[3:]))
        for case in base.index:
            v = base.loc[case, cols].astype(float)
            ds_start = np.max([np.abs(p.loc[case, cols].astype(float) - v) for p in pert], 0)
            o = pd.Series(other[ds][case])[cols].astype(float)
            ds_cpu = np.abs(o - v).to_numpy()
            sens = np.maximum(ds_start, ds_cpu)
            key = cols.index("rms_position_error_m")
            chaotic = bool(sens[key] > CHAOTIC * abs(v.iloc[key]))
            for c, a, s1, s2, s in zip(cols, v, ds_start, ds_cpu, sens):
                rows.append({"dataset": ds, "case": case, "metric": c, "value": float(a),
                             "sens_start": float(s1), "sens_cpu": float(s2),
                             "sensitivity": float(s), "chaotic": chaotic,
                             "status": str(base.loc[case, "status"])})
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--physics", choices=("default", "legacy"), default="default")
    ap.add_argument("--processed", type=Path, default=None,
                    help="folder of <dataset>/{ingest,fit} (default: a temporary one)")
    ap.add_argument("--out", type=Path, default=REPO / "tests" / "data" /
                    "behaviour_default.parquet")
    ap.add_argument("--compare", type=Path, default=None,
                    help="a parquet of metrics computed elsewhere (dataset, case, metrics): "
                         "print how far it is from this machine, in sensitivities")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args)
        return
    with tempfile.TemporaryDirectory() as tmp:
        processed = args.processed or Path(tmp)
        table = sensitivity_table(args.physics, processed)
    if args.compare is not None:
        table.to_parquet(args.out.with_suffix(".compared.parquet"))
        other = pd.read_parquet(args.compare)
        worst = []
        for _, r in table.iterrows():
            m = other[(other.dataset == r.dataset) & (other.case == r.case)]
            if m.empty or r.metric not in m or r.chaotic:
                continue
            d = abs(float(m[r.metric].iloc[0]) - r.value)
            worst.append((d / max(r.sensitivity, 1e-300), d, r.sensitivity, r.dataset, r.case,
                          r.metric))
        worst.sort(reverse=True)
        for w in worst[:15]:
            print("other/this: {:.3g} sensitivities (diff {:.3g}, sensitivity {:.3g}) "
                  "{} {} {}".format(*w))
        return
    from pipeline import SOURCE_HASH

    table.attrs = {}
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pa.Table.from_pandas(table, preserve_index=False)
    meta = {"source_hash": SOURCE_HASH, "physics": args.physics, "delta": str(DELTA),
            "second_configuration": other_cpu.describe(other_cpu.environment()),
            "written_by": "scripts/behaviour_reference.py"}
    t = t.replace_schema_metadata({**(t.schema.metadata or {}),
                                   **{k.encode(): v.encode() for k, v in meta.items()}})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(t, args.out)
    print(f"wrote {args.out}: {len(table)} rows, "
          f"{table.groupby(['dataset', 'case']).chaotic.first().sum()} chaotic cases")


if __name__ == "__main__":
    main()
