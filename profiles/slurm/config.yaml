# SLURM profile for snakemake-executor-plugin-slurm:
#   snakemake --profile profiles/slurm
# Each rule declares threads, mem_mb and runtime (minutes); the plugin turns them into
# --cpus-per-task, --mem and --time. Set your partition and account below (or with
# `--default-resources slurm_partition=... slurm_account=...`).
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
default-resources:
  slurm_partition: "batch"     # EDIT: your cluster's partition
  slurm_account: ""            # EDIT: your account, if your cluster requires one
  mem_mb: 4000
  runtime: 60
# Light rules (plots) can run on the submitting node instead of waiting in the queue.
set-resources:
  plot_modes:
    runtime: 10
