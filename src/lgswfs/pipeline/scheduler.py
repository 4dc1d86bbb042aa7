"""Two fixes to Snakemake's local job scheduler (Snakemake 9.27), installed by the ``Snakefile``.

**Cores held for the highest priority.** Snakemake's selection fills the free cores with the
ready jobs of highest reward that fit: a 2-thread job of the highest priority waits while a
single core is free, and that core goes to a 1-thread job, again and again while short jobs are
ready. In the quiet full run of issue 25 the 40 m NGS pyramid's Jacobian (2 threads, 10 min,
the head of the run's longest chain) so started 60 min in, and in the small profile the exact
pyramid's sensitivity started 2 min in, its priority notwithstanding.
:func:`hold_for_priority` keeps the free cores idle until the highest-priority ready job fits
(the job running beside it ends, at most the length of a short job).

**One wake-up pending.** The scheduler wakes itself more and more often during a run:

With ``--max-jobs-per-timespan`` set (Snakemake's default is ``100/1s``), every pass of
Snakemake's scheduler loop (``JobScheduler.schedule``, Snakemake 9.27) ends by starting a
``threading.Timer`` that wakes the loop again after the timespan, whether a timer is pending or
not. Each wake-up is a pass that starts another timer, and every finished job adds a pass, so
after k finished jobs k timer chains run side by side and the scheduler makes about k passes per
second, each listing the ready jobs, re-evaluating their params and resources and stat-ing their
inputs. Measured here: 6006 timers for 50 jobs of the small profile (4 min), and on a toy
workflow of 120 one-second jobs 8.8 s of CPU for the ``snakemake`` process against 5.1 s with
this fix; the cost grows with the square of the number of jobs.

:func:`patch_scheduler` (called by the ``Snakefile``) keeps at most one wake-up pending: a pass
still follows within one timespan of any pass, so the rate limit means what it meant.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from typing import Any


def one_pending_reevaluation(scheduler: Any, delay: float) -> None:
    """Wake ``scheduler`` (a Snakemake ``JobScheduler``) after ``delay`` s unless a wake-up is
    already pending (the daemon timer does not hold up the end of the run)."""
    pending = getattr(scheduler, "_lgswfs_reevaluation", None)
    if pending is not None and pending.is_alive():
        return
    timer = threading.Timer(delay, scheduler._open_jobs.release)
    timer.daemon = True
    timer.start()
    scheduler._lgswfs_reevaluation = timer


def hold_for_priority(jobs: Iterable[Any], free_cores: int) -> bool:
    """Whether to start nothing now: the ready jobs of the highest priority (above 0) all need
    more cores than are free (a job's ``scheduler_resources["_cores"]``, its threads), so the
    free ones are kept for them rather than given to a job of lower priority."""
    jobs = list(jobs)
    if not jobs:
        return False
    top = max(job.priority for job in jobs)
    if top <= 0:
        return False
    return all(
        job.scheduler_resources.get("_cores", 1) > free_cores for job in jobs if job.priority == top
    )


def _holding_selector(select: Callable) -> Callable:
    def job_selector(self: Any, jobs: Iterable[Any]) -> Any:
        jobs = list(jobs)
        if hold_for_priority(jobs, self.resources["_cores"]):
            return []
        return select(self, jobs)

    job_selector._lgswfs_holds = True  # type: ignore[attr-defined]
    return job_selector


def patch_scheduler() -> bool:
    """Install :func:`one_pending_reevaluation` as Snakemake's scheduler's re-evaluation and
    :func:`hold_for_priority` in front of its job selection, if the installed Snakemake has the
    methods they replace; returns whether it did."""
    from snakemake.scheduling import job_scheduler

    cls = getattr(job_scheduler, "JobScheduler", None)
    if cls is None or not all(hasattr(cls, m) for m in ("_schedule_reevalutation", "job_selector")):
        return False
    cls._schedule_reevalutation = one_pending_reevaluation
    if not getattr(cls.job_selector, "_lgswfs_holds", False):
        cls.job_selector = _holding_selector(cls.job_selector)
    return True
