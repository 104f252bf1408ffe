"""Independent pieces of one computation in forked worker processes (the partitions of a large robot).

Each worker inherits the parent's derived model by ``fork``: nothing is pickled but the items and
the results, so the symbolic objects (sympy expressions, FLINT ring elements) never cross a process
boundary.  Workers have no deadline of their own: the parent's (`eectl.budget.deadline`) stops the
pool, whose workers are then terminated.
"""

from __future__ import annotations

import multiprocessing
import os

#: Fewer items than this run in the calling process (a fork and its results cost about 50 ms).
AT_LEAST = 4

_FUNCTION = None  # the function of the running `forked_map`, inherited by its workers


def workers(items: int) -> int:
    """Worker processes for ``items`` pieces: one per available core, at most one per item; 1 (no
    worker) for fewer than AT_LEAST items, inside a daemonic process, or with EECTL_WORKERS=1."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    cores = min(cores, int(os.environ.get("EECTL_WORKERS", cores)))
    if (
        items < AT_LEAST
        or multiprocessing.current_process().daemon
        or "fork" not in multiprocessing.get_all_start_methods()
    ):
        return 1
    return max(1, min(cores, items))


def forked_map(function, items, processes: int, done=lambda count: None) -> list:
    """[function(item) for item in items], computed in ``processes`` forked workers, in order;
    ``done(count)`` as each result arrives."""
    global _FUNCTION
    _FUNCTION = function
    try:
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            out = []
            for result in pool.imap(_call, items):
                out.append(result)
                done(len(out))
            return out
    finally:
        _FUNCTION = None


def _call(item):
    return _FUNCTION(item)
