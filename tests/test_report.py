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


def test_the_controllers_page_lists_the_laws_in_order_with_their_cost():
    """The controllers page (issue 25 §4): the cases of CONTROLLER_CASES the dataset ran,
    in that order (others left out), and the loop's cost per simulated second from the
    wall time and the simulated span (a run stopped at 0 s has no cost, not a division by
    zero); a dataset with none of them says so."""
    from pipeline.report import CONTROLLER_CASES, controllers_body, controllers_table

    m = pd.DataFrame({"case": ["sec_mpc", "sec", "ttc", "sec_robust"],
                      "controller": ["mpc", "sec", "ttc", "lqr"],
                      "wall_time_s": [0.6, 0.3, 0.2, 0.5],
                      "simulated_s": [300.0, 300.0, 0.0, 100.0],
                      "rms_disp_mean_m": [0.011, 0.02, 0.05, 0.012]})
    t = controllers_table(m)
    assert list(t["case"]) == [c for c in CONTROLLER_CASES if c in ("sec_mpc", "ttc",
                                                                     "sec_robust")]
    cost = dict(zip(t["case"], t["loop_ms_per_simulated_s"]))
    assert cost["sec_mpc"] == 2.0 and cost["sec_robust"] == 5.0 and pd.isna(cost["ttc"])
    assert "none of these cases" in controllers_body(m[m["case"] == "sec"])
