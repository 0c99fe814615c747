"""The report's first page answers its question (issue 27 §1): each controller against
TTC, per dataset, from the metrics tables (pipeline/answer.py)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from docutils.core import publish_parts

from pipeline.answer import answer_rst, dataset_answer, sweep_lines, verdict_counts


def _metrics(**over) -> pd.DataFrame:
    rows = {
        "ttc": dict(controller="ttc", status="ok", e=2.0, d=0.10, sat=0.9, n=8, k=0),
        "sec": dict(controller="sec", status="ok", e=8.0, d=0.02, sat=1.0, n=8, k=1),
        "sec_lqr": dict(controller="lqr", status="ok", e=0.5, d=0.05, sat=0.0, n=64, k=16),
        "bad": dict(controller="lqr", status="pitch near 90 deg", e=0.01, d=0.3, sat=1.0,
                    n=8, k=0),
        "open_loop_low": dict(controller="open_loop", status="ok", e=100.0, d=0.01, sat=0.0,
                              n=0, k=0),
    }
    for k, v in over.items():
        rows[k].update(v)
    return pd.DataFrame([{
        "case": c, "controller": r["controller"], "status": r["status"], "initial": "on_track",
        "rms_position_error_last100s_m": r["e"], "rms_disp_mean_m": r["d"],
        "saturation_fraction": r["sat"], "roa_starts": r["n"], "roa_tracked": r["k"],
        "roa_tracked_fraction": r["k"] / r["n"] if r["n"] else np.nan} for c, r in rows.items()])


def _html(rst: str) -> str:
    """Rendered as the report renders it; any docutils warning is an error here."""
    return publish_parts(rst, writer="html",
                         settings_overrides={"halt_level": 2, "report_level": 2})["html_body"]


def test_the_answer_compares_each_case_with_ttc():
    text = dataset_answer("vehicle", _metrics())
    assert text.startswith("Does a controller beat TTC on vehicle?")
    assert "``sec``): 8 m, 4 times TTC's" in text  # 8 / 2
    assert "mount displacement 5 times smaller than TTC's" in text  # 0.02 / 0.10
    # best tracking among the cases that ran to the end: the stopped one is not it
    assert "Best tracking here: ``sec_lqr``, 0.5 m (4 times smaller than TTC's)" in text
    assert "tracks 16 / 64" in text
    assert "No controller tracks from 95 %" in text and "``sec_lqr``, 25 %" in text
    # the table: every closed-loop case, none of the open loop, best first, ratios to TTC
    table = text[text.index(".. list-table::"):]
    assert "open_loop_low" not in table
    order = [c for c in ("bad", "sec_lqr", "ttc", "sec") if f"``{c}``" in table]
    assert sorted(order, key=lambda c: table.index(f"``{c}``")) == ["bad", "sec_lqr", "ttc",
                                                                     "sec"]
    assert "stopped: pitch near 90 deg" in table and "0.25 x" in table and "4 x" in table
    html = _html(text)
    assert html.count("<tr>") == 5  # header + 4 closed-loop cases


def test_a_robust_controller_is_named_and_a_missing_ttc_is_said():
    text = dataset_answer("v", _metrics(sec_lqr={"k": 62}))
    assert "Tracked from at least 95 % of the perturbed starts: ``sec_lqr``." in text
    m = _metrics()
    none = dataset_answer("v", m[m.case != "ttc"])
    assert "runs no ``ttc`` case" in none and "list-table" not in none


def test_a_zero_reference_is_no_denominator():
    text = dataset_answer("v", _metrics(ttc={"e": 0.0, "d": 0.0}))
    assert "not comparable" in text and "inf" not in text
    _html(text)


def test_claims_and_sweeps_are_summarised():
    claims = pd.DataFrame({"verdict": ["holds"] * 3 + ["fails"] * 2 + ["not testable"]})
    assert verdict_counts(claims) == {"holds": 3, "fails": 2, "not testable": 1}
    sweep = pd.DataFrame({"base": ["ttc", "sec_lqr"] * 3, "status": ["ok"] * 5 + ["diverged"],
                          "rms_position_error_m": [1.0, 0.1, 2.0, 0.2, 3.0, 0.6]})
    lines = sweep_lines("gusts", sweep)
    assert "``ttc``: mean 2 m, worst 3 m RMS position error over 3 points" in lines
    assert "``sec_lqr``: mean 0.3 m, worst 0.6 m" in lines and "(1 ended early)" in lines
    text = dataset_answer("v", _metrics(), claims, {"gusts": sweep})
    assert "3 hold, 2 fail, 1 not testable" in text and "Sweep ``gusts``" in text
    _html(text)


def test_the_page_reads_the_datasets_folders(tmp_path):
    for name in ("a", "b"):
        (tmp_path / name / "metrics").mkdir(parents=True)
        _metrics().to_parquet(tmp_path / name / "metrics" / "metrics.parquet")
    text = answer_rst([("a", tmp_path / "a"), ("b", tmp_path / "b")])
    assert "beat TTC on a?" in text and "beat TTC on b?" in text
    _html(text)
    with pytest.raises(FileNotFoundError):
        answer_rst([("c", tmp_path / "c")])
