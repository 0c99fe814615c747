"""The README's run command, tested (issue 14 §4).

The README's first command installs the package and runs, from the repository's
root, ``snakemake --cores 2`` then ``snakemake --report data/processed/report.html``.
This test runs those two commands on a copy of the repository (its workflow,
configuration, shipped datasets and docs; the package is the one installed in this
environment, as after the README's install step), with every case and sweep
shortened to a few seconds of simulated time through a config override (Snakemake's
``--configfile``, merged over config.yaml), and one case added that fails numerically
(an observer whose explicit update is unstable): the workflow must still complete,
with that case flagged. Then it checks that the report, every case's NetCDF,
recording and metrics row, the figures and the sweep tables exist.

A hard wall-clock guard kills the whole process group if it hangs.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from pipeline.config import dataset_config, load_config
from pipeline.figures.stage import FIGURES
from pipeline.sweeps import enabled_sweeps

from conftest import REPO

SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
SMOKE_S = 4.0
GUARD_S = 900
FAILING = {"controller": "sec", "observer_gain": 1000.0}
IGNORE = shutil.ignore_patterns(".venv", ".git", ".snakemake", "logs", "processed",
                                "__pycache__", "pipeline", "*.egg-info", ".pytest_cache",
                                ".ruff_cache", ".hypothesis")


def _run(cmd: list[str], cwd: Path, deadline: float) -> subprocess.CompletedProcess:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, env=env, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        pytest.fail(f"{' '.join(cmd)} exceeded the {GUARD_S} s guard:\n{out[-3000:]}")
    return subprocess.CompletedProcess(cmd, p.returncode, out, "")


def _override(cfg: dict) -> dict:
    """Every case and sweep shortened to SMOKE_S, and the failing case added."""
    cases = {name: {"duration_s": SMOKE_S} for name in cfg["cases"]}
    cases["unstable_observer"] = {**FAILING, "duration_s": SMOKE_S}
    sweeps = {name: {"overrides": {"duration_s": SMOKE_S}} for name in cfg.get("sweeps", {})}
    return {"cases": cases, "sweeps": sweeps}


def _warm_numba_cache(reference_processed) -> None:
    """Compile (or load) the simulation's compiled code once, in this process, into the
    numba cache the workflow's jobs share (NUMBA_CACHE_DIR is inherited): otherwise
    the first two parallel sim jobs would each compile it when this test runs first (the
    workflow's warm_cache job, the same function, then finds it loaded)."""
    from pipeline.sim.warm import warm

    from conftest import _load

    warm(*_load(reference_processed, "reference"))


@pytest.mark.slow
def test_the_readme_run_command_on_a_copy_of_the_repository(tmp_path, reference_processed):
    _warm_numba_cache(reference_processed)
    t0 = time.monotonic()
    deadline = t0 + GUARD_S
    repo = tmp_path / "repo"
    shutil.copytree(REPO, repo, ignore=IGNORE)
    assert not (repo / "pipeline").exists() and (repo / "Snakefile").is_file()
    cfg = load_config(repo / "config.yaml")
    (repo / "smoke.yaml").write_text(yaml.safe_dump(_override(cfg)))
    run = _run([SNAKEMAKE, "--cores", "2", "--configfile", "smoke.yaml"], repo, deadline)
    assert run.returncode == 0, run.stdout[-4000:]
    report = _run([SNAKEMAKE, "--report", "data/processed/report.html", "--configfile",
                   "smoke.yaml"], repo, deadline)
    assert report.returncode == 0, report.stdout[-4000:]
    elapsed = time.monotonic() - t0
    print(f"README run command on a copy, {SMOKE_S:g} s cases: {elapsed:.0f} s")

    html = repo / "data" / "processed" / "report.html"
    assert html.is_file() and html.stat().st_size > 100_000
    full = yaml.safe_load((repo / "config.yaml").read_text())
    for k, v in _override(full).items():
        for name, over in v.items():
            full.setdefault(k, {}).setdefault(name, {}).update(over)
    for ds in cfg["datasets"]:
        dcfg = dataset_config(full, ds)
        names = sorted(dcfg.get("run_cases") or dcfg["cases"])
        out = repo / "data" / "processed" / ds
        metrics = pd.read_parquet(out / "metrics" / "metrics.parquet").set_index("case")
        assert sorted(metrics.index) == names
        for c in names:
            assert (out / "sim" / f"{c}.nc").is_file(), c
            assert (out / "recordings" / f"{c}.rrd").stat().st_size > 0, c
        for f in FIGURES:
            assert (out / "figures" / f).stat().st_size > 0, f
        for s in enabled_sweeps(dcfg, ds):
            sw = pd.read_parquet(out / "sweeps" / s / "metrics.parquet")
            assert len(sw) > 0 and (out / "sweeps" / s / "summary.png").is_file()
        assert (out / "metrics" / "claims.md").is_file()
    # the failing case ran to its flagged stop; the rest of the run did not notice
    ref = pd.read_parquet(repo / "data/processed/reference/metrics/metrics.parquet")
    bad = ref.set_index("case").loc["unstable_observer"]
    assert not bad["completed"] and bad["status"].startswith("numerical failure")
    assert "Lambda Ts = 10" in bad["stop_reason"]
    assert (repo / "data" / "processed" / "compare" / "datasets.parquet").is_file()
