"""Independent pieces of one computation in forked worker processes (the partitions of a robot).

Each worker inherits the parent's derived model by ``fork``: nothing is pickled but the items and
the results, so the symbolic objects (sympy expressions, FLINT ring elements) never cross a process
boundary.  Workers have no deadline of their own: the parent's (`eectl.limits.deadline`) stops the
pool, whose workers are then terminated.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import threading

_FUNCTION = None  # the function of the running `forked_map`, inherited by its workers


def workers(items: int) -> int:
    """Worker processes for ``items`` pieces: one per available core, at most one per item; 1 (no
    worker) inside a process multiprocessing started (a pool's worker, daemonic or not, such as
    those of `eectl report --all`: its siblings have the cores already), without ``fork``, while
    other threads run (a fork copies the locks they hold), or with EECTL_WORKERS=1."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    cores = min(cores, int(os.environ.get("EECTL_WORKERS", cores)))
    forking = "fork" in multiprocessing.get_all_start_methods() and multiprocessing.parent_process() is None
    return max(1, min(cores, items)) if forking and threading.active_count() == 1 else 1


def forked_map(function, items, processes: int, meanwhile=lambda: None) -> tuple[list, object]:
    """([function(item) for item in items], meanwhile()): the items computed in ``processes``
    forked workers, in order, while this process computes ``meanwhile()``.  Where the last item
    would run alone (one more than a multiple of ``processes``), this process computes the first
    one itself before ``meanwhile()``: its caches are warm, and no core idles at the end (a 3-joint
    chain's three partitions on 2 cores: 1.61 s to 1.52 s, median of 9 alternated runs).

    The parent's objects are frozen (`gc.freeze`) while the workers run, as Python's manual advises
    before a fork: a worker's garbage collections would otherwise walk all it inherited, writing to
    each object and so copying every page of the derived model (a 3-joint chain's analysis: 1.83 s
    to 1.68 s, median of 7 alternated runs)."""
    global _FUNCTION
    _FUNCTION = function
    items = list(items)
    here = items[:1] if len(items) > 1 and len(items) % processes == 1 else []
    gc.freeze()  # the workers' collections leave the inherited objects alone: no copy-on-write
    try:
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            pending = pool.map_async(_call, items[len(here) :], chunksize=1)
            mine = [function(item) for item in here]
            other = meanwhile()
            return mine + pending.get(), other
    finally:
        gc.unfreeze()
        _FUNCTION = None


def _call(item):
    return _FUNCTION(item)
