rule warm_cache:
    """Compile the simulation once (numba's on-disk cache, keyed by the compiled code's
    sources), its progress logged function by function, before the parallel sim, ensemble,
    sweep and analysis jobs would each compile it."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
    output:
        f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    log:
        f"{LOGS}/{{dataset}}/warm_cache.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("warm-cache"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
    message:
        "warm_cache {wildcards}"
    shell:
        "python -m pipeline --log {log:q} warm-cache --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --out {output:q}"


rule sim:
    """One simulation case (config.yaml cases.<case>): plant, controller, observer."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        compiled=f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    output:
        f"{PROCESSED}/{{dataset}}/sim/{{case}}.nc",
    log:
        f"{LOGS}/{{dataset}}/sim/{{case}}.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=20,
    params:
        code=code("sim"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        options=lambda wc: case_options(wc.dataset, wc.case),
        output=json.dumps(config.get("sim_output", {}), sort_keys=True),
    message:
        "sim {wildcards}"
    shell:
        "python -m pipeline --log {log:q} sim --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --case {wildcards.case} --options {params.options:q} "
        "--output-options {params.output:q} --out {output:q}"
