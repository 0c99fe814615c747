# Ingest, in three jobs per dataset (issue 16 §5): each reads the manifest and only the raw
# files of its part, so a changed Fluent report reruns the aerodynamic ingest and what
# reads it, never fit_modal; a changed Mechanical export the structural one.


rule ingest_vehicle:
    """The vehicle (mass, inertia, propellers, limits, atmosphere, mass model) from the
    manifest, once, in SI, into vehicle.json."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
    output:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
    log:
        f"{LOGS}/{{dataset}}/ingest_vehicle.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code("ingest"),
        raw=raw_dir,
        out=stage_dir("ingest"),
    message:
        "ingest_vehicle {wildcards}"
    shell:
        "python -m pipeline --log {log:q} ingest --dataset-dir {params.raw:q} "
        "--out-dir {params.out:q} --part vehicle"


rule ingest_aero:
    """The Fluent report and monitor files of every FSI condition into tidy SI tables."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        files=dataset_files("aero"),
    output:
        [f"{PROCESSED}/{{dataset}}/ingest/{t}.parquet" for t in AERO_TABLES],
    log:
        f"{LOGS}/{{dataset}}/ingest_aero.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("ingest"),
        raw=raw_dir,
        out=stage_dir("ingest"),
    message:
        "ingest_aero {wildcards}"
    shell:
        "python -m pipeline --log {log:q} ingest --dataset-dir {params.raw:q} "
        "--out-dir {params.out:q} --part aero"


rule ingest_structure:
    """The Mechanical modal exports (mode shapes, frequencies, participation factors) into
    body-frame SI tables."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        files=dataset_files("structure"),
    output:
        [f"{PROCESSED}/{{dataset}}/ingest/{t}.parquet" for t in STRUCTURE_TABLES],
    log:
        f"{LOGS}/{{dataset}}/ingest_structure.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("ingest"),
        raw=raw_dir,
        out=stage_dir("ingest"),
    message:
        "ingest_structure {wildcards}"
    shell:
        "python -m pipeline --log {log:q} ingest --dataset-dir {params.raw:q} "
        "--out-dir {params.out:q} --part structure"
