"""Summarise the per-rule benchmarks of a pipeline run (the `benchmark:` files of every job).

Usage::

    python tools/run_summary.py [--benchmarks benchmarks] [--logs logs] [--log run.log] [--top 25]

Prints, per rule (the first folder under ``benchmarks/``, variants grouped as ``variants/*``),
the number of jobs, the summed wall time, CPU time and cores kept busy (CPU / wall), and the
largest resident memory; then the longest jobs, and the totals. A job's CPU time is its log's
(``logs/<same path>.log``, the closing line of :func:`lgswfs.pipeline.runtime.logged`: the
process's own count) where it has one, the benchmark's otherwise: the benchmark samples CPU every
30 s after a job's first 15 s and loses what came after the last sample. With ``--log`` (the
run's Snakemake log), also the run's wall time, how long the machine ran 0, 1 or 2+ jobs at once,
and the critical path: the longest chain of dependent jobs of the run (a job depends on another
when it reads its output), with each job's wall time from the log — the run cannot be shorter
than it on any number of cores.
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from datetime import datetime
from pathlib import Path

from lgswfs.pipeline.runtime import DONE


def read(path: Path) -> dict[str, float]:
    """The last row of a Snakemake benchmark TSV: s, max_rss (MB), cpu_time (s)."""
    head, *rows = path.read_text().strip().splitlines()
    cols = head.split("\t")
    last = dict(zip(cols, rows[-1].split("\t"), strict=True))
    return {k: float(last[k]) for k in ("s", "max_rss", "cpu_time") if last[k] not in ("-", "NA")}


def log_cpu(benchmark: Path, benchmarks: Path, logs: Path) -> float | None:
    """The process CPU time (s) the job's log closes with, if it has one."""
    log = logs / benchmark.relative_to(benchmarks).with_suffix(".log")
    if not log.is_file():
        return None
    m = DONE.search(log.read_text(errors="replace"))
    return float(m.group(3)) if m else None


def rule_of(path: Path, root: Path) -> str:
    parts = path.relative_to(root).parts
    if parts[0] == "variants":
        return f"variants/*/{parts[2]}"
    return parts[0]


_STAMP = r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]\n"


def _time(stamp: str) -> datetime:
    return datetime.strptime(stamp, "%a %b %d %H:%M:%S %Y")


def log_jobs(log: Path) -> dict[int, dict]:
    """The jobs of a Snakemake log: jobid → rule, inputs, outputs, start and end (datetime)."""
    text = log.read_text()
    jobs: dict[int, dict] = {}
    start = re.compile(_STAMP + r"(?:local)?rule (\S+):\n((?:    .*\n)+)", re.M)
    for m in start.finditer(text):
        fields = dict(re.findall(r"^    (\w+): (.*)$", m.group(3), re.M))
        if "jobid" not in fields:
            continue
        jobs[int(fields["jobid"])] = {
            "rule": m.group(2),
            "inputs": set(fields.get("input", "").split(", ")) - {""},
            "outputs": set(fields.get("output", "").split(", ")) - {""},
            "start": _time(m.group(1)),
        }
    for m in re.finditer(_STAMP + r"Finished jobid: (\d+)", text, re.M):
        if int(m.group(2)) in jobs:
            jobs[int(m.group(2))]["end"] = _time(m.group(1))
    return {j: v for j, v in jobs.items() if "end" in v}


def concurrency(jobs: dict[int, dict]) -> dict[int, float]:
    """Seconds of the run with 0, 1, 2, … jobs running (from the first start to the last end)."""
    change: dict[datetime, int] = defaultdict(int)  # starts and ends of the same second merged
    for v in jobs.values():
        change[v["start"]] += 1
        change[v["end"]] -= 1
    events = sorted(change.items())
    out: dict[int, float] = defaultdict(float)
    running = 0
    for (t0, d), (t1, _) in zip(events, events[1:], strict=False):
        running += d
        out[running] += (t1 - t0).total_seconds()
    return dict(out)


def critical_path(jobs: dict[int, dict]) -> list[int]:
    """The longest chain of dependent jobs (by their summed wall time), first job first."""
    producer = {o: j for j, v in jobs.items() for o in v["outputs"]}
    parents = {j: {producer[i] for i in v["inputs"] if i in producer} for j, v in jobs.items()}
    best: dict[int, tuple[float, int | None]] = {}
    for j in sorted(jobs, key=lambda j: jobs[j]["start"]):  # parents start (and end) earlier
        own = (jobs[j]["end"] - jobs[j]["start"]).total_seconds()
        prev = max(parents[j], key=lambda p: best[p][0], default=None)
        best[j] = (own + (best[prev][0] if prev is not None else 0.0), prev)
    j: int | None = max(best, key=lambda k: best[k][0])
    chain = []
    while j is not None:
        chain.append(j)
        j = best[j][1]
    return chain[::-1]


def print_log_summary(log: Path) -> None:
    """The wall time, the concurrency and the critical path of a run's log."""
    jobs = log_jobs(log)
    if not jobs:
        return
    t0 = min(v["start"] for v in jobs.values())
    wall = (max(v["end"] for v in jobs.values()) - t0).total_seconds()
    print(f"\nwall time {int(wall // 3600)} h {int(wall % 3600 // 60)} min {int(wall % 60)} s")
    for n, sec in sorted(concurrency(jobs).items()):
        print(f"  {n} job(s) running: {sec / 60:6.1f} min ({sec / wall:5.1%})")
    chain = critical_path(jobs)
    total = sum((jobs[j]["end"] - jobs[j]["start"]).total_seconds() for j in chain)
    print(f"critical path: {len(chain)} jobs, {total / 60:.1f} min")
    for j in chain:
        v = jobs[j]
        dt = (v["end"] - v["start"]).total_seconds()
        start = (v["start"] - t0).total_seconds() / 60
        print(f"  {v['rule']:28s} {dt:6.0f} s  (from {start:5.1f} min)  {sorted(v['outputs'])[0]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmarks", type=Path, default=Path("benchmarks"))
    parser.add_argument("--logs", type=Path, default=Path("logs"), help="the jobs' logs (CPU)")
    parser.add_argument(
        "--log", type=Path, help="the run's Snakemake log: wall time, concurrency, critical path"
    )
    parser.add_argument("--top", type=int, default=15, help="longest jobs listed")
    args = parser.parse_args()
    jobs = {p: read(p) for p in sorted(args.benchmarks.rglob("*.tsv"))}
    from_logs = 0
    for p, b in jobs.items():
        cpu = log_cpu(p, args.benchmarks, args.logs)
        if cpu is not None:
            b["cpu_time"], from_logs = cpu, from_logs + 1
    per_rule: dict[str, list[dict[str, float]]] = defaultdict(list)
    for p, b in jobs.items():
        per_rule[rule_of(p, args.benchmarks)].append(b)
    print(f"{'rule':42s} {'jobs':>4s} {'wall s':>8s} {'cpu s':>8s} {'cores':>5s} {'max MB':>7s}")
    rows = []
    for rule, bs in per_rule.items():
        s = sum(b["s"] for b in bs)
        cpu = sum(b.get("cpu_time", 0.0) for b in bs)
        rss = max(b.get("max_rss", 0.0) for b in bs)
        rows.append((s, rule, len(bs), cpu, rss))
    for s, rule, n, cpu, rss in sorted(rows, reverse=True):
        print(f"{rule:42s} {n:4d} {s:8.0f} {cpu:8.0f} {cpu / max(s, 1e-9):5.2f} {rss:7.0f}")
    print(f"\nlongest {args.top} jobs:")
    for p, b in sorted(jobs.items(), key=lambda kv: -kv[1]["s"])[: args.top]:
        print(
            f"  {str(p.relative_to(args.benchmarks)):60s} {b['s']:7.0f} s  "
            f"{b.get('cpu_time', 0) / max(b['s'], 1e-9):4.2f} cores  {b.get('max_rss', 0):6.0f} MB"
        )
    total = sum(b["s"] for b in jobs.values())
    cpu = sum(b.get("cpu_time", 0.0) for b in jobs.values())
    print(f"\n{len(jobs)} jobs: {total / 60:.1f} min of job time, {cpu / 60:.1f} min of CPU")
    print(f"CPU time from the jobs' logs for {from_logs}, from the benchmarks for the others")
    print(
        f"largest resident memory {max((b.get('max_rss', 0) for b in jobs.values()), default=0):.0f} MB"
    )
    if args.log is not None:
        print_log_summary(args.log)


if __name__ == "__main__":
    main()
