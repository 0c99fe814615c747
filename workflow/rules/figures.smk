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
        sims=sim_files,
    output:
        [
            report(
                f"{PROCESSED}/{{dataset}}/figures/{f}",
                caption=f"../report/figures/{Path(f).stem}.rst",
                category="Figures",
                subcategory="{dataset}",
            )
            for f in FIGURE_FILES
        ],
    log:
        f"{LOGS}/{{dataset}}/figures.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=4000,
        runtime=10,
    params:
        code=code("figures"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        sim=stage_dir("sim"),
        out=stage_dir("figures"),
    message:
        "figures {wildcards}"
    shell:
        "python -m pipeline --log {log:q} figures --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --sim-dir {params.sim:q} --out-dir {params.out:q}"


rule report_tables:
    """HTML tables for `snakemake --report`: metrics, claims, comparison, controllers
    (TTC, the LQR, the robust law and the MPC side by side), provenance (the manifest is
    shown there, up to 20,000 characters; the vehicle's description comes from
    vehicle.json)."""
    input:
        manifest=f"{RAW}/{{dataset}}/manifest.yaml",
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        conditions=f"{PROCESSED}/{{dataset}}/ingest/conditions.parquet",
        metrics=f"{PROCESSED}/{{dataset}}/metrics/metrics.parquet",
        claims=f"{PROCESSED}/{{dataset}}/metrics/claims.parquet",
        comparison=f"{PROCESSED}/{{dataset}}/metrics/comparison.parquet",
    output:
        [
            report(
                f"{PROCESSED}/{{dataset}}/report/{t}",
                caption="../report/tables.rst",
                category="Tables",
                subcategory="{dataset}",
            )
            for t in REPORT_TABLES
        ],
    log:
        f"{LOGS}/{{dataset}}/report_tables.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code("report-tables"),
        raw=raw_dir,
        ingest=stage_dir("ingest"),
        metrics=stage_dir("metrics"),
        out=stage_dir("report"),
    message:
        "report_tables {wildcards}"
    shell:
        "python -m pipeline --log {log:q} report-tables --dataset-dir {params.raw:q} "
        "--ingest-dir {params.ingest:q} --metrics-dir {params.metrics:q} "
        "--out-dir {params.out:q}"
