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


ruleorder: recordings_comparison > recordings


def comparison_sims(wildcards):
    """sim/<case>.nc of the dataset's recordings.comparison, each checked to be a case the
    dataset runs (pipeline.recordings.stage.comparison_of names any that is not)."""
    from pipeline.recordings.stage import comparison_of

    cases = comparison_of(dataset_config(config, wildcards.dataset), wildcards.dataset)
    return [f"{PROCESSED}/{wildcards.dataset}/sim/{c}.nc" for c in cases]


def comparison_targets(dataset):
    """recordings/comparison.rrd, unless the dataset's recordings.comparison is empty."""
    from pipeline.recordings.stage import comparison_of

    if not comparison_of(dataset_config(config, dataset), dataset):
        return []
    return [f"{PROCESSED}/{dataset}/recordings/comparison.rrd"]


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
    params:
        code=CODE,
        options=lambda wc: json.dumps(dataset_config(config, wc.dataset).get("recordings", {}),
                                      sort_keys=True),
    resources:
        mem_mb=3000,
        runtime=5,
    shell:
        '"{PY}" -m pipeline --log {log:q} recordings-comparison '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --sim {input.sims:q} "
        "--options {params.options:q} --out {output:q}"
