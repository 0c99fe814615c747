# The region of attraction (config.yaml roa, docs/roa.md, pipeline/roa.py): seeded starts
# over a box, each run through the batched simulator; one job per dataset.
import math
import shlex

from pipeline.roa import roa_cases, roa_options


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


def roa_targets(dataset):
    if not roa_runs(dataset):
        return []
    return [f"{PROCESSED}/{dataset}/metrics/roa.parquet",
            f"{PROCESSED}/{dataset}/figures/roa.png"]


def _roa_work(wc):
    """Simulated start-seconds of the dataset's region of attraction (for the estimates)."""
    cfg = dataset_config(config, wc.dataset)
    o = roa_options(cfg.get("roa"))
    return sum(o.starts_of(c) for c in roa_cases(cfg, wc.dataset)) * o.duration_s


rule roa:
    """Region of attraction: each evaluated case from seeded starts over the box (Latin
    hypercube), batched; roa.parquet (one row per start) and roa.png."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        compiled=f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    output:
        table=f"{PROCESSED}/{{dataset}}/metrics/roa.parquet",
        figure=report(f"{PROCESSED}/{{dataset}}/figures/roa.png",
                      caption="../report/figures/roa.rst", category="Figures",
                      subcategory="{dataset}"),
    log:
        f"{LOGS}/{{dataset}}/roa.log",
    params:
        code=CODE,
        cases=lambda wc: roa_cases_json(wc.dataset),
        options=lambda wc: roa_json(wc.dataset),
    threads: 2
    resources:
        mem_mb=3000,
        # measured 1.9 ms of wall time per simulated start-second on 2 cores shared with
        # other jobs (reference: 208 starts x 300 s in 117 s; docs/benchmarks.md); three
        # times that, and 10 minutes for the setup
        runtime=lambda wc: 10 + math.ceil(_roa_work(wc) * 1.9e-3 * 3 / 60),
    shell:
        '"{PY}" -m pipeline --log {log:q} roa '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --cases {params.cases:q} "
        "--options {params.options:q} --threads {threads} "
        "--out {output.table:q} --figure {output.figure:q}"
