"""The SLURM profile, for real: a single-node cluster on localhost (munged, slurmctld,
slurmd; tests/slurm_cluster.py) runs the workflow through
``snakemake --workflow-profile workflow/profiles/slurm`` (in place of
workflow/profiles/default), and the gathered metrics must equal those of the same workflow
run locally: the shared README run (tests/workflow_run.py, Snakemake's local executor with
workflow/profiles/default).

One command (as root, after ``scripts/system-deps.sh``)::

    .venv/bin/python -m pytest tests/test_slurm.py

Skipped, with the reason, where the cluster cannot start (not root, slurm-wlm or munge
missing, a real /etc/slurm/slurm.conf). Every daemon and job runs under a hard
wall-clock guard (SIGKILL of its process group), so the test cannot hang.
"""

from __future__ import annotations

import os
import re
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from slurm_cluster import ETC_CONF, ClusterUnavailableError, SlurmCluster, marked_pids, unavailable
from workflow_run import SMOKE_FILE, TINY, TINY_SWEEP, TINY_TABLE, copy_tree

from conftest import REPO

VENV_BIN = Path(sys.executable).parent
SNAKEMAKE = str(VENV_BIN / "snakemake")
PROFILES = REPO / "workflow" / "profiles"
SLURM_DEADLINE_S = 240  # the cluster, the SLURM run and the shutdown, all together

# What runs: the shared README run (tests/workflow_run.py) is the local run, through
# Snakemake's local executor; its tiny sweep (2 base cases x 2 gust amplitudes, 5 s
# each, chunks of 3 cases: 2 chunks) and its gathered metrics run again on SLURM, in a
# copy of the finished tree without them (its ingest and fit up to date).
DATASET = "reference"
N_CASES = 4
TARGETS = [TINY_TABLE]
COMPARED = [f"data/processed/{DATASET}/sweeps/{TINY}", f"logs/{DATASET}/sweeps/{TINY}"]
PREPARE_RULES = {"ingest", "fit_aero", "fit_modal"}
EXPECTED_RULES = {"sweep_chunk": 2, "sweep_gather": 1}  # jobs SLURM must run
# What each job must have asked SLURM for, from the rules and the profile: sweep_chunk
# threads 2 (profile), 1500 + 2 MB per case of its chunk size (rule), 10 min + the chunk's
# work rounded up (rule); sweep_gather 1 thread, 2000 MB and 10 min (profile).
EXPECTED_REQUESTS = {
    "sweep_chunk": {"NumCPUs": "2", "MinMemoryNode": f"{1500 + 2 * TINY_SWEEP['chunk_size']}M",
                    "TimeLimit": "00:11:00"},
    "sweep_gather": {"NumCPUs": "1", "MinMemoryNode": "2000M", "TimeLimit": "00:10:00"},
}
VOLATILE = ["wall_time_s"]  # machine-dependent columns (if any), left out of the comparison


def _snakemake(workdir: Path, profile: str, *args: str) -> list[str]:
    return [SNAKEMAKE, "--snakefile", str(workdir / "Snakefile"),
            "--directory", str(workdir),
            "--configfile", str(workdir / SMOKE_FILE), "--workflow-profile",
            str(PROFILES / profile),
            *args]


def _env() -> dict:
    return dict(os.environ, PATH=f"{VENV_BIN}:{os.environ['PATH']}")


def _jobs_submitted(log: str) -> dict[str, str]:
    """Snakemake job id -> SLURM job id, from the submitting Snakemake's output."""
    return dict(re.findall(r"Job (\d+) has been submitted with SLURM jobid (\d+)", log))


@pytest.mark.slow
@pytest.mark.xdist_group("workflow")
def test_slurm_profile_runs_the_workflow_like_the_local_profile(tmp_path, request):
    why = unavailable()
    if why:
        pytest.skip(why)
    # Locally first, everything: the shared README run (ingest, fit, the sweeps; its jobs
    # loaded the compiled loop, so the SLURM run's guard measures SLURM, not a compile).
    wf = request.getfixturevalue("workflow_run")
    assert wf.resume_rc == 0, wf.resume_output[-4000:]
    local = wf.repo
    # The SLURM copy has the same ingest and fit; what is compared runs again on SLURM.
    on_slurm = copy_tree(local, tmp_path / "slurm", *COMPARED)

    t0 = time.monotonic()
    try:
        cluster = SlurmCluster(deadline_s=SLURM_DEADLINE_S)
        cluster.start()
    except ClusterUnavailableError as e:
        pytest.skip(str(e))
    try:
        r = cluster.run(_snakemake(on_slurm, "slurm", "--slurm-keep-successful-logs",
                                   *TARGETS), cwd=on_slurm, env=_env())
        log = r.stdout + r.stderr
        assert r.returncode == 0, f"{log[-5000:]}\n{cluster.logs()}"
        jobs = cluster.jobs()
    finally:
        leftovers = cluster.stop()
        cluster_root = cluster.root
        cluster.cleanup()
    t_slurm = time.monotonic() - t0
    print(f"SLURM run (cluster up to down) {t_slurm:.1f} s")
    print("\n".join(re.findall(r"(?:^rule \w+:|reason: .*)", log, re.M)))

    # Every daemon and job step is gone, and the default-path config with it.
    assert leftovers == [], f"processes left running: {leftovers}"
    assert marked_pids(str(cluster_root)) == []
    assert not (ETC_CONF.exists() and str(cluster_root) in ETC_CONF.read_text())

    # SLURM really ran the jobs: each submission has a COMPLETED job in slurmctld, in
    # the SLURM copy, under the rule's name; nothing ran as a local rule.
    submitted = _jobs_submitted(log)
    assert submitted, log[-5000:]
    by_id = {j["JobId"]: j for j in jobs}
    assert set(submitted.values()) <= set(by_id), (submitted, sorted(by_id))
    ran = {}
    for sid in submitted.values():
        job = by_id[sid]
        assert job["JobState"] == "COMPLETED", job
        assert job["WorkDir"] == str(on_slurm)
        rule = re.match(r"rule_(\w+?)_wildcards", job["Comment"]).group(1)
        ran[rule] = ran.get(rule, 0) + 1
        want = EXPECTED_REQUESTS.get(rule, {})
        assert {k: job.get(k) for k in want} == want, (rule, sid)
    # Only the compared jobs, unless the package changed since the local run (its source
    # hash is a rule parameter), which reruns ingest and fit too.
    reruns = set(ran) - set(EXPECTED_RULES)
    assert reruns <= PREPARE_RULES, (ran, re.findall(r"reason: .*", log))
    assert {k: ran.get(k, 0) for k in EXPECTED_RULES} == EXPECTED_RULES
    assert "localrule" not in log
    slurm_logs = list((on_slurm / ".snakemake" / "slurm_logs").rglob("*.log"))
    assert {p.stem for p in slurm_logs} == set(submitted.values())

    # The gathered metrics are the same, whichever executor ran the jobs.
    a = pd.read_parquet(local / TINY_TABLE)
    b = pd.read_parquet(on_slurm / TINY_TABLE)
    a, b = (t.drop(columns=[c for c in VOLATILE if c in t.columns]) for t in (a, b))
    assert len(a) == N_CASES
    assert sorted(set(a["wind.amplitude_m_s"])) == [0.5, 2.0]
    assert (a["status"] == "ok").all() and a["rms_position_error_m"].gt(0).all()
    # the cases really differ: the stronger gust moves the tightly tracking LQR further
    # off the track (TTC's own transient on the outrigger shapes is larger than the push
    # of a 2 m/s gust at 20 km; tests/test_sweeps.py)
    err = a.pivot(index="base", columns="wind.amplitude_m_s", values="max_position_error_m")
    assert err.loc["sec_lqr", 2.0] > 1.2 * err.loc["sec_lqr", 0.5], err
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.slow
@pytest.mark.xdist_group("workflow")
def test_cluster_stops_everything_it_started_even_on_failure():
    """A failure inside the cluster's lifetime still stops every daemon and job, and a
    command that outlives its timeout is killed with its process group."""
    try:
        cluster = SlurmCluster(deadline_s=60)
        cluster.start()
    except ClusterUnavailableError as e:
        pytest.skip(str(e))
    with pytest.raises(RuntimeError, match="boom"):
        try:
            r = cluster.run(["sbatch", "--parsable", "--wrap", "sleep 300",
                             "-o", str(cluster.root / "sleep.out")], timeout=20)
            assert r.returncode == 0, r.stderr
            end = time.monotonic() + 20
            while time.monotonic() < end and not any(
                    j["JobState"] == "RUNNING" for j in cluster.jobs()):
                time.sleep(0.3)
            assert any(j["JobState"] == "RUNNING" for j in cluster.jobs())
            t0 = time.monotonic()
            with pytest.raises(TimeoutError):
                cluster.run(["sh", "-c", "sleep 300 & sleep 300"], timeout=1)
            assert time.monotonic() - t0 < 5
            raise RuntimeError("boom")
        finally:
            leftovers = cluster.stop()
    assert leftovers == []
    assert marked_pids(str(cluster.root)) == []
    assert not (ETC_CONF.exists() and str(cluster.root) in ETC_CONF.read_text())
    cluster.cleanup()
