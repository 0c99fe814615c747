# The linear closed-loop analysis (docs/analysis.md, pipeline/analysis/): one job per dataset
# over its cases (the same selection as the sim stage: run_cases), so that cases sharing a
# plant share its builds and designs and cases that differ only in their start (ttc, ttc_rest)
# share one linear model; then the predictions against the nonlinear runs and the figures.
# BLAS runs single-threaded in these jobs: their matrices are 20-60 wide, where OpenBLAS's
# threads on shared cores cost 100 times the arithmetic (measured: 14 ms against 0.03 ms for
# one small triangular solve).
from pipeline.analysis.figures import FIGURES as ANALYSIS_FIGURES

ONE_BLAS_THREAD = "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1"


def analysis_json(dataset):
    """config.yaml's analysis section for a dataset, as JSON (a change reruns its rules)."""
    return json.dumps(dataset_config(config, dataset).get("analysis", {}), sort_keys=True)


def analysis_cases_json(dataset):
    """The dataset's cases (run_cases) with their options, as JSON."""
    cases = dataset_config(config, dataset).get("cases", {})
    return json.dumps({c: cases[c] for c in case_names(dataset)}, sort_keys=True)


def analysis_files(dataset):
    return [f"{PROCESSED}/{dataset}/analysis/{c}.nc" for c in case_names(dataset)]


def analysis_targets(dataset):
    """The analysis artifacts of a dataset (none when it has no cases)."""
    if not case_names(dataset):
        return []
    return [*analysis_files(dataset), f"{PROCESSED}/{dataset}/analysis/predictions.parquet",
            f"{PROCESSED}/{dataset}/analysis/rigid_modes.parquet",
            f"{PROCESSED}/{dataset}/report/predictions.html",
            *[f"{PROCESSED}/{dataset}/figures/{f}" for f in ANALYSIS_FIGURES]]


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
        params:
            code=CODE,
            cases=analysis_cases_json(_ds),
            options=analysis_json(_ds),
            # the shell command is formatted when the job runs, after the loop has moved on:
            # everything dataset-specific goes through params, evaluated here
            ingest=f"{PROCESSED}/{_ds}/ingest",
            fit=f"{PROCESSED}/{_ds}/fit",
            out_dir=f"{PROCESSED}/{_ds}/analysis",
        resources:
            mem_mb=2000,
            runtime=10,
        shell:
            ONE_BLAS_THREAD + ' "{PY}" -m pipeline --log {log:q} analysis '
            "--ingest-dir {params.ingest:q} --fit-dir {params.fit:q} "
            "--cases {params.cases:q} --options {params.options:q} --out-dir {params.out_dir:q}"


def open_loop_cases_json(wc):
    """The dataset's open-loop cases (run_cases), as JSON: only they change its rigid modes."""
    cases = dataset_config(config, wc.dataset).get("cases", {})
    return json.dumps({c: cases[c] for c in case_names(wc.dataset)
                       if cases[c].get("controller") == "open_loop"}, sort_keys=True)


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
    params:
        code=CODE,
        cases=open_loop_cases_json,
        options=lambda wc: analysis_json(wc.dataset),
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        ONE_BLAS_THREAD + ' "{PY}" -m pipeline --log {log:q} rigid-modes '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit "
        "--cases {params.cases:q} --options {params.options:q} --out {output:q}"


rule analysis_report:
    """The linear predictions beside the nonlinear runs (predictions.parquet and its report
    page) and the analysis figures."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        analysis=lambda wc: analysis_files(wc.dataset),
        sims=lambda wc: [f"{PROCESSED}/{wc.dataset}/sim/{c}.nc" for c in case_names(wc.dataset)],
        metrics=f"{PROCESSED}/{{dataset}}/metrics/metrics.parquet",
    output:
        predictions=f"{PROCESSED}/{{dataset}}/analysis/predictions.parquet",
        html=report(f"{PROCESSED}/{{dataset}}/report/predictions.html",
                    caption="../report/predictions.rst", category="Tables",
                    subcategory="{dataset}"),
        figures=[report(f"{PROCESSED}/{{dataset}}/figures/{f}",
                        caption=f"../report/figures/{Path(f).stem}.rst", category="Analysis",
                        subcategory="{dataset}") for f in ANALYSIS_FIGURES],
    log:
        f"{LOGS}/{{dataset}}/analysis_report.log",
    params:
        code=CODE,
        cases=lambda wc: analysis_cases_json(wc.dataset),
        options=lambda wc: analysis_json(wc.dataset),
    resources:
        mem_mb=3000,
        runtime=10,
    shell:
        ONE_BLAS_THREAD + ' "{PY}" -m pipeline --log {log:q} analysis-report '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --analysis {input.analysis:q} "
        "--sim-dir {PROCESSED}/{wildcards.dataset}/sim --metrics {input.metrics:q} "
        "--cases {params.cases:q} --options {params.options:q} "
        "--out {output.predictions:q} --figures-dir {PROCESSED}/{wildcards.dataset}/figures "
        "--html {output.html:q}"


rule analysis:
    """Target: the linear analysis of every dataset (snakemake analysis)."""
    input:
        [f for ds in config["datasets"] for f in analysis_targets(ds)],
