"""Summarise the per-rule benchmarks of a pipeline run (the `benchmark:` files of every job).

Usage::

    python tools/run_summary.py [--benchmarks benchmarks] [--top 25]

Prints, per rule (the first folder under ``benchmarks/``, variants grouped as ``variants/*``),
the number of jobs, the summed wall time, CPU time and cores kept busy (CPU / wall), and the
largest resident memory; then the longest jobs, and the totals. The run's wall time is the
Snakemake log's (first to last timestamp) when ``--log`` is given.
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from datetime import datetime
from pathlib import Path


def read(path: Path) -> dict[str, float]:
    """The last row of a Snakemake benchmark TSV: s, max_rss (MB), cpu_time (s)."""
    head, *rows = path.read_text().strip().splitlines()
    cols = head.split("\t")
    last = dict(zip(cols, rows[-1].split("\t"), strict=True))
    return {k: float(last[k]) for k in ("s", "max_rss", "cpu_time") if last[k] not in ("-", "NA")}


def rule_of(path: Path, root: Path) -> str:
    parts = path.relative_to(root).parts
    if parts[0] == "variants":
        return f"variants/*/{parts[2]}"
    return parts[0]


def log_wall_time(log: Path) -> float | None:
    """Seconds between the first and last ``[Day Mon d hh:mm:ss yyyy]`` stamps of a log."""
    stamps = re.findall(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]", log.read_text(), re.M)
    if len(stamps) < 2:
        return None
    t = [datetime.strptime(s, "%a %b %d %H:%M:%S %Y") for s in (stamps[0], stamps[-1])]
    return (t[1] - t[0]).total_seconds()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmarks", type=Path, default=Path("benchmarks"))
    parser.add_argument("--log", type=Path, help="the run's Snakemake log, for its wall time")
    parser.add_argument("--top", type=int, default=15, help="longest jobs listed")
    args = parser.parse_args()
    jobs = {p: read(p) for p in sorted(args.benchmarks.rglob("*.tsv"))}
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
    print(f"largest resident memory {max(b.get('max_rss', 0) for b in jobs.values()):.0f} MB")
    if args.log is not None:
        wall = log_wall_time(args.log)
        if wall is not None:
            print(
                f"wall time {int(wall // 3600)} h {int(wall % 3600 // 60)} min {int(wall % 60)} s"
            )


if __name__ == "__main__":
    main()
