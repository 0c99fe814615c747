"""One run of the README's run command, shared by the workflow's integration tests.

The README's run command (``snakemake --cores 2`` then ``snakemake --report
data/processed/report.html``, from the repository's root) runs once per test session on
a copy of the repository (its workflow, configuration, shipped datasets and docs; the
package is the one installed in this environment, as after the README's install step),
with the workflow's short test run ``.test/config.yaml`` as ``--configfile`` (merged over
config.yaml):

- every case and sweep shortened to SMOKE_S of simulated time, each dataset running a few
  of its cases (RUN_CASES: the open loop, the PD laws, the LQR, the guided LQR from rest;
  every rule still runs, and every figure, claim and key analysis case has its cases);
- a case added that fails numerically (FAILING_CASE: an observer whose explicit update is
  unstable): the workflow must still complete, with that case flagged;
- the region of attraction shortened the same way (ROA_SMOKE);
- a long case (LONG) in skyship_b, in the middle of which the whole workflow is
  SIGKILLed (its process group), then resumed as a user would (``--unlock`` when Snakemake
  reports its stale lock, then the same command);
- a tiny sweep in two chunks (TINY_SWEEP), which the SLURM profile runs again
  (tests/test_slurm.py).

The tests read the finished tree (tests/test_readme_run.py, test_interruption.py,
test_sweeps.py, test_slurm.py); those that change it work on a copy. They share the xdist
group ``workflow`` (one worker runs them in turn while the other runs the unit tests).
Every Snakemake process runs in its own session and is SIGKILLed as a group at a hard
wall-clock deadline, so a hang cannot stall the suite.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from conftest import REPO

BIN = Path(sys.executable).parent
SNAKEMAKE = str(BIN / "snakemake")
GUARD_S = 900.0
"""Hard wall-clock guard of the whole shared run (every Snakemake call in it)."""
CALL_GUARD_S = 300.0
"""Hard wall-clock guard of one later Snakemake call (a dry run, a touch)."""
SMOKE_FILE = ".test/config.yaml"
"""The run's --configfile (relative to the repository), merged over config.yaml: the
workflow's short test run (its comments say what is in it)."""
SMOKE = yaml.safe_load((REPO / SMOKE_FILE).read_text())
SMOKE_S = 4.0
"""Simulated seconds of every case and sweep (but LONG and TINY) in the short run."""
FAILING_CASE = "unstable_observer"
LONG = "long"
# 100 RK4 steps per sample: the compiled loop runs 160 s of this case in a few seconds,
# long enough for the kill to land inside the loop (KILL_AFTER_S after its first log line)
LONG_CASE = SMOKE["cases"][LONG]
KILL_AFTER_S = 2.0
KILLED_DATASET = "skyship_b"
RUN_CASES = {d: o["run_cases"] for d, o in SMOKE["dataset_overrides"].items()}
ROA_SMOKE = SMOKE["roa"]
TINY = "tiny"
TINY_SWEEP = SMOKE["sweeps"][TINY]
"""2 bases x 2 gust amplitudes = 4 cases of 5 s, in two chunks (3 + 1)."""
TINY_TABLE = f"data/processed/reference/sweeps/{TINY}/metrics.parquet"
IGNORE = shutil.ignore_patterns(".venv", ".git", ".snakemake", "logs", "processed",
                                "__pycache__", "pipeline", "*.egg-info", ".pytest_cache",
                                ".ruff_cache", ".hypothesis")
JOB = re.compile(r"^(?:local)?rule (\w+):\s*$")
WILDCARDS = re.compile(r"^\s+wildcards: (.*)$")
MESSAGE = re.compile(r"^Job \d+: (\w+)(?: (\w+=[^,\s]*(?:,\w+=[^,\s]*)*))?\s*$")
"""A job's header line: the rule's message, its name and wildcards (workflow/rules/*.smk
``message: "<rule> {wildcards}"``, Snakemake writes them ``k=v,k=v``)."""


def env() -> dict:
    return dict(os.environ, PATH=f"{BIN}:{os.environ['PATH']}")


def run(cmd: list[str], cwd: Path, timeout: float = CALL_GUARD_S) -> tuple[int, str]:
    """Run a command in its own session; SIGKILL its process group at the deadline
    (then AssertionError)."""
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, env=env(), start_new_session=True)
    try:
        out, _ = p.communicate(timeout=max(1.0, timeout))
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        raise AssertionError(f"{' '.join(cmd)} exceeded its {timeout:.0f} s guard:\n"
                             f"{out[-3000:]}") from None
    return p.returncode, out


def jobs(output: str) -> set[tuple[str, tuple[tuple[str, str], ...]]]:
    """(rule, sorted wildcards) of every job a Snakemake run or dry run lists: from its
    message line (``Job 12: sim case=ttc,dataset=reference``), or from the ``rule`` and
    ``wildcards`` lines of a rule without a message."""
    found, rule, wc = set(), None, ()
    for line in output.splitlines():
        msg = MESSAGE.match(line)
        if msg:
            if rule is not None:
                found.add((rule, wc))
            rule, wc = None, ()
            kv = msg.group(2).split(",") if msg.group(2) else []
            found.add((msg.group(1), tuple(sorted(tuple(x.split("=", 1)) for x in kv))))
            continue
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


def source_hash() -> str:
    """The package's source hash now (any edit of the package changes it; the rules' code
    parameters hash the part each runs), from a fresh process."""
    return subprocess.run([sys.executable, "-c", "import pipeline; print(pipeline.SOURCE_HASH)"],
                          capture_output=True, text=True, check=True, cwd=REPO).stdout.strip()


def merged(base: dict, over: dict) -> dict:
    """``over`` merged into ``base`` as Snakemake merges a --configfile (nested mappings
    merged, anything else replaced)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else v
    return out


def rerun_as_a_user(cmd: list[str], cwd: Path, deadline: float) -> tuple[int, str, list[str]]:
    """Rerun after a kill as Snakemake's messages tell a user to: ``--unlock`` when the
    stale lock is reported, ``--rerun-incomplete`` when it lists incomplete files."""
    extra: list[str] = []
    steps: list[str] = []
    outs = []
    rc = 1
    for _ in range(3):
        rc, out = run([*cmd, *extra], cwd, deadline - time.monotonic())
        outs.append(out)
        if rc == 0:
            break
        if "cannot be locked" in out:
            steps.append("--unlock")
            rc_u, out_u = run([*cmd, "--unlock"], cwd, deadline - time.monotonic())
            assert rc_u == 0, out_u[-3000:]
        elif "IncompleteFilesException" in out and "--rerun-incomplete" not in extra:
            steps.append("--rerun-incomplete")
            extra.append("--rerun-incomplete")
        else:
            break
    return rc, "\n".join(outs), steps


@dataclass
class Killed:
    """The tree when the workflow was SIGKILLed in the middle of the long case."""

    returncode: int
    sim_log: str
    sim_files: list[str]   # the killed dataset's sim/ folder, hidden files left out
    sim_logs: dict[str, str]  # their cases' logs
    metrics_existed: bool
    output: str


@dataclass
class WorkflowRun:
    repo: Path
    config: dict           # config.yaml with the override merged in, as Snakemake sees it
    code: str              # the package's source hash when the run started
    killed: Killed
    resume_rc: int
    resume_output: str
    resume_steps: list[str]
    report_rc: int
    report_output: str
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def command(self) -> list[str]:
        return [SNAKEMAKE, "--cores", "2", "--configfile", SMOKE_FILE]

    def processed(self, dataset: str) -> Path:
        return self.repo / "data" / "processed" / dataset


def run_workflow(tmp: Path) -> WorkflowRun:
    """The shared run (module docstring) in ``tmp``."""
    t0 = time.monotonic()
    deadline = t0 + GUARD_S
    repo = tmp / "repo"
    shutil.copytree(REPO, repo, ignore=IGNORE)
    assert not (repo / "pipeline").exists() and (repo / "Snakefile").is_file()
    cfg = yaml.safe_load((repo / "config.yaml").read_text())
    wf = WorkflowRun(repo=repo, config=merged(cfg, SMOKE), code=source_hash(),
                     killed=None, resume_rc=-1, resume_output="", resume_steps=[],
                     report_rc=-1, report_output="")
    cmd = wf.command
    proc = wf.processed(KILLED_DATASET)
    sim_log = repo / "logs" / KILLED_DATASET / "sim" / f"{LONG}.log"

    p = subprocess.Popen(cmd, cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, env=env(), start_new_session=True)
    try:
        while not (sim_log.is_file() and f"case {LONG}:" in sim_log.read_text()):
            if p.poll() is not None:
                raise AssertionError("the workflow ended before the long case started:\n"
                                     + p.stdout.read()[-3000:])
            if time.monotonic() > deadline:
                raise AssertionError("the long case never started")
            time.sleep(0.1)
        time.sleep(KILL_AFTER_S)  # inside the case: plant set-up and the time loop
        if p.poll() is not None:
            raise AssertionError("the workflow finished before it could be interrupted")
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
    files = sorted(q.name for q in (proc / "sim").iterdir() if not q.name.startswith("."))
    logs = {}
    for name in files:
        lg = repo / "logs" / KILLED_DATASET / "sim" / f"{Path(name).stem}.log"
        logs[name] = lg.read_text() if lg.is_file() else ""
    wf.killed = Killed(returncode=p.returncode, sim_log=sim_log.read_text(), sim_files=files,
                       sim_logs=logs,
                       metrics_existed=(proc / "metrics" / "metrics.parquet").exists(),
                       output=out)
    wf.seconds["until the kill"] = time.monotonic() - t0

    t1 = time.monotonic()
    wf.resume_rc, wf.resume_output, wf.resume_steps = rerun_as_a_user(cmd, repo, deadline)
    wf.seconds["resumed run"] = time.monotonic() - t1
    if wf.resume_rc == 0:
        t1 = time.monotonic()
        wf.report_rc, wf.report_output = run(
            [SNAKEMAKE, "--report", "data/processed/report.html", "--configfile", SMOKE_FILE],
            repo, deadline - time.monotonic())
        wf.seconds["report"] = time.monotonic() - t1
    wf.seconds["all"] = time.monotonic() - t0
    return wf


def copy_tree(src: Path, dst: Path, *drop: str) -> Path:
    """A copy that keeps modification times and Snakemake's metadata (so finished outputs
    count as up to date in the copy), without the folders ``drop`` (relative paths), nor
    Snakemake's locks, incomplete markers and logs."""
    dropped = {(src / d).resolve() for d in drop}

    def ignore(folder, names):
        skip = {"locks", "incomplete", "slurm_logs", "log"} if folder.endswith(".snakemake") \
            else set()
        return skip | {n for n in names if (Path(folder) / n).resolve() in dropped}

    shutil.copytree(src, dst, symlinks=True, ignore=ignore)
    return dst
