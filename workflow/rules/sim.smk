rule sim:
    """One simulation case (config.yaml cases.<case>): plant, controller, observer."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
    output:
        f"{PROCESSED}/{{dataset}}/sim/{{case}}.nc",
    log:
        f"{LOGS}/{{dataset}}/sim/{{case}}.log",
    params:
        code=CODE,
        options=lambda wc: case_options(wc.dataset, wc.case),
    resources:
        mem_mb=2000,
        runtime=20,
    shell:
        '"{PY}" -m pipeline --log {log:q} sim --ingest-dir {PROCESSED}/{wildcards.dataset}/ingest '
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --case {wildcards.case} "
        "--options {params.options:q} --out {output:q}"
