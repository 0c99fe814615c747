# Metrics of the simulated cases, the chaos probe and ensembles of the claim cases, and the
# paper's claims (pipeline/metrics.py, pipeline/ensembles.py, pipeline/claims.py).
import shlex

from pipeline.ensembles import claim_cases


def claims_json(dataset):
    """config.yaml's claims section for a dataset, as JSON (a change reruns both rules)."""
    return json.dumps(dataset_config(config, dataset).get("claims", {}), sort_keys=True)


def claim_cases_json(dataset):
    """The dataset's cases that the claims name, as JSON: a change to another case does
    not rerun the ensembles."""
    cases = dataset_config(config, dataset).get("cases", {})
    run = set(case_names(dataset))
    return json.dumps(claim_cases({c: o for c, o in cases.items() if c in run}),
                      sort_keys=True)


rule ensembles:
    """Chaos probe of the claim cases (start moved by 1 um / 1 urad) and ensembles of
    perturbed starts of the chaotic ones, batched (pipeline.sim.batch)."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        compiled=f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    output:
        f"{PROCESSED}/{{dataset}}/metrics/ensembles.parquet",
    log:
        f"{LOGS}/{{dataset}}/ensembles.log",
    params:
        code=CODE,
        cases=lambda wc: claim_cases_json(wc.dataset),
        claims=lambda wc: claims_json(wc.dataset),
    threads: 2
    resources:
        mem_mb=3000,
        runtime=30,
    shell:
        '"{PY}" -m pipeline --log {log:q} ensembles '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --cases {params.cases:q} "
        "--options {params.claims:q} --threads {threads} --out {output:q}"


rule metrics:
    """Metrics of every case (with its region of attraction's tracked fraction when the roa
    stage runs), the paper's claims judged on this dataset."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        ensembles=f"{PROCESSED}/{{dataset}}/metrics/ensembles.parquet",
        roa=lambda wc: roa_files(wc.dataset),  # workflow/rules/roa.smk
        sims=lambda wc: [f"{PROCESSED}/{wc.dataset}/sim/{c}.nc" for c in case_names(wc.dataset)],
    output:
        metrics=f"{PROCESSED}/{{dataset}}/metrics/metrics.parquet",
        claims=f"{PROCESSED}/{{dataset}}/metrics/claims.parquet",
        claims_md=f"{PROCESSED}/{{dataset}}/metrics/claims.md",
        comparison=f"{PROCESSED}/{{dataset}}/metrics/comparison.parquet",
    log:
        f"{LOGS}/{{dataset}}/metrics.log",
    params:
        code=CODE,
        raw=lambda wc: f"{RAW}/{wc.dataset}",
        claims=lambda wc: claims_json(wc.dataset),
        roa=lambda wc: " ".join(f"--roa {shlex.quote(f)}" for f in roa_files(wc.dataset)),
    resources:
        mem_mb=4000,
        runtime=10,
    shell:
        '"{PY}" -m pipeline --log {log:q} metrics --dataset-dir {params.raw:q} '
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --sim {input.sims:q} "
        "--ensembles {input.ensembles:q} --options {params.claims:q} {params.roa} "
        "--out-dir {PROCESSED}/{wildcards.dataset}/metrics"
