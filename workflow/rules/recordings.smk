rule recordings:
    """Rerun recording of one case: deforming hull, pose, thrust arrows, time series."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        shapes=f"{PROCESSED}/{{dataset}}/ingest/mode_shapes.parquet",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        sim=f"{PROCESSED}/{{dataset}}/sim/{{case}}.nc",
    output:
        f"{PROCESSED}/{{dataset}}/recordings/{{case}}.rrd",
    log:
        f"{LOGS}/{{dataset}}/recordings/{{case}}.log",
    params:
        code=CODE,
        raw=lambda wc: f"{RAW}/{wc.dataset}",
        options=lambda wc: json.dumps(dataset_config(config, wc.dataset).get("recordings", {}),
                                      sort_keys=True),
    resources:
        mem_mb=2000,
        runtime=5,
    shell:
        '"{PY}" -m pipeline --log {log:q} recordings --dataset-dir {params.raw:q} '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --sim {input.sim:q} "
        "--options {params.options:q} --out {output:q}"
