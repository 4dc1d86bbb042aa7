# SLURM profile for snakemake-executor-plugin-slurm (2.x):
#   snakemake --profile profiles/slurm
# Each rule declares threads, mem_mb and runtime (minutes); the plugin turns them into
# --cpus-per-task, --mem and --time. Every rule is a SLURM job except the Snakefile's localrules
# (the figures), which run on the submitting node. profiles/default (cores: 2, ...) is read too:
# Snakemake always adds the workflow's own profile, so local jobs use 2 cores and no rule gets
# more than 2 threads.
#
# Works as it is on a cluster without accounting (no slurmdbd), such as tools/slurm_local.sh's.
# On your cluster, edit the lines marked EDIT.
executor: slurm
jobs: 100
latency-wait: 60
# a job that fails (killed, node failure, out of memory) is submitted once more before the run fails
retries: 1
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true

# Job status from squeue, not sacct (the plugin's default): sacct needs the cluster's accounting
# database; without it sacct answers nothing and Snakemake waits forever for jobs that have ended.
# squeue works everywhere that keeps finished jobs longer than the longest status interval, 180 s
# (`scontrol show config | grep MinJobAge`; SLURM's default is 300 s). On a cluster with
# accounting you may delete this line: sacct also gives the reason a job failed.
slurm-status-command: squeue
# Seconds to the first status check, and between checks after a job has ended (+10 s per check
# that sees none end, up to 180 s). The plugin's default, 40, suits a busy cluster; on a small one
# (the local test cluster) 10 keeps the chain of short jobs moving.
slurm-init-seconds-before-status-checks: 10

default-resources:
  slurm_partition: "batch"      # EDIT: your cluster's partition (tools/slurm_local.sh makes "batch")
  # slurm_account: "myproject"  # EDIT: uncomment if your cluster wants an account. Without it the
  #                               plugin guesses one from sacct and, if none, submits without -A.
  #                               (--slurm-no-account is accepted but does nothing in plugin 2.8.)
  mem_mb: 4000
  runtime: 60

# The node a job must fit (EDIT: your partition's largest node). The workflow checks every job
# against these before it submits anything (workflow/rules/cluster.smk) and stops with the list of
# jobs that ask for more, instead of leaving them pending in the queue. They are not totals:
# Snakemake counts no job against them.
resources:
  node_cpus: 2
  node_mem_mb: 20000
