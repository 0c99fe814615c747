rule recordings:
    """Rerun recording of one case: deforming hull, pose, thrust arrows, time series."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        shapes=f"{PROCESSED}/{{dataset}}/ingest/mode_shapes.parquet",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        sim=f"{PROCESSED}/{{dataset}}/sim/{{case}}.nc",
    output:
        f"{PROCESSED}/{{dataset}}/recordings/{{case}}.rrd",
    log:
        f"{LOGS}/{{dataset}}/recordings/{{case}}.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        code=code("recordings"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        options=lambda wc: json.dumps(
            dataset_config(config, wc.dataset).get("recordings", {}), sort_keys=True
        ),
    message:
        "recordings {wildcards}"
    shell:
        "python -m pipeline --log {log:q} recordings --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --sim {input.sim:q} --options {params.options:q} "
        "--out {output:q}"


ruleorder: recordings_comparison > recordings


rule recordings_comparison:
    """The cases of recordings.comparison side by side in one Rerun recording."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        shapes=f"{PROCESSED}/{{dataset}}/ingest/mode_shapes.parquet",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        sims=comparison_sims,
    output:
        f"{PROCESSED}/{{dataset}}/recordings/comparison.rrd",
    log:
        f"{LOGS}/{{dataset}}/recordings/comparison.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=3000,
        runtime=5,
    params:
        code=code("recordings-comparison"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        options=lambda wc: json.dumps(
            dataset_config(config, wc.dataset).get("recordings", {}), sort_keys=True
        ),
    message:
        "recordings_comparison {wildcards}"
    shell:
        "python -m pipeline --log {log:q} recordings-comparison --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --sim {input.sims:q} --options {params.options:q} "
        "--out {output:q}"
