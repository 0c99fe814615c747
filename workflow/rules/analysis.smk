# The linear closed-loop analysis (docs/analysis.md, pipeline/analysis/): one job per dataset
# over its cases (the same selection as the sim stage: run_cases), so that cases sharing a
# plant share its builds and designs and cases that differ only in their start (ttc, ttc_rest)
# share one linear model; then the predictions against the nonlinear runs and the figures.
# BLAS runs single-threaded in these jobs (OMP_NUM_THREADS=1 ... in the shell commands):
# their matrices are 20-60 wide, where OpenBLAS's threads on shared cores cost 100 times the
# arithmetic (measured: 14 ms against 0.03 ms for one small triangular solve). The functions
# these rules call are in common.smk.


# one rule per dataset: its outputs, one NetCDF per case, depend on the dataset's case list
for _ds in [d for d in config["datasets"] if case_names(d)]:

    rule:
        name:
            f"analysis_{_ds}"
        input:
            vehicle=f"{PROCESSED}/{_ds}/ingest/vehicle.json",
            table=f"{PROCESSED}/{_ds}/fit/aero_table.nc",
            basis=f"{PROCESSED}/{_ds}/fit/modal_basis.nc",
            # the linearisation calls the compiled loop's steps: compiled once by warm_cache
            # (its analysis path), not again beside it
            compiled=f"{PROCESSED}/{_ds}/sim/.compiled.json",
        output:
            analysis_files(_ds),
        log:
            f"{LOGS}/{_ds}/analysis.log",
        conda:
            "../envs/pipeline.yaml"
        resources:
            mem_mb=2000,
            runtime=10,
        params:
            code=code("analysis"),
            # the shell command is formatted when the job runs, after the loop has moved on:
            # everything dataset-specific goes through params, evaluated here or from the
            # job's own files
            cases=analysis_cases_json(_ds),
            options=analysis_json(_ds),
            ingest=lambda wc, input: os.path.dirname(input.vehicle),
            fit=lambda wc, input: os.path.dirname(input.table),
            out=lambda wc, output: os.path.dirname(output[0]),
        message:
            f"analysis_{_ds}"
        shell:
            "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 "
            "python -m pipeline --log {log:q} analysis --ingest-dir {params.ingest:q} "
            "--fit-dir {params.fit:q} --cases {params.cases:q} --options {params.options:q} "
            "--out-dir {params.out:q}"


rule rigid_modes:
    """The bare airframe's six rigid-body modes over airspeed, named as the airship
    literature names them, against its approximations (docs/analysis.md)."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        compiled=f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    output:
        f"{PROCESSED}/{{dataset}}/analysis/rigid_modes.parquet",
    log:
        f"{LOGS}/{{dataset}}/rigid_modes.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code("rigid-modes"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        cases=open_loop_cases_json,
        options=lambda wc: analysis_json(wc.dataset),
    message:
        "rigid_modes {wildcards}"
    shell:
        "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 "
        "python -m pipeline --log {log:q} rigid-modes --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --cases {params.cases:q} --options {params.options:q} "
        "--out {output:q}"


rule aeroelastic:
    """Divergence and flutter of the quasi-steady aeroelastic coupling (slender-body strip
    model calibrated to the table): the restrained modes and each controller's loop
    (docs/analysis.md)."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        compiled=f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    output:
        f"{PROCESSED}/{{dataset}}/analysis/aeroelastic.parquet",
    log:
        f"{LOGS}/{{dataset}}/aeroelastic.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        code=code("aeroelastic"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        cases=lambda wc: analysis_cases_json(wc.dataset),
        options=lambda wc: analysis_json(wc.dataset),
    message:
        "aeroelastic {wildcards}"
    shell:
        "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 "
        "python -m pipeline --log {log:q} aeroelastic --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --cases {params.cases:q} --options {params.options:q} "
        "--out {output:q}"


rule analysis_report:
    """The linear predictions beside the nonlinear runs (predictions.parquet and its report
    page) and the analysis figures."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        analysis=lambda wc: analysis_files(wc.dataset),
        sims=sim_files,
        metrics=f"{PROCESSED}/{{dataset}}/metrics/metrics.parquet",
    output:
        predictions=f"{PROCESSED}/{{dataset}}/analysis/predictions.parquet",
        html=report(
            f"{PROCESSED}/{{dataset}}/report/predictions.html",
            caption="../report/predictions.rst",
            category="Tables",
            subcategory="{dataset}",
        ),
        figures=[
            report(
                f"{PROCESSED}/{{dataset}}/figures/{f}",
                caption=f"../report/figures/{Path(f).stem}.rst",
                category="Analysis",
                subcategory="{dataset}",
            )
            for f in ANALYSIS_FIGURES
        ],
    log:
        f"{LOGS}/{{dataset}}/analysis_report.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=3000,
        runtime=10,
    params:
        code=code("analysis-report"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        sim=stage_dir("sim"),
        figures=stage_dir("figures"),
        cases=lambda wc: analysis_cases_json(wc.dataset),
        options=lambda wc: analysis_json(wc.dataset),
    message:
        "analysis_report {wildcards}"
    shell:
        "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 "
        "python -m pipeline --log {log:q} analysis-report --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --analysis {input.analysis:q} --sim-dir {params.sim:q} "
        "--metrics {input.metrics:q} --cases {params.cases:q} --options {params.options:q} "
        "--out {output.predictions:q} --figures-dir {params.figures:q} --html {output.html:q}"


rule analysis:
    """Target: the linear analysis of every dataset (snakemake analysis)."""
    input:
        [f for ds in config["datasets"] for f in analysis_targets(ds)],
    message:
        "analysis"
