"""Threads for the compiled batch loops (laser, waypoints, expert), one setting per process.

Each batch loop over cars is compiled twice from one per-car body: a plain loop and a
``numba.prange`` loop. The plain one runs unless :func:`compiled_threads` asks for more than
one thread, so a process that never asks starts no thread pool and stays safe to fork (the
DataLoader's workers label samples with the expert). Every car's arithmetic is the same in both:
the results do not depend on the thread count.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

from neural_rmp import compiled

_threads = 1


@contextmanager
def compiled_threads(count: int) -> Iterator[int]:
    """Run the batch loops on ``count`` threads inside the block (at most numba's pool size;
    1 without numba)."""
    global _threads
    count = max(1, min(int(count), compiled.pool_size()))
    before, before_numba = _threads, compiled.get_num_threads()
    _threads = count
    compiled.set_num_threads(count)
    try:
        yield count
    finally:
        _threads = before
        compiled.set_num_threads(before_numba)


def pick(serial: Callable, parallel: Callable) -> Callable:
    """The serial or the parallel compiled loop, as the current setting asks."""
    return parallel if _threads > 1 else serial


def usable_cores() -> int:
    """CPU cores this process may run on (its affinity mask; ``os.cpu_count()`` elsewhere)."""
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def job_count(value: int | str) -> int:
    """A config's ``n_jobs``: ``auto`` is every usable core, an integer >= 1 itself."""
    if str(value) == "auto":
        return usable_cores()
    count = int(value)
    if count < 1:
        raise ValueError(f"n_jobs must be auto or an integer >= 1, got {value!r}")
    return count
