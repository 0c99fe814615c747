"""Interrupted and repeated runs (issue 8 section 2).

- The workflow is SIGKILLed (whole process group) in the middle of the
  simulation stage and rerun the way a user would (``--unlock`` when the lock
  is stale, then the same command); its simulation and metrics outputs must
  equal an uninterrupted run's.
- Snakemake's dry run after a change shows which jobs would rerun: a changed
  raw file reruns its dataset's jobs and nothing of the other dataset; a changed
  case reruns that case (and what reads every case), nothing upstream.

Every Snakemake process runs in its own session and is killed as a group on a
hard wall-clock deadline, so a hang cannot stall the suite.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

from conftest import REPO, make_tiny

BIN = Path(sys.executable).parent
SNAKEMAKE = str(BIN / "snakemake")
DEADLINE_S = 300.0  # hard guard per Snakemake call


def _env() -> dict:
    return dict(os.environ, PATH=f"{BIN}:{os.environ['PATH']}")


def _cmd(workdir: Path, *args: str) -> list[str]:
    return [SNAKEMAKE, "--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir),
            "--configfile", str(workdir / "config.yaml"), "--cores", "1", *args]


def _run(cmd: list[str], timeout: float = DEADLINE_S, cwd: Path | None = None):
    """Run a command in its own session; SIGKILL its process group at the deadline."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         env=_env(), start_new_session=True, cwd=cwd)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"{' '.join(cmd[:2])} ... exceeded the {timeout:.0f} s guard")
    return p.returncode, out


JOB = re.compile(r"^(?:local)?rule (\w+):\s*$")
INGEST_RULES = ("ingest_vehicle", "ingest_aero", "ingest_structure")
WILDCARDS = re.compile(r"^\s+wildcards: (.*)$")


def jobs(output: str) -> set[tuple[str, tuple[tuple[str, str], ...]]]:
    """(rule, sorted wildcards) of every job a Snakemake run or dry run lists."""
    found, rule, wc = set(), None, ()
    for line in output.splitlines():
        m = JOB.match(line)
        if m:
            if rule is not None:
                found.add((rule, wc))
            rule, wc = m.group(1), ()
            continue
        w = WILDCARDS.match(line)
        if w and rule is not None:
            wc = tuple(sorted(tuple(kv.split("=", 1)) for kv in w.group(1).split(", ")))
    if rule is not None:
        found.add((rule, wc))
    return found


def _wc(job) -> dict:
    return dict(job[1])


def _source_hash() -> str:
    """The package's source hash now (the rules' code parameter), from a fresh process."""
    return subprocess.run([sys.executable, "-c", "import pipeline; print(pipeline.SOURCE_HASH)"],
                          capture_output=True, text=True, check=True, cwd=REPO).stdout.strip()


def rerun_as_a_user(wd: Path, *targets: str) -> tuple[int, str, list[str]]:
    """Rerun after a kill as Snakemake's messages tell a user to: ``--unlock`` when the
    stale lock is reported, ``--rerun-incomplete`` when it lists incomplete files."""
    extra: list[str] = []
    steps = []
    for _ in range(3):
        rc, out = _run(_cmd(wd, *targets, *extra))
        if rc == 0:
            break
        if "cannot be locked" in out:
            steps.append("--unlock")
            rc_u, out_u = _run(_cmd(wd, "--unlock"))
            assert rc_u == 0, out_u[-3000:]
        elif "IncompleteFilesException" in out and "--rerun-incomplete" not in extra:
            steps.append("--rerun-incomplete")
            extra.append("--rerun-incomplete")
        else:
            break
    return rc, out, steps


# ---------------------------------------------------------------------------------------------
# SIGKILL in the middle of the simulation stage, rerun, compare with an uninterrupted run
# ---------------------------------------------------------------------------------------------

# 20 RK4 steps per sample: the compiled loop runs 1,200 s of this case in under a second
# with one, and the kill must land inside the loop (about 10 s with 20)
CASES = {"long": {"controller": "open_loop", "initial_speed_m_s": 9.0, "duration_s": 1200.0,
                  "substeps": 20}}


@pytest.mark.slow
def test_sigkill_mid_simulation_then_rerun_equals_uninterrupted(tmp_path):
    wd = tmp_path / "wf"
    shutil.copytree(REPO / "data/raw/skyship_b", wd / "data/raw/skyship_b")
    cfg = {"datasets": ["skyship_b"], "cases": CASES,
           "fit": {"aero": {"method": "rbf", "cv_methods": ["rbf"]}}}
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    proc_dir = wd / "data/processed/skyship_b"
    target = "data/processed/skyship_b/metrics/metrics.parquet"
    sim_log = wd / "logs/skyship_b/sim/long.log"

    code = _source_hash()
    p = subprocess.Popen(_cmd(wd, target), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, env=_env(), start_new_session=True)
    try:
        t0 = time.monotonic()
        while not (sim_log.is_file() and "case long:" in sim_log.read_text()):
            assert p.poll() is None, "workflow ended before the long case started:\n" + (
                p.stdout.read()[-3000:])
            assert time.monotonic() - t0 < DEADLINE_S, "the long case never started"
            time.sleep(0.1)
        time.sleep(2.0)  # inside the case: plant set-up and the time loop
        assert p.poll() is None, "workflow finished before it could be interrupted"
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
    assert p.returncode == -signal.SIGKILL
    # killed mid-case: no artifact and no completion line (atomic writes: old artifact or none)
    assert "simulated in" not in sim_log.read_text()
    assert not (proc_dir / "sim/long.nc").exists()
    assert not (proc_dir / "metrics/metrics.parquet").exists()
    assert not [q for q in (proc_dir / "sim").iterdir() if not q.name.startswith(".")]

    # what a user does: rerun; if Snakemake reports its stale lock, unlock and rerun
    # meanwhile the uninterrupted run of the same stages, on its own copy of the fit
    ref = tmp_path / "uninterrupted"
    fit = ref / "fit"
    shutil.copytree(proc_dir / "fit", fit)
    raw = wd / "data/raw/skyship_b"
    direct = [subprocess.Popen(
        [sys.executable, "-m", "pipeline", "sim", "--ingest-dir", str(proc_dir / "ingest"),
         "--fit-dir", str(fit), "--case", c, "--options", json.dumps(o, sort_keys=True),
         "--out", str(ref / "sim" / f"{c}.nc")], stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True, cwd=REPO)
        for c, o in CASES.items()]
    try:
        rc, out, steps = rerun_as_a_user(wd, target)
        assert rc == 0, (steps, out[-4000:])
        rerun = jobs(out)
        assert ("sim", (("case", "long"), ("dataset", "skyship_b"))) in rerun
        same_code = _source_hash() == code  # an edit to the package reruns everything
        if same_code:
            assert not {j for j in rerun if j[0] in (*INGEST_RULES, "fit_aero", "fit_modal")
                        }, rerun
        for q in direct:
            o, _ = q.communicate(timeout=DEADLINE_S)
            assert q.returncode == 0, o[-3000:]
    finally:
        for q in direct:
            if q.poll() is None:
                os.killpg(q.pid, signal.SIGKILL)
                q.communicate()
    rc, o = _run([sys.executable, "-m", "pipeline", "metrics", "--dataset-dir", str(raw),
                  "--fit-dir", str(fit), "--sim", *[str(ref / "sim" / f"{c}.nc") for c in CASES],
                  "--out-dir", str(ref / "metrics")], cwd=REPO)
    assert rc == 0, o[-3000:]

    try:
        for c in CASES:
            with xr.open_dataset(proc_dir / "sim" / f"{c}.nc") as a, \
                    xr.open_dataset(ref / "sim" / f"{c}.nc") as b:
                assert set(a.data_vars) == set(b.data_vars)
                assert a.sizes == b.sizes
                for v in a.data_vars:
                    assert np.array_equal(a[v].values, b[v].values,
                                          equal_nan=a[v].dtype.kind == "f"), v
                assert a.attrs["status"] == b.attrs["status"]
        ma = pd.read_parquet(proc_dir / "metrics/metrics.parquet").drop(columns=["wall_time_s"])
        mb = pd.read_parquet(ref / "metrics/metrics.parquet").drop(columns=["wall_time_s"])
        pd.testing.assert_frame_equal(ma, mb)
        ca = pd.read_parquet(proc_dir / "metrics/claims.parquet")
        cb = pd.read_parquet(ref / "metrics/claims.parquet")
        pd.testing.assert_frame_equal(ca, cb)
    except AssertionError:
        if not same_code:
            pytest.skip("the package's sources changed between the two runs")
        raise


# ---------------------------------------------------------------------------------------------
# What reruns after a change: Snakemake's dry run on an up-to-date (touched) workflow
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_dry_run_reruns_exactly_the_dependent_jobs(tmp_path):
    wd = tmp_path / "wf"
    make_tiny(wd / "data/raw/a")
    make_tiny(wd / "data/raw/b")
    cfg = {"datasets": ["a", "b"], "cases": {"c1": {"controller": "ttc"},
                                             "c2": {"controller": "sec"}}}
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    # every output present and up to date, without computing anything: placeholders, then
    # --touch --forceall (every job, in DAG order; it also records each job's parameters:
    # the code hash, the fit and case options)
    rc, summary = _run(_cmd(wd, "--summary"))
    assert rc == 0, summary[-3000:]
    outs = [ln.split("\t")[0] for ln in summary.splitlines()
            if ln.startswith("data/processed/")]
    assert outs
    for o in outs:
        (wd / o).parent.mkdir(parents=True, exist_ok=True)
        (wd / o).touch()
    code = _source_hash()

    def unchanged_code():
        if _source_hash() != code:  # an edit to the package meanwhile reruns everything
            pytest.skip("the package's sources changed during the test")

    rc, touched = _run(_cmd(wd, "--touch", "--forceall"))
    assert rc == 0, touched[-3000:]
    everything = jobs(touched)
    assert {j[0] for j in everything} >= {*INGEST_RULES, "fit_aero", "fit_modal", "sim",
                                          "metrics"}
    rc, out = _run(_cmd(wd, "-n"))
    unchanged_code()
    assert rc == 0 and "Nothing to be done" in out, out[-3000:]

    # one case of one dataset changed (a per-dataset override): that case's sim and what
    # reads every case of a; nothing upstream, no other case, nothing of b
    (wd / "config.yaml").write_text(yaml.safe_dump(
        {**cfg, "dataset_overrides": {"a": {"cases": {"c1": {"duration_s": 100.0}}}}}))
    rc, out = _run(_cmd(wd, "-n"))
    unchanged_code()
    assert rc == 0, out[-3000:]
    after_case = jobs(out)
    sims = {j for j in after_case if j[0] == "sim"}
    assert sims == {("sim", (("case", "c1"), ("dataset", "a")))}, after_case
    assert not {j for j in after_case if j[0] in (*INGEST_RULES, "fit_aero", "fit_modal")}
    assert all(_wc(j).get("dataset", "a") == "a" for j in after_case), after_case
    assert all(_wc(j).get("case", "c1") == "c1" for j in after_case), after_case
    assert {"metrics", "figures"} <= {j[0] for j in after_case}
    assert "params" in out.lower()  # the reason given: the case's options changed

    # one Fluent report of dataset a changed (issue 16 §5): the aerodynamic ingest, fit_aero
    # and everything that reads them (the simulation reads the aero table), but not the
    # structural ingest, not the vehicle, not fit_modal; nothing of b
    (wd / "config.yaml").write_text(yaml.safe_dump(cfg))
    of_a = {j for j in everything if _wc(j).get("dataset") == "a"}
    f = wd / "data/raw/a/fluent/c1.out"
    f.write_text(f.read_text().replace("\n1 ", "\n1  ", 1))
    rc, out = _run(_cmd(wd, "-n"))
    unchanged_code()
    assert rc == 0, out[-3000:]
    after_raw = jobs(out)
    per_dataset = {j for j in after_raw if "dataset" in _wc(j)}
    expected = {j for j in of_a if j[0] not in ("ingest_vehicle", "ingest_structure",
                                                "fit_modal")}
    assert per_dataset == expected, sorted(per_dataset ^ expected)
    assert ("fit_modal", (("dataset", "a"),)) not in after_raw
    assert {"ingest_aero", "fit_aero", "sim", "metrics"} <= {j[0] for j in per_dataset}
    assert all(_wc(j).get("dataset") != "b" for j in after_raw)

    # brought up to date, then one Mechanical export of a changed: the structural ingest,
    # fit_modal and what reads them, not the aerodynamic ingest nor fit_aero
    rc, out = _run(_cmd(wd, "--touch"))
    assert rc == 0, out[-3000:]
    rc, out = _run(_cmd(wd, "-n"))
    unchanged_code()
    assert rc == 0 and "Nothing to be done" in out, out[-3000:]
    f = wd / "data/raw/a/mechanical/mode_01_z.txt"
    f.write_bytes(f.read_bytes() + b"\r\n")  # new content (a touch alone is not a change)
    rc, out = _run(_cmd(wd, "-n"))
    unchanged_code()
    assert rc == 0, out[-3000:]
    after_mech = {j for j in jobs(out) if "dataset" in _wc(j)}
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
