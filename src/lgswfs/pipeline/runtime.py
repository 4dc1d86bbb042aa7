"""What a pipeline script needs around a stage: logging to the rule's log file, thread counts,
a clean exit on SIGTERM, and the job's CPU time.

The last line of a job's log gives its CPU time, measured by the process itself: Snakemake's
``benchmark:`` samples a job's CPU every 0.5 s for its first 15 s, then every 30 s, and keeps
the last sample, so a job of 15–45 s loses up to two thirds of its CPU time there
(``tools/run_summary.py`` reads the logs' figure instead)."""

from __future__ import annotations

import contextlib
import logging
import os
import re
import resource
import signal
import sys
import threading
import time
from collections.abc import Iterator

from threadpoolctl import threadpool_limits


def _terminated(signum, frame):
    raise SystemExit(128 + signum)


DONE = re.compile(r"done in ([\d.]+) s, CPU ([\d.]+) s \([\d.]+ cores\); process CPU ([\d.]+) s")
"""The last line of a successful job's log: the stage's wall and CPU time and the process's CPU
time since it started (imports included), s."""


def process_cpu_seconds() -> float:
    """CPU time of this process since it started and of its finished children, s (user +
    system, all threads)."""
    own, children = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@contextlib.contextmanager
def logged(
    log_path: str | os.PathLike | None, name: str, threads: int | None = None
) -> Iterator[logging.Logger]:
    """Send logging and stderr (tqdm progress bars) to ``log_path`` for the duration of a stage,
    with the BLAS and OpenMP pools limited to the rule's threads.

    SIGTERM (a cancelled or timed-out cluster job, a stopped run) exits through ``SystemExit``,
    so that the stage's ``finally`` clauses run (``write_dataset`` removes its temporary file)
    and the log says where the stage was.

    Parameters
    ----------
    log_path : path-like or None
        The rule's log file; None logs to stderr.
    name : str
        Name of the stage, for the log lines.
    threads : int, optional
        Threads the rule declares (``snakemake.threads``): the BLAS/OpenMP pools use at most
        as many, so a job does not use more cores than the scheduler gave it (the stages pass the
        same number to their FFTs as ``workers``). None leaves the pools as they are.

    Yields
    ------
    logging.Logger
        Logger of the stage.
    """
    stream = open(log_path, "w", buffering=1) if log_path else sys.stderr  # noqa: SIM115
    old_stderr = sys.stderr
    sys.stderr = stream
    handler = logging.StreamHandler(stream)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(logging.INFO)
    logger = logging.getLogger(f"lgswfs.{name}")
    t0, c0 = time.perf_counter(), time.process_time()
    limits = threadpool_limits(threads) if threads else contextlib.nullcontext()
    logger.info("start" + (f" ({threads} threads)" if threads else ""))
    main = threading.current_thread() is threading.main_thread()
    old_sigterm = signal.signal(signal.SIGTERM, _terminated) if main else None
    try:
        with limits:
            yield logger
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        logger.info(
            "done in %.1f s, CPU %.1f s (%.2f cores); process CPU %.1f s",
            wall,
            cpu,
            cpu / max(wall, 1e-9),
            process_cpu_seconds(),
        )
    except BaseException:
        logger.exception("failed after %.1f s", time.perf_counter() - t0)
        raise
    finally:
        if main:
            signal.signal(signal.SIGTERM, old_sigterm)
        root.removeHandler(handler)
        sys.stderr = old_stderr
        if log_path:
            stream.close()
