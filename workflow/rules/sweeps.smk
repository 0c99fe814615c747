# Sweeps (config.yaml sweeps, docs/sweeps.md): one job per chunk of cases (batched
# simulation, pipeline.sim.batch), a gather job per sweep. Chunks and their cases come
# from pipeline.sweeps.expand (deterministic), so the DAG is known when the workflow starts.
# The functions these rules call are in common.smk.


wildcard_constraints:
    sweep=r"[A-Za-z0-9_]+",
    chunk=r"\d+",


rule sweep_chunk:
    """One chunk of a sweep's cases, integrated together (compiled, parallel over cases)."""
    input:
        vehicle=f"{PROCESSED}/{{dataset}}/ingest/vehicle.json",
        table=f"{PROCESSED}/{{dataset}}/fit/aero_table.nc",
        basis=f"{PROCESSED}/{{dataset}}/fit/modal_basis.nc",
        compiled=f"{PROCESSED}/{{dataset}}/sim/.compiled.json",
    output:
        f"{PROCESSED}/{{dataset}}/sweeps/{{sweep}}/chunks/{{chunk}}.parquet",
    log:
        f"{LOGS}/{{dataset}}/sweeps/{{sweep}}/chunk_{{chunk}}.log",
    conda:
        "../envs/pipeline.yaml"
    threads: 2
    resources:
        mem_mb=chunk_mem_mb,
        runtime=chunk_runtime,
    params:
        code=code("sweep-chunk"),
        ingest=stage_dir("ingest"),
        fit=stage_dir("fit"),
        spec=lambda wc: sweep_json(wc.dataset, wc.sweep),
    message:
        "sweep_chunk {wildcards}"
    shell:
        "python -m pipeline --log {log:q} sweep-chunk --ingest-dir {params.ingest:q} "
        "--fit-dir {params.fit:q} --spec {params.spec:q} --chunk {wildcards.chunk} "
        "--threads {threads} --out {output:q}"


rule sweep_gather:
    """A sweep's chunks gathered: metrics.parquet (one row per case) and summary.png."""
    input:
        chunks=lambda wc: sweep_chunk_files(wc.dataset, wc.sweep),
    output:
        metrics=f"{PROCESSED}/{{dataset}}/sweeps/{{sweep}}/metrics.parquet",
        summary=report(
            f"{PROCESSED}/{{dataset}}/sweeps/{{sweep}}/summary.png",
            caption="../report/sweeps.rst",
            category="Sweeps",
            subcategory="{dataset}",
            labels={"sweep": "{sweep}"},
        ),
    log:
        f"{LOGS}/{{dataset}}/sweeps/{{sweep}}/gather.log",
    conda:
        "../envs/pipeline.yaml"
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code("sweep-gather"),
        spec=lambda wc: sweep_json(wc.dataset, wc.sweep),
        out=lambda wc, output: os.path.dirname(output.metrics),
    message:
        "sweep_gather {wildcards}"
    shell:
        "python -m pipeline --log {log:q} sweep-gather --spec {params.spec:q} "
        "--chunks {input.chunks:q} --out-dir {params.out:q}"
