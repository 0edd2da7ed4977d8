"""The local process pool of ``mobo compare``, ``sweep`` and ``barn``, and how it stops.

Workers run one thread each (the processes are the parallelism) and ignore SIGINT: a
Ctrl-C in a terminal reaches the whole process group, and only the parent decides what
happens. When the parent stops consuming before the end (Ctrl-C, an episode that raised, a
consumer that closes the generator), queued work is cancelled and the running episodes are
dropped: the worker processes are terminated, so stopping takes well under a second
instead of waiting for every queued episode. Episodes are pure and seeded, so a dropped
episode is simply run again next time (``mobo sweep`` resumes from its results file).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: Seconds to wait for a terminated worker to exit.
JOIN_TIMEOUT = 5.0


def worker_init() -> None:
    """Set up a worker process: one BLAS/OpenMP thread, SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def _stop(ex: ProcessPoolExecutor) -> None:
    """Cancel queued work and terminate the workers (their running work is dropped)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(JOIN_TIMEOUT)
    ex.shutdown(wait=True)


def imap_unordered(fn: Callable[[T], R], items: Sequence[T],
                   n_jobs: int) -> Generator[tuple[int, R], None, None]:
    """Yield ``(index, fn(item))`` as the items finish in ``n_jobs`` worker processes.

    Args:
        fn: a picklable function (its exceptions must pickle: every ``MoboError`` does).
        items: the inputs.
        n_jobs: worker processes (>= 1).

    Raises:
        Exception: the first exception an item raised (the pool is stopped first).

    """
    ex = ProcessPoolExecutor(n_jobs, initializer=worker_init)
    finished = False
    try:
        futs: dict[Future[Any], int] = {ex.submit(fn, it): i for i, it in enumerate(items)}
        pending = set(futs)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield futs[f], f.result()
        finished = True
    finally:
        if finished:
            ex.shutdown(wait=True)
        else:
            _stop(ex)
