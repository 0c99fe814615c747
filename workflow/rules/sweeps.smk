# Sweeps (config.yaml sweeps, docs/sweeps.md): one job per chunk of cases (batched
# simulation, pipeline.sim.batch), a gather job per sweep. Chunks and their cases come
# from pipeline.sweeps.expand (deterministic), so the DAG is known when the workflow starts.
import math

from pipeline.options import CaseOptions
from pipeline.sweeps import enabled_sweeps, n_chunks, resolve


wildcard_constraints:
    sweep=r"[A-Za-z0-9_]+",
    chunk=r"\d+",


def sweep_spec(dataset, sweep):
    return resolve(dataset_config(config, dataset), sweep)


def sweep_json(dataset, sweep):
    """The resolved sweep (every option, its base cases) as JSON (a rule parameter: a
    change reruns its chunks)."""
    return json.dumps(sweep_spec(dataset, sweep), sort_keys=True)


def sweep_names(dataset):
    return enabled_sweeps(dataset_config(config, dataset), dataset)


def sweep_chunk_files(dataset, sweep):
    n = n_chunks(sweep_spec(dataset, sweep))
    return [f"{PROCESSED}/{dataset}/sweeps/{sweep}/chunks/{k}.parquet" for k in range(n)]


def sweep_targets(dataset):
    return [f"{PROCESSED}/{dataset}/sweeps/{s}/{f}" for s in sweep_names(dataset)
            for f in ("metrics.parquet", "summary.png")]


def _chunk_work(wc):
    """Simulated case-seconds in one chunk (for the resource estimates)."""
    spec = sweep_spec(wc.dataset, wc.sweep)
    dur = float(spec["overrides"].get("duration_s", CaseOptions.duration_s))
    return int(spec["chunk_size"]) * dur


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
    params:
        code=CODE,
        spec=lambda wc: sweep_json(wc.dataset, wc.sweep),
    threads: 2
    resources:
        # about 1 GB for the process and the shared aerodynamic table, 2 MB per case
        # (its wind series); about 100 us per simulated second and case, compile included
        mem_mb=lambda wc: 1500 + 2 * int(sweep_spec(wc.dataset, wc.sweep)["chunk_size"]),
        runtime=lambda wc: 10 + math.ceil(_chunk_work(wc) * 1e-4 / 60 * 5),
    shell:
        '"{PY}" -m pipeline --log {log:q} sweep-chunk '
        "--ingest-dir {PROCESSED}/{wildcards.dataset}/ingest "
        "--fit-dir {PROCESSED}/{wildcards.dataset}/fit --spec {params.spec:q} "
        "--chunk {wildcards.chunk} --threads {threads} --out {output:q}"


rule sweep_gather:
    """A sweep's chunks gathered: metrics.parquet (one row per case) and summary.png."""
    input:
        chunks=lambda wc: sweep_chunk_files(wc.dataset, wc.sweep),
    output:
        metrics=f"{PROCESSED}/{{dataset}}/sweeps/{{sweep}}/metrics.parquet",
        summary=report(f"{PROCESSED}/{{dataset}}/sweeps/{{sweep}}/summary.png",
                       caption="../report/sweeps.rst", category="Sweeps",
                       subcategory="{dataset}", labels={"sweep": "{sweep}"}),
    log:
        f"{LOGS}/{{dataset}}/sweeps/{{sweep}}/gather.log",
    params:
        code=CODE,
        spec=lambda wc: sweep_json(wc.dataset, wc.sweep),
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        '"{PY}" -m pipeline --log {log:q} sweep-gather '
        "--spec {params.spec:q} --chunks {input.chunks:q} "
        "--out-dir {PROCESSED}/{wildcards.dataset}/sweeps/{wildcards.sweep}"
