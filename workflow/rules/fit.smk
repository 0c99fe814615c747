rule fit_aero:
    """Steady coefficients from the FSI histories, the aerodynamic table, its cross-validation.
    The raw folder is a parameter, not an input: it only names a Fluent report in a message."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        histories=f"{PROCESSED}/{{dataset}}/ingest/coefficient_histories.parquet",
        conditions=f"{PROCESSED}/{{dataset}}/ingest/conditions.parquet",
    output:
        steady=f"{PROCESSED}/{{dataset}}/fit/steady_coefficients.parquet",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        quality=f"{PROCESSED}/{{dataset}}/fit/aero_fit_quality.parquet",
        points=f"{PROCESSED}/{{dataset}}/fit/aero_fit_points.parquet",
    log:
        f"{LOGS}/{{dataset}}/fit_aero.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("fit-aero"),
        raw=raw_dir,
        ingest=stage_dir("ingest"),
        out=stage_dir("fit"),
        options=lambda wc: fit_options(wc.dataset, "steady", "aero"),
    message:
        "fit_aero {wildcards}"
    shell:
        "python -m pipeline --log {log:q} fit-aero --ingest-dir {params.ingest:q} "
        "--out-dir {params.out:q} --dataset-dir {params.raw:q} --options {params.options:q}"


rule fit_modal:
    """Reduced modal basis: shapes at mounts and stations, generalised matrices, allocation."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        shapes=f"{PROCESSED}/{{dataset}}/ingest/mode_shapes.parquet",
        modes=f"{PROCESSED}/{{dataset}}/ingest/modes.parquet",
    output:
        f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
    log:
        f"{LOGS}/{{dataset}}/fit_modal.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("fit-modal"),
        ingest=stage_dir("ingest"),
        out=stage_dir("fit"),
        options=lambda wc: fit_options(wc.dataset, "modal_basis"),
    message:
        "fit_modal {wildcards}"
    shell:
        "python -m pipeline --log {log:q} fit-modal --ingest-dir {params.ingest:q} "
        "--out-dir {params.out:q} --options {params.options:q}"
