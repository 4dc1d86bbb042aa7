# On a cluster: every job must fit one node. The node is the profile's `resources: node_cpus,
# node_mem_mb` (profiles/slurm); without them (a local run) nothing is checked. A job that asks
# for more than the node has would otherwise be refused by sbatch in the middle of the run, or
# wait in the queue for a node that does not exist.
#
# Checked when the run starts, before the first submission (the Snakefile's onstart: not in a
# dry run).

from snakemake.exceptions import WorkflowError


def node_limits():
    """The profile's node, {resource of a job: limit}, from the global resources node_cpus and
    node_mem_mb; empty when the run gives none."""
    limits = {}
    for name, of_job in (("node_cpus", "threads"), ("node_mem_mb", "mem_mb")):
        res = workflow.global_resources.get(name)
        value = getattr(res, "value", res)
        if isinstance(value, int):
            limits[of_job] = value
    return limits


def jobs_over_node(jobs, limits):
    """One line per job that a node cannot hold, e.g. `modes (telescope=40m): mem_mb=30000 >
    node_mem_mb=20000` (local jobs are not submitted and are not checked)."""
    names = {"threads": "node_cpus", "mem_mb": "node_mem_mb"}
    lines = []
    for job in jobs:
        if job.is_local:
            continue
        asked = {"threads": job.threads, "mem_mb": job.resources.get("mem_mb")}
        over = [
            f"{k}={asked[k]} > {names[k]}={v}"
            for k, v in limits.items()
            if isinstance(asked[k], int) and asked[k] > v
        ]
        if over:
            wc = ", ".join(f"{k}={v}" for k, v in job.wildcards_dict.items() if v)
            lines.append(f"{job.rule.name}" + (f" ({wc})" if wc else "") + ": " + ", ".join(over))
    return sorted(set(lines))


def check_node_limits():
    limits = node_limits()
    if not limits:
        return
    over = jobs_over_node(workflow.dag.needrun_jobs(), limits)
    if over:
        raise WorkflowError(
            f"{len(over)} job(s) ask for more than one node has (the profile's resources "
            "node_cpus, node_mem_mb); nothing was submitted:\n  "
            + "\n  ".join(over)
            + "\nLower the rule's resources (--set-resources RULE:mem_mb=...) or raise the "
            "node's in the profile if your cluster has bigger nodes."
        )
