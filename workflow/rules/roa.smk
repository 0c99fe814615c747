# The region of attraction (config.yaml roa, docs/roa.md, pipeline/roa.py): seeded starts
# over a box, each run through the batched simulator; one job per dataset. The functions
# this rule calls are in common.smk.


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
        figure=report(
            f"{PROCESSED}/{{dataset}}/figures/roa.png",
            caption="../report/figures/roa.rst",
            category="Figures",
            subcategory="{dataset}",
        ),
    log:
        f"{LOGS}/{{dataset}}/roa.log",
    conda:
        "../envs/pipeline.yaml"
    threads: 2
    resources:
        mem_mb=3000,
        runtime=roa_runtime,
    params:
        code=code("roa"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        cases=lambda wc: roa_cases_json(wc.dataset),
        options=lambda wc: roa_json(wc.dataset),
    message:
        "roa {wildcards}"
    shell:
        "python -m pipeline --log {log:q} roa --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --cases {params.cases:q} --options {params.options:q} "
        "--threads {threads} --out {output.table:q} --figure {output.figure:q}"
