rule ingest:
    """Parse the dataset's Fluent and Mechanical exports into tidy SI Parquet tables, and the
    vehicle (mass, inertia, propellers, limits, atmosphere) once, in SI, into vehicle.json."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        files=dataset_files,
    output:
        [f"{PROCESSED}/{{dataset}}/ingest/{t}.parquet" for t in INGEST_TABLES],
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
    log:
        f"{LOGS}/{{dataset}}/ingest.log",
    params:
        code=CODE,
        raw=lambda wc: f"{RAW}/{wc.dataset}",
        out=lambda wc: f"{PROCESSED}/{wc.dataset}/ingest",
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        '"{PY}" -m pipeline --log {log:q} ingest --dataset-dir {params.raw:q} '
        "--out-dir {params.out:q}"
