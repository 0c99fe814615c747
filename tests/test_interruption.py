"""Interrupted and repeated runs (issue 8 section 2), on the shared README run
(tests/workflow_run.py).

- The README run is SIGKILLed (whole process group) in the middle of the simulation of
  its long case and resumed the way a user would (``--unlock`` when the lock is stale,
  then the same command); the killed case's artifact and its dataset's metrics and claims
  must equal what the same stage functions give uninterrupted (run here, in process).
- Snakemake's dry run after a change, on a copy of the finished tree, shows which jobs
  would rerun: a changed raw file reruns its dataset's jobs and nothing of the other
  dataset; a changed case reruns that case (and what reads every case), nothing upstream.

Every Snakemake process runs in its own session and is killed as a group on a hard
wall-clock deadline, so a hang cannot stall the suite.
"""

from __future__ import annotations

import json
import signal

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml
from workflow_run import (
    KILLED_DATASET,
    LONG,
    LONG_CASE,
    SMOKE_FILE,
    copy_tree,
    jobs,
    merged,
    run,
    source_hash,
)

from pipeline.config import dataset_config

INGEST_RULES = ("ingest_vehicle", "ingest_aero", "ingest_structure")


def _wc(job) -> dict:
    return dict(job[1])


# ---------------------------------------------------------------------------------------------
# SIGKILL in the middle of the simulation stage, rerun, compare with an uninterrupted run
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.xdist_group("workflow")
def test_sigkill_mid_simulation_then_rerun_equals_uninterrupted(workflow_run, tmp_path):
    from pipeline.metrics import run_metrics
    from pipeline.sim.stage import run_case

    wf = workflow_run
    k = wf.killed
    assert k.returncode == -signal.SIGKILL, k.output[-3000:]
    # killed mid-case: no artifact and no completion line (atomic writes: old artifact or
    # none); what the dataset's sim folder held were whole artifacts of finished cases
    assert f"case {LONG}:" in k.sim_log and "simulated in" not in k.sim_log
    assert f"{LONG}.nc" not in k.sim_files
    for name in k.sim_files:
        assert name.endswith(".nc"), k.sim_files
        assert "simulated in" in k.sim_logs[name], (name, k.sim_logs[name][-500:])
    assert not k.metrics_existed

    # what a user does: rerun; if Snakemake reports its stale lock, unlock and rerun
    assert wf.resume_rc == 0, (wf.resume_steps, wf.resume_output[-4000:])
    assert set(wf.resume_steps) <= {"--unlock", "--rerun-incomplete"}, wf.resume_steps
    rerun = jobs(wf.resume_output)
    assert ("sim", (("case", LONG), ("dataset", KILLED_DATASET))) in rerun
    same_code = source_hash() == wf.code  # an edit to the package reruns everything
    if same_code:
        # the killed dataset's ingest and fit had finished before its simulation began (the
        # graph's order): they do not rerun (another dataset's may have been in flight at
        # the kill, and rerun then as incomplete jobs)
        assert not {j for j in rerun if j[0] in (*INGEST_RULES, "fit_aero", "fit_modal")
                    and ("dataset", KILLED_DATASET) in j[1]}, rerun

    # the uninterrupted run of the same stages, in process, on the workflow's own inputs
    proc = wf.processed(KILLED_DATASET)
    ref = tmp_path / "uninterrupted"
    run_case(proc / "ingest", proc / "fit", LONG, LONG_CASE, ref / "sim" / f"{LONG}.nc")
    dcfg = dataset_config(wf.config, KILLED_DATASET)
    cases = sorted(dcfg["run_cases"])
    sims = [ref / "sim" / f"{LONG}.nc" if c == LONG else proc / "sim" / f"{c}.nc"
            for c in cases]
    roa = proc / "metrics" / "roa.parquet"  # the region of attraction's starts, as run
    run_metrics(wf.repo / "data/raw" / KILLED_DATASET, proc / "fit", sims, ref / "metrics",
                ensembles=proc / "metrics" / "ensembles.parquet",
                options=json.loads(json.dumps(dcfg.get("claims", {}))),
                roa=roa if roa.is_file() else None)

    try:
        with xr.open_dataset(proc / "sim" / f"{LONG}.nc") as a, \
                xr.open_dataset(ref / "sim" / f"{LONG}.nc") as b:
            assert set(a.data_vars) == set(b.data_vars)
            assert a.sizes == b.sizes
            for v in a.data_vars:
                assert np.array_equal(a[v].values, b[v].values,
                                      equal_nan=a[v].dtype.kind == "f"), v
            assert a.attrs["status"] == b.attrs["status"]
        ma = pd.read_parquet(proc / "metrics/metrics.parquet").drop(columns=["wall_time_s"])
        mb = pd.read_parquet(ref / "metrics/metrics.parquet").drop(columns=["wall_time_s"])
        assert LONG in set(ma["case"])
        pd.testing.assert_frame_equal(ma, mb)
        ca = pd.read_parquet(proc / "metrics/claims.parquet")
        cb = pd.read_parquet(ref / "metrics/claims.parquet")
        pd.testing.assert_frame_equal(ca, cb)
    except AssertionError:
        if not same_code:
            pytest.skip("the package's sources changed between the two runs")
        raise


# ---------------------------------------------------------------------------------------------
# What reruns after a change: Snakemake's dry run on the finished (up-to-date) tree
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.xdist_group("workflow")
def test_dry_run_reruns_exactly_the_dependent_jobs(workflow_run, tmp_path):
    assert workflow_run.resume_rc == 0, workflow_run.resume_output[-3000:]
    wd = copy_tree(workflow_run.repo, tmp_path / "wf")
    cmd = workflow_run.command
    smoke = yaml.safe_load((wd / SMOKE_FILE).read_text())
    a, b = KILLED_DATASET, "reference"  # the changed dataset, the other one
    code = workflow_run.code

    def dry(*args: str) -> str:
        rc, out = run([*cmd, "-n", *args], wd)
        if source_hash() != code:  # an edit to the package meanwhile reruns everything
            pytest.skip("the package's sources changed during the test")
        assert rc == 0, out[-3000:]
        return out

    # (workflow/profiles/default applies to every run; without it, the same finished tree)
    out = dry()
    assert "Nothing to be done" in out, out[-3000:]
    out = dry("--workflow-profile", "none")
    assert "Nothing to be done" in out, out[-3000:]
    everything = jobs(dry("--forceall"))
    assert {j[0] for j in everything} >= {*INGEST_RULES, "fit_aero", "fit_modal", "sim",
                                          "metrics", "warm_cache", "ensembles", "figures",
                                          "recordings", "sweep_chunk", "sweep_gather",
                                          f"analysis_{a}", "analysis_report", "compare"}
    of_a = {j for j in everything if _wc(j).get("dataset") == a}
    case = "ttc"

    # one case of one dataset changed (a per-dataset override): that case's sim and what
    # reads every case of a; nothing upstream, no other case, nothing of b
    changed = merged(smoke, {"dataset_overrides": {a: {"cases": {case: {"duration_s": 5.0}}}}})
    (wd / SMOKE_FILE).write_text(yaml.safe_dump(changed))
    out = dry()
    after_case = jobs(out)
    sims = {j for j in after_case if j[0] == "sim"}
    assert sims == {("sim", (("case", case), ("dataset", a)))}, after_case
    assert not {j for j in after_case if j[0] in (*INGEST_RULES, "fit_aero", "fit_modal")}
    assert all(_wc(j).get("dataset", a) == a for j in after_case), after_case
    assert all(_wc(j).get("case", case) == case for j in after_case), after_case
    assert {"metrics", "figures", "recordings", f"analysis_{a}"} <= {j[0] for j in after_case}
    assert f"analysis_{b}" not in {j[0] for j in after_case}
    assert "params" in out.lower()  # the reason given: the case's options changed

    # one Fluent report of dataset a changed (issue 16 §5): the aerodynamic ingest, fit_aero
    # and everything that reads them (the simulation reads the aero table), but not the
    # structural ingest, not the vehicle, not fit_modal; nothing of b
    (wd / SMOKE_FILE).write_text(yaml.safe_dump(smoke))
    f = sorted((wd / "data/raw" / a / "fluent").glob("*.out"))[0]
    text = f.read_text()
    assert "\n1 " in text
    f.write_text(text.replace("\n1 ", "\n1  ", 1))
    after_raw = jobs(dry())
    per_dataset = {j for j in after_raw if "dataset" in _wc(j)}
    expected = {j for j in of_a if j[0] not in ("ingest_vehicle", "ingest_structure",
                                                "fit_modal")}
    assert per_dataset == expected, sorted(per_dataset ^ expected)
    assert ("fit_modal", (("dataset", a),)) not in after_raw
    assert {"ingest_aero", "fit_aero", "sim", "metrics"} <= {j[0] for j in per_dataset}
    assert all(_wc(j).get("dataset") != b for j in after_raw)
    assert f"analysis_{b}" not in {j[0] for j in after_raw}

    # brought up to date, then one Mechanical export of a changed: the structural ingest,
    # fit_modal and what reads them, not the aerodynamic ingest nor fit_aero
    rc, out = run([*cmd, "--touch"], wd)
    assert rc == 0, out[-3000:]
    out = dry()
    assert "Nothing to be done" in out, out[-3000:]
    f = wd / "data/raw" / a / "mechanical/mode_01_z.txt"
    f.write_bytes(f.read_bytes() + b"\r\n")  # new content (a touch alone is not a change)
    after_mech = {j for j in jobs(dry()) if "dataset" in _wc(j)}
    expected = {j for j in of_a if j[0] not in ("ingest_vehicle", "ingest_aero", "fit_aero")}
    assert after_mech == expected, sorted(after_mech ^ expected)


# ---------------------------------------------------------------------------------------------
# Atomic writes
# ---------------------------------------------------------------------------------------------


def test_atomic_write_leaves_old_artifact_or_none_and_a_normal_mode(tmp_path):
    from pipeline.io import atomic_path, write_parquet

    target = tmp_path / "t.parquet"
    write_parquet(pd.DataFrame({"a": [1, 2]}), target, {"stage": "test"})
    old = target.read_bytes()
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half an artifact")
        raise RuntimeError("interrupted")
    assert target.read_bytes() == old  # the previous artifact, untouched
    assert [q.name for q in tmp_path.iterdir()] == ["t.parquet"]  # no temporary left
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "new.nc") as tmp:
        tmp.write_bytes(b"x")
        raise RuntimeError("interrupted")
    assert not (tmp_path / "new.nc").exists()  # or none
    # readable like any file the user writes (mkstemp alone would make it owner-only)
    plain = tmp_path / "plain"
    plain.write_text("x")
    assert target.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777
