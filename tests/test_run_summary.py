"""tools/run_summary.py's reading of a Snakemake log: jobs, concurrency and the critical path,
on a log of three jobs whose answer is known (A → B, and C beside them)."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("run_summary", ROOT / "tools" / "run_summary.py")
run_summary = importlib.util.module_from_spec(spec)
spec.loader.exec_module(run_summary)


def _start(stamp: str, rule: str, jobid: int, output: str, inputs: str = "") -> str:
    lines = [f"[{stamp}]", f"localrule {rule}:"]
    if inputs:
        lines.append(f"    input: {inputs}")
    lines += [f"    output: {output}", f"    jobid: {jobid}", "Shell command: None", ""]
    return "\n".join(lines) + "\n"


def _end(stamp: str, jobid: int) -> str:
    return f"[{stamp}]\nFinished jobid: {jobid} (Rule: x)\n1 of 3 steps (33%) done\n"


@pytest.fixture
def log(tmp_path):
    text = (
        _start("Thu Dec 24 10:00:00 2026", "a", 1, "results/a.nc")
        + _start("Thu Dec 24 10:00:00 2026", "c", 3, "results/c.nc")
        + _end("Thu Dec 24 10:01:40 2026", 1)  # A: 100 s
        + _start("Thu Dec 24 10:01:40 2026", "b", 2, "results/b.nc", "results/a.nc, config.csv")
        + _end("Thu Dec 24 10:02:00 2026", 3)  # C: 120 s, beside A then B
        + _end("Thu Dec 24 10:03:00 2026", 2)  # B: 80 s
    )
    path = tmp_path / "run.log"
    path.write_text(text)
    return path


def test_jobs_concurrency_and_critical_path(log):
    jobs = run_summary.log_jobs(log)
    assert {j: v["rule"] for j, v in jobs.items()} == {1: "a", 2: "b", 3: "c"}
    assert jobs[2]["inputs"] == {"results/a.nc", "config.csv"}
    # 0–120 s two jobs (A then B beside C), 120–180 s B alone
    assert run_summary.concurrency(jobs) == {2: 120.0, 1: 60.0}
    # A → B (180 s) is longer than C (120 s)
    assert run_summary.critical_path(jobs) == [1, 2]
