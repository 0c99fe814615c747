# The datasets of the run side by side (pipeline/compare.py).

if "compare" in config["datasets"]:
    raise ValueError(
        "config.yaml datasets: 'compare' is reserved for the cross-dataset "
        "comparison (data/processed/compare/); rename the dataset folder"
    )

COMPARE_INPUTS = [
    "ingest/vehicle.json",
    "ingest/conditions.parquet",
    "ingest/modes.parquet",
    "ingest/mode_shapes.parquet",
    "fit/steady_coefficients.parquet",
    "fit/aero_table.nc",
    "fit/aero_fit_quality.parquet",
    "fit/modal_basis.nc",
    "metrics/metrics.parquet",
    "metrics/claims.parquet",
]


rule compare:
    """One row per dataset: vehicle, conditions, modes, fit quality, common-case metrics, claims.
    The vehicle comes from vehicle.json; the manifests for the FSI time step and the raw
    monitor files' format."""
    input:
        manifests=[f"{RAW}/{ds}/manifest.yaml" for ds in config["datasets"]],
        artifacts=[f"{PROCESSED}/{ds}/{f}" for ds in config["datasets"] for f in COMPARE_INPUTS],
    output:
        table=f"{PROCESSED}/compare/datasets.parquet",
        figure=report(
            f"{PROCESSED}/compare/datasets.png",
            caption="../report/compare.rst",
            category="Datasets side by side",
        ),
    log:
        f"{LOGS}/compare.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("compare"),
        datasets=" ".join(
            f"--dataset {ds} {RAW}/{ds} {PROCESSED}/{ds}" for ds in config["datasets"]
        ),
        out=lambda wc, output: os.path.dirname(output.table),
    message:
        "compare"
    shell:
        "python -m pipeline --log {log:q} compare {params.datasets} --out-dir {params.out:q}"
