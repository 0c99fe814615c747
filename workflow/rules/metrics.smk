# Metrics of the simulated cases and the paper's claims (pipeline/metrics.py).


rule metrics:
    """Metrics of every case, the paper's claims tested on this dataset."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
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
    resources:
        mem_mb=4000,
        runtime=10,
    shell:
        '"{PY}" -m pipeline --log {log:q} metrics --dataset-dir {params.raw:q} '
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --sim {input.sims:q} "
        "--out-dir {PROCESSED}/{wildcards.dataset}/metrics"
