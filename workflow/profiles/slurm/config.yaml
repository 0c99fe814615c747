# Snakemake 9 profile for a SLURM cluster (snakemake-executor-plugin-slurm, pinned in
# pyproject.toml). Use:  snakemake --workflow-profile workflow/profiles/slurm [targets]
# (in place of workflow/profiles/default; docs/cluster.md)
# Keys are Snakemake's long command-line options; a command-line option overrides the
# same key here. docs/cluster.md explains every choice.
executor: slurm
jobs: 50                      # SLURM jobs in flight at once
latency-wait: 60              # shared file systems show outputs late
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

# --- the one trap -----------------------------------------------------------------
# The plugin polls `sacct` by default. On a cluster without accounting storage
# (slurmdbd) sacct fails, and Snakemake then waits for ever, ignoring SIGINT/SIGTERM.
# Poll `squeue` instead (the cluster's MinJobAge must be >= 3 x the init seconds below,
# otherwise the plugin falls back to sacct; slurmctld's default MinJobAge=300 is fine),
# and do not ask sacctmgr for an account.
slurm-status-command: squeue
slurm-no-account: true        # drop (or set slurm_account below) where accounts are enforced
slurm-init-seconds-before-status-checks: 5   # first poll 5 s after submission (default 40)
slurm-keep-successful-logs: false            # SLURM logs: .snakemake/slurm_logs/<rule>/

# --- resources: memory in MB, runtime in minutes, per job ---------------------------
# The rules in workflow/rules/*.smk declare mem_mb and runtime; the lines below are the
# cluster's defaults for anything a rule leaves out, and the heavy rules' requests.
default-resources:
  - slurm_partition=debug     # your cluster's partition (`sinfo -s`); the test cluster's is debug
  - mem_mb=1000
  - runtime=10
set-threads:
  sim: 1                      # one case, serial numba loop
  sweep_chunk: 2              # a chunk of cases in parallel (results do not depend on it);
                              # raise it on wider nodes together with a larger chunk_size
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
