"""The report's HTML tables: the provenance page takes the vehicle's description from
``ingest/vehicle.json`` (the manifest itself is still shown whole, as the dataset's index)."""

from __future__ import annotations

import json
import shutil

import pandas as pd

from pipeline.report import TABLES, write_tables

from conftest import REPO

REF = REPO / "data" / "raw" / "reference"


def test_tables_take_the_description_from_the_vehicle(reference_processed, tmp_path):
    ingest = shutil.copytree(reference_processed / "ingest", tmp_path / "ingest")
    doc = json.loads((ingest / "vehicle.json").read_text())
    doc["vehicle"]["description"] = "described by <vehicle.json>"
    (ingest / "vehicle.json").write_text(json.dumps(doc))
    metrics = tmp_path / "metrics"
    metrics.mkdir()
    pd.DataFrame({"case": ["sec"], "status": ["ok"], "rms_position_error_m": [1.5],
                  "rms_disp_T1_m": [0.01]}).to_parquet(metrics / "metrics.parquet")
    for name in ("claims", "comparison"):
        pd.DataFrame({"claim": ["c"], "holds": [True]}).to_parquet(metrics / f"{name}.parquet")
    out = write_tables(REF, ingest, metrics, tmp_path / "report")
    assert sorted(p.name for p in out.values()) == sorted(TABLES)
    page = out["provenance"].read_text()
    row = next(r for r in page.split("<tr>") if "<td>description</td>" in r)
    assert "described by &lt;vehicle.json&gt;" in row  # escaped, from the vehicle artifact
    assert "rms_disp_T1_m" in out["metrics"].read_text()
