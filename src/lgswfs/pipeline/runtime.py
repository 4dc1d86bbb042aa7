"""What a pipeline script needs around a stage: logging to the rule's log file, thread counts,
a clean exit on SIGTERM."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator

from threadpoolctl import threadpool_limits


def _terminated(signum, frame):
    raise SystemExit(128 + signum)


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
    t0 = time.perf_counter()
    limits = threadpool_limits(threads) if threads else contextlib.nullcontext()
    logger.info("start" + (f" ({threads} threads)" if threads else ""))
    main = threading.current_thread() is threading.main_thread()
    old_sigterm = signal.signal(signal.SIGTERM, _terminated) if main else None
    try:
        with limits:
            yield logger
        logger.info("done in %.1f s", time.perf_counter() - t0)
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
