# The report's first page (pipeline/answer.py): included by workflow/report/workflow.rst.


rule answer:
    """Each closed-loop case against TTC per dataset: tracking, mount displacement,
    saturation, region of attraction, the claims' verdicts, the sweeps' summaries."""
    input:
        metrics=[f"{PROCESSED}/{ds}/metrics/metrics.parquet" for ds in config["datasets"]],
        claims=[f"{PROCESSED}/{ds}/metrics/claims.parquet" for ds in config["datasets"]],
        sweeps=[
            t
            for ds in config["datasets"]
            for t in sweep_targets(ds)
            if t.endswith("metrics.parquet")
        ],
    output:
        f"{PROCESSED}/answer.rst",
    log:
        f"{LOGS}/answer.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code("answer"),
        datasets=" ".join(f"--dataset {ds} {PROCESSED}/{ds}" for ds in config["datasets"]),
    message:
        "answer"
    shell:
        "python -m pipeline --log {log:q} answer {params.datasets} --out {output:q}"
