# Helpers shared by the stage rules: paths, parameters and input functions (every function
# of the workflow lives here: the rule files hold rules only). No physics here.
import json
import math
import os
import shlex
import sys
from pathlib import Path

from pipeline.analysis.figures import FIGURES as ANALYSIS_FIGURES
from pipeline.code_hash import command_code_hash
from pipeline.config import check_finite, dataset_config
from pipeline.ensembles import claim_cases
from pipeline.errors import ConfigError
from pipeline.figures.stage import FIGURES
from pipeline.manifest import referenced_files
from pipeline.options import CaseOptions, PathOptions
from pipeline.plan import validate_plan
from pipeline.report import TABLES as REPORT_TABLES
from pipeline.roa import roa_cases, roa_options
from pipeline.sweeps import enabled_sweeps, n_chunks, resolve

FIGURE_FILES = list(FIGURES)

# snakemake.utils.validate lets NaN through every range (and YAML reads .nan, .inf and
# 1.0e+400 as numbers): refuse non-finite values before any rule sees them
check_finite(config, [str(f) for f in workflow.configfiles] or ["config.yaml"])
# every case and enabled sweep as its job will read it: a refusal now, naming the key,
# not in the job after ingest and fit (issue 26)
validate_plan(config)

# The rules run `python -m pipeline ...`: this environment's interpreter first on the jobs'
# PATH (Snakemake started from .venv/bin without activating it). Under --sdm conda the
# activated environment (workflow/envs/pipeline.yaml) comes before it.
_BIN = str(Path(sys.executable).parent)
_PATH = os.environ.get("PATH", os.defpath)
if _PATH.split(os.pathsep)[0] != _BIN:
    os.environ.update(PATH=os.pathsep.join([_BIN, _PATH]))
FOLDERS = PathOptions.from_config(config)  # the defaults are pipeline.options's, not the schema's
RAW = FOLDERS.raw_root
PROCESSED = FOLDERS.processed_root
LOGS = FOLDERS.log_root
AERO_TABLES = ["conditions", "coefficient_histories", "monitor_histories"]
STRUCTURE_TABLES = ["mode_shapes", "modes"]
INGEST_TABLES = AERO_TABLES + STRUCTURE_TABLES


wildcard_constraints:
    dataset=r"[A-Za-z0-9_.-]+",
    case=r"[A-Za-z0-9_]+",


def code(command):
    """The hash of the code `python -m pipeline <command>` runs (pipeline/code_hash.py), a
    parameter of the rules that run it: an edit reruns the stages that run the edited
    modules only."""
    return command_code_hash(command)


def stage_dir(stage):
    """Params function: the dataset's folder of a stage under the processed root."""
    return lambda wc: f"{PROCESSED}/{wc.dataset}/{stage}"


def raw_dir(wc):
    """Params function: the dataset's raw folder."""
    return f"{RAW}/{wc.dataset}"


def sim_files(wc):
    """Input function: the dataset's simulated cases."""
    return [f"{PROCESSED}/{wc.dataset}/sim/{c}.nc" for c in case_names(wc.dataset)]


def dataset_files(part):
    """Input function: the raw files one ingest part reads (aero: the Fluent reports and
    monitor files; structure: the Mechanical exports), from the dataset's manifest, so a
    change to a raw file reruns the ingest of its part only. A manifest that cannot be
    read gives every file of the folder (the job then names the problem)."""

    def files(wildcards):
        return referenced_files(Path(RAW) / wildcards.dataset, part)

    return files


def fit_options(dataset, *sections):
    """JSON of the named fit sections as they apply to one dataset (a rule's params:
    a change reruns exactly the rules that use it)."""
    fit = dataset_config(config, dataset).get("fit", {})
    return json.dumps({s: fit.get(s, {}) for s in sections}, sort_keys=True)


def case_names(dataset):
    """The dataset's cases: every key of cases, or those named in run_cases."""
    cfg = dataset_config(config, dataset)
    cases = cfg.get("cases", {})
    run = cfg.get("run_cases")
    if run is None:
        return sorted(cases)
    unknown = sorted(set(run) - set(cases))
    if unknown:
        raise ConfigError(
            f"run_cases of dataset {dataset!r} names unknown case(s) {unknown}; "
            f"config.yaml cases has {sorted(cases)}",
            "config.yaml",
            column=f"dataset_overrides.{dataset}.run_cases",
        )
    return sorted(run)


def case_options(dataset, case):
    """JSON of one case's configuration: a change reruns that case only."""
    cases = dataset_config(config, dataset).get("cases", {})
    if case not in cases:
        raise ConfigError(
            f"no case {case!r} in config.yaml cases ({sorted(cases)})",
            "config.yaml",
            column="cases",
        )
    return json.dumps(cases[case], sort_keys=True)


def all_targets():
    out = []
    for ds in config["datasets"]:
        out += [f"{PROCESSED}/{ds}/ingest/{t}.parquet" for t in INGEST_TABLES]
        out.append(f"{PROCESSED}/{ds}/ingest/vehicle.json")
        out += [
            f"{PROCESSED}/{ds}/fit/{f}"
            for f in (
                "steady_coefficients.parquet",
                "aero_table.nc",
                "aero_fit_quality.parquet",
                "aero_fit_points.parquet",
                "modal_basis.nc",
            )
        ]
        out += [
            f"{PROCESSED}/{ds}/metrics/{f}"
            for f in (
                "metrics.parquet",
                "claims.parquet",
                "claims.md",
                "comparison.parquet",
                "ensembles.parquet",
            )
        ]
        out += [f"{PROCESSED}/{ds}/figures/{f}" for f in FIGURE_FILES]
        out += [f"{PROCESSED}/{ds}/report/{t}" for t in REPORT_TABLES]
        out += [f"{PROCESSED}/{ds}/recordings/{c}.rrd" for c in case_names(ds)]
        out += comparison_targets(ds)
        out += sweep_targets(ds)
        out += roa_targets(ds)
        out += analysis_targets(ds)
    # the datasets side by side: only when there are two to compare, so that running one
    # dataset alone (--config datasets=[name]) leaves compare/ as it is
    if len(config["datasets"]) > 1:
        out += [f"{PROCESSED}/compare/datasets.parquet", f"{PROCESSED}/compare/datasets.png"]
    out.append(f"{PROCESSED}/answer.rst")  # the report's first page (workflow/rules/answer.smk)
    return out


# --- metrics and ensembles (workflow/rules/metrics.smk) ---------------------------------


def claims_json(dataset):
    """config.yaml's claims section for a dataset, as JSON (a change reruns both rules)."""
    return json.dumps(dataset_config(config, dataset).get("claims", {}), sort_keys=True)


def claim_cases_json(dataset):
    """The dataset's cases that the claims name, as JSON: a change to another case does
    not rerun the ensembles."""
    cases = dataset_config(config, dataset).get("cases", {})
    run = set(case_names(dataset))
    return json.dumps(claim_cases({c: o for c, o in cases.items() if c in run}), sort_keys=True)


# --- sweeps (workflow/rules/sweeps.smk) -------------------------------------------------


def sweep_spec(dataset, sweep):
    return resolve(dataset_config(config, dataset), sweep)


def sweep_json(dataset, sweep):
    """The resolved sweep (every option, its base cases) as JSON (a parameter of its rules; a
    change reruns its chunks)."""
    return json.dumps(sweep_spec(dataset, sweep), sort_keys=True)


def sweep_names(dataset):
    return enabled_sweeps(dataset_config(config, dataset), dataset)


def sweep_chunk_files(dataset, sweep):
    n = n_chunks(sweep_spec(dataset, sweep))
    return [f"{PROCESSED}/{dataset}/sweeps/{sweep}/chunks/{k}.parquet" for k in range(n)]


def sweep_targets(dataset):
    return [
        f"{PROCESSED}/{dataset}/sweeps/{s}/{f}"
        for s in sweep_names(dataset)
        for f in ("metrics.parquet", "summary.png")
    ]


def chunk_work(wc):
    """Simulated case-seconds in one chunk (for the resource estimates)."""
    spec = sweep_spec(wc.dataset, wc.sweep)
    dur = float(spec["overrides"].get("duration_s", CaseOptions.duration_s))
    return int(spec["chunk_size"]) * dur


def chunk_mem_mb(wc):
    """About 1 GB for the process and the shared aerodynamic table, 2 MB per case (its
    wind series)."""
    return 1500 + 2 * int(sweep_spec(wc.dataset, wc.sweep)["chunk_size"])


def chunk_runtime(wc):
    """Minutes: about 100 us per simulated second and case, compile included, five times
    that and 10 minutes."""
    return 10 + math.ceil(chunk_work(wc) * 1e-4 / 60 * 5)


# --- region of attraction (workflow/rules/roa.smk) ---------------------------------------


def roa_cases_json(dataset):
    """The dataset's cases the region of attraction evaluates, as JSON (a change to one of
    them, or to which are chosen, reruns the stage)."""
    return json.dumps(roa_cases(dataset_config(config, dataset), dataset), sort_keys=True)


def roa_json(dataset):
    """config.yaml's roa section for a dataset, as JSON."""
    return json.dumps(dataset_config(config, dataset).get("roa", {}), sort_keys=True)


def roa_runs(dataset):
    """The stage runs on the dataset: enabled, and some case to evaluate."""
    return bool(roa_cases(dataset_config(config, dataset), dataset))


def roa_files(dataset):
    """metrics/roa.parquet when the stage runs on the dataset, else nothing."""
    return [f"{PROCESSED}/{dataset}/metrics/roa.parquet"] if roa_runs(dataset) else []


def roa_flags(wc):
    """Params function: the metrics stage's --roa arguments (none without the stage)."""
    return " ".join(f"--roa {shlex.quote(f)}" for f in roa_files(wc.dataset))


def roa_targets(dataset):
    if not roa_runs(dataset):
        return []
    return [f"{PROCESSED}/{dataset}/metrics/roa.parquet", f"{PROCESSED}/{dataset}/figures/roa.png"]


def roa_work(wc):
    """Simulated start-seconds of the dataset's region of attraction (for the estimates)."""
    cfg = dataset_config(config, wc.dataset)
    o = roa_options(cfg.get("roa"))
    return sum(o.starts_of(c) for c in roa_cases(cfg, wc.dataset)) * o.duration_s


def roa_runtime(wc):
    """Minutes: measured 1.9 ms of wall time per simulated start-second on 2 cores shared
    with other jobs (reference: 208 starts x 300 s in 117 s; docs/benchmarks.md); three
    times that, and 10 minutes for the setup."""
    return 10 + math.ceil(roa_work(wc) * 1.9e-3 * 3 / 60)


# --- linear analysis (workflow/rules/analysis.smk) --------------------------------------


def analysis_json(dataset):
    """config.yaml's analysis section for a dataset, as JSON (a change reruns its rules)."""
    return json.dumps(dataset_config(config, dataset).get("analysis", {}), sort_keys=True)


def analysis_cases_json(dataset):
    """The dataset's cases (run_cases) with their options, as JSON."""
    cases = dataset_config(config, dataset).get("cases", {})
    return json.dumps({c: cases[c] for c in case_names(dataset)}, sort_keys=True)


def analysis_files(dataset):
    return [f"{PROCESSED}/{dataset}/analysis/{c}.nc" for c in case_names(dataset)]


def open_loop_cases_json(wc):
    """The dataset's open-loop cases (run_cases), as JSON: only they change its rigid modes."""
    cases = dataset_config(config, wc.dataset).get("cases", {})
    return json.dumps(
        {c: cases[c] for c in case_names(wc.dataset) if cases[c].get("controller") == "open_loop"},
        sort_keys=True,
    )


def analysis_targets(dataset):
    """The analysis artifacts of a dataset (none when it has no cases)."""
    if not case_names(dataset):
        return []
    return [
        *analysis_files(dataset),
        f"{PROCESSED}/{dataset}/analysis/predictions.parquet",
        f"{PROCESSED}/{dataset}/analysis/rigid_modes.parquet",
        f"{PROCESSED}/{dataset}/analysis/aeroelastic.parquet",
        f"{PROCESSED}/{dataset}/report/predictions.html",
        *[f"{PROCESSED}/{dataset}/figures/{f}" for f in ANALYSIS_FIGURES],
    ]


def comparison_sims(wildcards):
    """sim/<case>.nc of the dataset's recordings.comparison, each checked to be a case the
    dataset runs (pipeline.recordings.stage.comparison_of names any that is not)."""
    from pipeline.recordings.stage import comparison_of

    cases = comparison_of(dataset_config(config, wildcards.dataset), wildcards.dataset)
    return [f"{PROCESSED}/{wildcards.dataset}/sim/{c}.nc" for c in cases]


def comparison_targets(dataset):
    """recordings/comparison.rrd, unless the dataset's recordings.comparison is empty."""
    from pipeline.recordings.stage import comparison_of

    if not comparison_of(dataset_config(config, dataset), dataset):
        return []
    return [f"{PROCESSED}/{dataset}/recordings/comparison.rrd"]
