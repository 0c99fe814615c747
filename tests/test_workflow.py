"""The Snakemake workflow on a tiny dataset in a temporary folder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from workflow_run import LONG, LONG_CASE, RUN_CASES, SMOKE_FILE, SMOKE_S, TINY, jobs

from conftest import REPO, make_tiny

SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def _snakemake(workdir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    return subprocess.run([SNAKEMAKE, "--snakefile", str(REPO / "Snakefile"),
                           "--directory",
                           str(workdir), "--cores", "1", *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture
def workdir(tmp_path):
    make_tiny(tmp_path / "data" / "raw" / "tiny")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"datasets": ["tiny"]}))
    return tmp_path


INGEST = [f"data/processed/tiny/ingest/{t}.parquet" for t in
          ("conditions", "coefficient_histories", "monitor_histories", "mode_shapes", "modes")]


@pytest.mark.slow
def test_ingest_rule_runs(workdir):
    r = _snakemake(workdir, *INGEST, "--configfile", str(workdir / "config.yaml"))
    assert r.returncode == 0, r.stderr[-3000:]
    h = pd.read_parquet(workdir / "data/processed/tiny/ingest/coefficient_histories.parquet")
    assert set(h.condition) == {"c0", "c1", "c2"}
    # one job per part: the aerodynamic tables, the structural tables, the vehicle
    assert (workdir / "logs/tiny/ingest_aero.log").read_text().count("wrote") == 3
    assert (workdir / "logs/tiny/ingest_structure.log").read_text().count("wrote") == 2
    again = _snakemake(workdir, *INGEST, "--configfile", str(workdir / "config.yaml"))
    assert "Nothing to be done" in again.stdout + again.stderr


@pytest.mark.slow
@pytest.mark.parametrize("cfg,key", [({"datasets": ["tiny"], "dataset": "x"}, "dataset"),
                                     ({"datasets": []}, "datasets")])
def test_bad_config_stops_with_key(workdir, cfg, key):
    (workdir / "config.yaml").write_text(yaml.safe_dump(cfg))
    r = _snakemake(workdir, "--configfile", str(workdir / "config.yaml"), "-n")
    assert r.returncode != 0
    assert key in r.stderr + r.stdout


@pytest.mark.slow
@pytest.mark.parametrize("text,key", [
    ("datasets: [tiny]\nfit:\n  steady: {tolerance: .nan}\n", "fit.steady.tolerance"),
    ("datasets: [tiny]\nrecordings: {exaggeration: 1.0e+400}\n", "recordings.exaggeration"),
])
def test_non_finite_config_stops_before_any_rule(workdir, text, key):
    """snakemake.utils.validate lets NaN through every range: common.smk refuses it, naming
    the file, the line and the key, and nothing runs (issue 16 §3)."""
    (workdir / "config.yaml").write_text(text)
    r = _snakemake(workdir, "--configfile", str(workdir / "config.yaml"))
    out = r.stderr + r.stdout
    assert r.returncode != 0
    line = 3 if "steady" in text else 2
    assert f"config.yaml, line {line}, column '{key}'" in out, out[-2000:]
    assert "is not a finite number" in out
    assert not (workdir / "data" / "processed").exists()


@pytest.mark.slow
def test_bad_dataset_fails_without_artifact(workdir):
    """A broken Fluent report fails the aerodynamic ingest, which writes none of its
    tables (not even a temporary file). The structural ingest is another job that does
    not read the report: whether Snakemake ran it before stopping depends on the job
    order, and if it did, its tables are complete."""
    (workdir / "data/raw/tiny/fluent/c1.out").write_text("oops\n")
    r = _snakemake(workdir, *INGEST, "--configfile", str(workdir / "config.yaml"))
    assert r.returncode != 0
    assert "c1.out" in r.stderr + r.stdout
    out = workdir / "data/processed/tiny/ingest"
    written = sorted(q.name for q in out.iterdir()) if out.is_dir() else []
    assert set(written) <= {"mode_shapes.parquet", "modes.parquet"}, written
    for q in written:
        pd.read_parquet(out / q)  # complete


def test_readme_rule_graph_matches_the_workflow(tmp_path):
    """The README's stage diagram is the workflow's own rule graph (no drift), also after a
    user adds a dataset to config.yaml (issue 26: the per-dataset analysis rules are drawn
    as one, the graph is drawn with the shipped datasets)."""
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    cfg["datasets"] = [*cfg["datasets"], "my_airship"]
    cfg.setdefault("dataset_overrides", {})["my_airship"] = {"fit": {"aero": {"method":
                                                                              "linear"}}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    r = subprocess.run([sys.executable, str(REPO / "scripts" / "readme_rulegraph.py"), "--check",
                        "--configfile", str(tmp_path / "config.yaml")],
                       capture_output=True, text=True, timeout=180, cwd=REPO)
    assert r.returncode == 0, r.stderr


def test_one_dataset_alone_leaves_the_comparison(workdir):
    """Issue 26: one dataset (as --config datasets=[one] gives) plans that dataset's jobs
    and no comparison, which would overwrite compare/ with a one-dataset table (two
    datasets plan it: the README's rule graph, test above, has the compare rule)."""
    r = _snakemake(workdir, "-n", "--configfile", str(workdir / "config.yaml"))
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout + r.stderr
    assert "ingest_aero" in out and "rule compare" not in out and "\ncompare " not in out


def test_the_short_test_run_shortens_every_case_and_sweep():
    """.test/config.yaml (the short run the suite runs, tests/workflow_run.py) keeps every
    case and sweep of config.yaml short: one added to config.yaml without its entry there
    would run at full length in every test run."""
    cfg = yaml.safe_load((REPO / "config.yaml").read_text())
    smoke = yaml.safe_load((REPO / SMOKE_FILE).read_text())
    missing = sorted(set(cfg["cases"]) - set(smoke["cases"]))
    assert not missing, (f"cases {missing} of config.yaml: add `<case>: {{duration_s: "
                         f"{SMOKE_S}}}` under cases in {SMOKE_FILE}")
    missing = sorted(set(cfg.get("sweeps", {})) - set(smoke["sweeps"]))
    assert not missing, (f"sweeps {missing} of config.yaml: add `<sweep>: {{overrides: "
                         f"{{duration_s: {SMOKE_S}}}}}` under sweeps in {SMOKE_FILE}")
    for name, case in smoke["cases"].items():
        assert case["duration_s"] <= (LONG_CASE["duration_s"] if name == LONG else SMOKE_S)
    for name, sweep in smoke["sweeps"].items():
        assert sweep["overrides"]["duration_s"] <= 5.0, name
    cases = {**cfg["cases"], **smoke["cases"]}
    for ds, run_cases in RUN_CASES.items():
        assert ds in cfg["datasets"] and set(run_cases) <= set(cases), (ds, run_cases)


def test_the_short_test_run_plans_its_cases():
    """`snakemake -n --configfile .test/config.yaml` (the suite's run, planned): the
    simulations of each dataset are its run_cases, the tiny sweep is two chunks, every
    stage of the workflow has a job, and the log is quiet."""
    r = subprocess.run([SNAKEMAKE, "-n", "--forceall", "--configfile", SMOKE_FILE], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    # workflow/profiles/default applies without --profile, and its job headers are one line
    # each, without the file lists (up to 10,347 characters a job without it)
    assert "workflow specific profile profiles/default" in out  # (the link to workflow/profiles)
    longest = max(out.splitlines(), key=len)
    assert len(longest) < 1000, longest[:300]
    planned = jobs(out)
    sims = {(dict(wc)["dataset"], dict(wc)["case"]) for rule, wc in planned if rule == "sim"}
    assert sims == {(d, c) for d, cs in RUN_CASES.items() for c in cs}
    tiny = {dict(wc)["chunk"] for rule, wc in planned
            if rule == "sweep_chunk" and dict(wc)["sweep"] == TINY}
    assert tiny == {"0", "1"}
    assert {rule for rule, _ in planned} >= {
        "ingest_vehicle", "ingest_aero", "ingest_structure", "fit_aero", "fit_modal",
        "warm_cache", "sim", "ensembles", "metrics", "figures", "report_tables",
        "recordings", "sweep_chunk", "sweep_gather", "roa", "analysis_reference",
        "analysis_skyship_b", "analysis_report", "compare"}
