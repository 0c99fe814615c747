rule figures:
    """PNG figures: FSI histories and monitors, tables and their fit quality, mode shapes, the
    paper's Figs. 10-19."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        ingest=[f"{PROCESSED}/{{dataset}}/ingest/{t}.parquet" for t in INGEST_TABLES],
        steady=f"{PROCESSED}/{{dataset}}/fit/steady_coefficients.parquet",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        quality=f"{PROCESSED}/{{dataset}}/fit/aero_fit_quality.parquet",
        cv_points=f"{PROCESSED}/{{dataset}}/fit/aero_fit_points.parquet",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        sims=lambda wc: [f"{PROCESSED}/{wc.dataset}/sim/{c}.nc" for c in case_names(wc.dataset)],
    output:
        [report(f"{PROCESSED}/{{dataset}}/figures/{f}",
                caption=f"../report/figures/{Path(f).stem}.rst", category="Figures",
                subcategory="{dataset}") for f in FIGURE_FILES],
    log:
        f"{LOGS}/{{dataset}}/figures.log",
    params:
        code=CODE,
    resources:
        mem_mb=4000,
        runtime=10,
    shell:
        '"{PY}" -m pipeline --log {log:q} figures '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit "
        "--sim-dir {PROCESSED}/{wildcards.dataset}/sim "
        "--out-dir {PROCESSED}/{wildcards.dataset}/figures"


rule report_tables:
    """HTML tables for `snakemake --report`: metrics, claims, comparison, provenance (the
    manifest is shown there, up to 20,000 characters; the vehicle's description comes
    from vehicle.json)."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        conditions=f"{PROCESSED}/{{dataset}}/ingest/conditions.parquet",
        metrics=f"{PROCESSED}/{{dataset}}/metrics/metrics.parquet",
        claims=f"{PROCESSED}/{{dataset}}/metrics/claims.parquet",
        comparison=f"{PROCESSED}/{{dataset}}/metrics/comparison.parquet",
    output:
        [report(f"{PROCESSED}/{{dataset}}/report/{t}", caption="../report/tables.rst",
                category="Tables", subcategory="{dataset}") for t in REPORT_TABLES],
    log:
        f"{LOGS}/{{dataset}}/report_tables.log",
    params:
        code=CODE,
        raw=lambda wc: f"{RAW}/{wc.dataset}",
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        '"{PY}" -m pipeline --log {log:q} report-tables --dataset-dir {params.raw:q} '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--metrics-dir {PROCESSED}/{wildcards.dataset}/metrics "
        "--out-dir {PROCESSED}/{wildcards.dataset}/report"
