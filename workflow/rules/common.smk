# Helpers shared by the stage rules: paths and input functions. No physics here.
import json
import sys
from pathlib import Path

from pipeline import SOURCE_HASH
from pipeline.config import check_finite, dataset_config
from pipeline.errors import ConfigError
from pipeline.plan import validate_plan
from pipeline.figures.stage import FIGURES
from pipeline.manifest import referenced_files
from pipeline.options import PathOptions
from pipeline.report import TABLES as REPORT_TABLES

FIGURE_FILES = list(FIGURES)

# snakemake.utils.validate lets NaN through every range (and YAML reads .nan, .inf and
# 1.0e+400 as numbers): refuse non-finite values before any rule sees them
check_finite(config, [str(f) for f in workflow.configfiles] or ["config.yaml"])
# every case and enabled sweep as its job will read it: a refusal now, naming the key,
# not in the job after ingest and fit (issue 26)
validate_plan(config)

PY = sys.executable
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


CODE = SOURCE_HASH  # a rule parameter: a code change reruns the stage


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
        raise ConfigError(f"run_cases of dataset {dataset!r} names unknown case(s) {unknown}; "
                          f"config.yaml cases has {sorted(cases)}", "config.yaml",
                          column=f"dataset_overrides.{dataset}.run_cases")
    return sorted(run)


def case_options(dataset, case):
    """JSON of one case's configuration: a change reruns that case only."""
    cases = dataset_config(config, dataset).get("cases", {})
    if case not in cases:
        raise ConfigError(f"no case {case!r} in config.yaml cases ({sorted(cases)})",
                          "config.yaml", column="cases")
    return json.dumps(cases[case], sort_keys=True)


def all_targets():
    out = []
    for ds in config["datasets"]:
        out += [f"{PROCESSED}/{ds}/ingest/{t}.parquet" for t in INGEST_TABLES]
        out.append(f"{PROCESSED}/{ds}/ingest/vehicle.json")
        out += [f"{PROCESSED}/{ds}/fit/{f}" for f in (
            "steady_coefficients.parquet", "aero_table.nc", "aero_fit_quality.parquet",
            "aero_fit_points.parquet", "modal_basis.nc")]
        out += [f"{PROCESSED}/{ds}/metrics/{f}" for f in (
            "metrics.parquet", "claims.parquet", "claims.md", "comparison.parquet",
            "ensembles.parquet")]
        out += [f"{PROCESSED}/{ds}/figures/{f}" for f in FIGURE_FILES]
        out += [f"{PROCESSED}/{ds}/report/{t}" for t in REPORT_TABLES]
        out += [f"{PROCESSED}/{ds}/recordings/{c}.rrd" for c in case_names(ds)]
        out += comparison_targets(ds)  # workflow/rules/recordings.smk
        out += sweep_targets(ds)  # workflow/rules/sweeps.smk
        out += roa_targets(ds)  # workflow/rules/roa.smk
        out += analysis_targets(ds)  # workflow/rules/analysis.smk
    # the datasets side by side: only when there are two to compare, so that running one
    # dataset alone (--config datasets=[name]) leaves compare/ as it is
    if len(config["datasets"]) > 1:
        out += [f"{PROCESSED}/compare/datasets.parquet", f"{PROCESSED}/compare/datasets.png"]
    return out
