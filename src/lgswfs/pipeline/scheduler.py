"""A fix for Snakemake's job scheduler waking itself more and more often during a run.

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


def patch_scheduler() -> bool:
    """Install :func:`one_pending_reevaluation` as Snakemake's scheduler's re-evaluation, if the
    installed Snakemake has the method it replaces; returns whether it did."""
    from snakemake.scheduling import job_scheduler

    cls = getattr(job_scheduler, "JobScheduler", None)
    if cls is None or not hasattr(cls, "_schedule_reevalutation"):
        return False
    cls._schedule_reevalutation = one_pending_reevaluation
    return True
