"""Independent seeded tasks run in spawned worker processes (private).

A chapter of ``cinav reproduce`` or a benchmark that runs many independent, seeded pieces
of work (one simulated walk and its rows, one experiment) hands them here. Each task is a
module-level function and its arguments, so it can be sent to a ``spawn`` worker (nothing
is inherited from the parent's threads, numba's included). The results come back in the
tasks' order and do not depend on the number of workers: only the seconds measured inside
each task do.

The pool is terminated on the way out, also on an error, Ctrl-C or SIGTERM in the parent
(``cinav``'s handler turns SIGTERM into an exception), so no worker outlives the run.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

from cinav._checks import check_int
from cinav.errors import ConfigError

__all__ = ["available_cores", "run_tasks"]


def available_cores() -> int:
    """The cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def run_tasks(
    tasks: Sequence[tuple[Callable[..., Any], tuple[Any, ...]]],
    *,
    workers: int | None = None,
    order: Sequence[int] | None = None,
) -> list[Any]:
    """``[fn(*args) for fn, args in tasks]``, in up to ``workers`` processes.

    Parameters
    ----------
    tasks : sequence of (function, arguments)
        Module-level functions (picklable) and their arguments.
    workers : int, optional
        Processes to use (None: :func:`available_cores`); 1, or a single task, runs them
        here, one after another.
    order : sequence of int, optional
        The order to start the tasks in (e.g. the longest first); default their own.
    """
    n = len(tasks)
    workers = available_cores() if workers is None else check_int("workers", workers, low=1)
    workers = min(workers, n)
    if workers <= 1:
        return [fn(*args) for fn, args in tasks]
    import multiprocessing

    start = list(range(n)) if order is None else [int(i) for i in order]
    if sorted(start) != list(range(n)):
        raise ConfigError(f"order: expected a permutation of range({n}), got {list(order or [])}")
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(workers) as pool:  # __exit__ terminates the workers, also on an error
        pending = {i: pool.apply_async(tasks[i][0], tasks[i][1]) for i in start}
        return [pending[i].get() for i in range(n)]
