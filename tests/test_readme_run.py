"""The README's run command, tested (issue 14 §4).

The README's first command installs the package and runs, from the repository's
root, ``snakemake --cores 2`` then ``snakemake --report data/processed/report.html``.
The shared run of tests/workflow_run.py does that on a copy of the repository, with
every case and sweep shortened to a few seconds of simulated time and a few cases per
dataset, one case added that fails numerically (an observer whose explicit update is
unstable), and the run SIGKILLed in the middle of a case and resumed as a user would:
the workflow must complete, with the failing case flagged. This test checks that the
report, every case's NetCDF, recording and metrics row, the figures and the sweep tables
exist.
"""

from __future__ import annotations

import pandas as pd
import pytest
from workflow_run import TINY

from pipeline.analysis.rigid_modes import NAMES as RIGID_NAMES
from pipeline.config import dataset_config
from pipeline.figures.stage import FIGURES
from pipeline.sweeps import enabled_sweeps

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("workflow")]


def test_the_readme_run_command_on_a_copy_of_the_repository(workflow_run):
    wf = workflow_run
    assert wf.resume_rc == 0, (wf.resume_steps, wf.resume_output[-4000:])
    assert wf.report_rc == 0, wf.report_output[-4000:]
    print("README run command on a copy: " + ", ".join(f"{k} {v:.0f} s"
                                                       for k, v in wf.seconds.items()))
    repo = wf.repo
    html = repo / "data" / "processed" / "report.html"
    assert html.is_file() and html.stat().st_size > 100_000
    page = html.read_text(errors="replace")
    for ds in wf.config["datasets"]:  # the first page answers, per dataset (issue 27 §1)
        assert f"Does a controller beat TTC on {ds}?" in page, ds
    for ds in wf.config["datasets"]:
        dcfg = dataset_config(wf.config, ds)
        names = sorted(dcfg.get("run_cases") or dcfg["cases"])
        out = wf.processed(ds)
        metrics = pd.read_parquet(out / "metrics" / "metrics.parquet").set_index("case")
        assert sorted(metrics.index) == names
        for c in names:
            assert (out / "sim" / f"{c}.nc").is_file(), c
            assert (out / "recordings" / f"{c}.rrd").stat().st_size > 0, c
            assert (out / "analysis" / f"{c}.nc").is_file(), c
        for f in FIGURES:
            assert (out / "figures" / f).stat().st_size > 0, f
        sweeps = enabled_sweeps(dcfg, ds)
        if ds == "reference":
            assert {"robustness", "servo_elastic", TINY} <= set(sweeps), sweeps
        for s in sweeps:
            sw = pd.read_parquet(out / "sweeps" / s / "metrics.parquet")
            assert len(sw) > 0 and (out / "sweeps" / s / "summary.png").is_file()
        assert (out / "metrics" / "claims.md").is_file()
        assert (out / "analysis" / "predictions.parquet").is_file()
        rigid = pd.read_parquet(out / "analysis" / "rigid_modes.parquet")
        open_loops = sorted(c for c in names if dcfg["cases"][c].get("controller") == "open_loop")
        assert sorted(rigid["case"].unique()) == open_loops
        if open_loops:
            assert set(rigid["mode_name"]) == set(RIGID_NAMES)
        roa = pd.read_parquet(out / "metrics" / "roa.parquet")  # 2 starts per closed loop
        closed = sorted(c for c in names if dcfg["cases"][c].get("controller") != "open_loop")
        assert sorted(roa["case"].unique()) == closed and (roa.groupby("case").size() == 2).all()
        assert (metrics.loc[closed, "roa_starts"] == 2).all()
        assert (out / "figures" / "roa.png").stat().st_size > 0
    # the failing case ran to its flagged stop; the rest of the run did not notice
    ref = pd.read_parquet(wf.processed("reference") / "metrics/metrics.parquet")
    bad = ref.set_index("case").loc["unstable_observer"]
    assert not bad["completed"] and bad["status"].startswith("numerical failure")
    assert "Lambda Ts = 10" in bad["stop_reason"]
    assert bad["roa_tracked_fraction"] == 0.0  # its perturbed starts fail too, as rows
    assert (repo / "data" / "processed" / "compare" / "datasets.parquet").is_file()
