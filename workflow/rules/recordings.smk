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
    params:
        code=CODE,
        options=lambda wc: json.dumps(dataset_config(config, wc.dataset).get("recordings", {}),
                                      sort_keys=True),
    resources:
        mem_mb=2000,
        runtime=5,
    shell:
        '"{PY}" -m pipeline --log {log:q} recordings '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --sim {input.sim:q} "
        "--options {params.options:q} --out {output:q}"
