# Snakemake 9 profile for one machine (this one: 2 cores, 24 GiB). Snakemake reads it for
# every run of this workflow (its workflow profile, workflow/profiles/default) without being
# told; `--workflow-profile workflow/profiles/slurm` replaces it, `--workflow-profile none`
# drops it.
# The same per-rule resources as workflow/profiles/slurm, so a run here schedules what a
# cluster run would, and the memory cap keeps concurrent jobs inside RAM.
cores: 2
resources:
  - mem_mb=16000              # total over concurrent jobs
keep-going: true              # one failed case does not stop the other jobs of a sweep
rerun-incomplete: true
# A quiet, informative log: each job one line, its rule and wildcards (the rules'
# `message:`), without the file lists of its inputs, outputs and reasons (up to 10,000
# characters a job) nor its shell command; a failed job's error shows its command, and its
# log below it. `--quiet progress` on the command line shows the reasons again.
printshellcmds: false
quiet: [reason]
show-failed-logs: true
rerun-triggers: [mtime, params, input, code, software-env]
default-resources:
  - mem_mb=1000
  - runtime=10
set-threads:
  sim: 1
  sweep_chunk: 2              # both cores for a chunk of cases
set-resources:
  ingest: {mem_mb: 2000, runtime: 10}
  fit_aero: {mem_mb: 2000, runtime: 10}
  fit_modal: {mem_mb: 2000, runtime: 10}
  sim: {mem_mb: 2000, runtime: 20}
  metrics: {mem_mb: 4000, runtime: 10}
  figures: {mem_mb: 4000, runtime: 10}
  sweep_gather: {mem_mb: 2000, runtime: 10}
  # sweep_chunk: memory and runtime scale with the chunk (computed in
  # workflow/rules/sweeps.smk: 1500 MB + 2 MB per case; 10 min + the chunk's work)
