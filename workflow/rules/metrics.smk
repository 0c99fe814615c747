# Metrics of the simulated cases, the chaos probe and ensembles of the claim cases, and the
# paper's claims (pipeline/metrics.py, pipeline/ensembles.py, pipeline/claims.py). The
# functions these rules call are in common.smk.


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
    conda:
        "../envs/pipeline.yaml"
    threads: 2
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        code=code("ensembles"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        cases=lambda wc: claim_cases_json(wc.dataset),
        claims=lambda wc: claims_json(wc.dataset),
    message:
        "ensembles {wildcards}"
    shell:
        "python -m pipeline --log {log:q} ensembles --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --cases {params.cases:q} --options {params.claims:q} "
        "--threads {threads} --out {output:q}"


rule metrics:
    """Metrics of every case (with its region of attraction's tracked fraction when the roa
    stage runs), the paper's claims judged on this dataset."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        ensembles=f"{PROCESSED}/{{dataset}}/metrics/ensembles.parquet",
        roa=lambda wc: roa_files(wc.dataset),
        sims=sim_files,
    output:
        metrics=f"{PROCESSED}/{{dataset}}/metrics/metrics.parquet",
        claims=f"{PROCESSED}/{{dataset}}/metrics/claims.parquet",
        claims_md=f"{PROCESSED}/{{dataset}}/metrics/claims.md",
        comparison=f"{PROCESSED}/{{dataset}}/metrics/comparison.parquet",
    log:
        f"{LOGS}/{{dataset}}/metrics.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        code=code("metrics"),
        raw=raw_dir,
        fit=stage_dir("fit"),
        out=stage_dir("metrics"),
        claims=lambda wc: claims_json(wc.dataset),
        roa=roa_flags,
    message:
        "metrics {wildcards}"
    shell:
        "python -m pipeline --log {log:q} metrics --dataset-dir {params.raw:q} "
        "--fit-dir {params.fit:q} --sim {input.sims:q} --ensembles {input.ensembles:q} "
        "--options {params.claims:q} {params.roa} --out-dir {params.out:q}"
