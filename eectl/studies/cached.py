"""The studies' cached steps: robustness.json and sweep.json of a robot file, from the cache when possible.

As in `eectl.pipeline`, a cache hit needs only the robot file's bytes: the studies themselves
(sympy, numpy) are imported on a miss only.  An entry is used only if it validates against its
schema, is of this very file and records the options asked for.
"""

from __future__ import annotations

from eectl.options import robustness as checked_robustness
from eectl.pipeline import same_file
from eectl.store import schema
from eectl.store.cache import Cache
from eectl.store.files import read_robot_bytes
from eectl.store.study_results import RobustnessResult, SweepResult


def cached_robustness(path, *, use_cache=True, progress=lambda message, done=None: None, **options) -> RobustnessResult:
    """The robustness study (`eectl.studies.robustness.robustness`), from the cache when possible.

    The key leaves out ``scheduler`` and ``workers``: the results do not depend on them.  Bad
    options are refused before the key is made (`eectl.options.robustness`)."""
    options = checked_robustness(**options)
    keyed = {k: v for k, v in sorted(options.items()) if k not in ("scheduler", "workers") and v is not None}

    def compute():
        from eectl.studies.robustness import robustness  # sympy and numpy: on a cache miss only

        return robustness(path, use_cache=use_cache, progress=progress, **options)

    def asked(doc):
        recorded = {k: doc[k] for k in ("perturb", "trials", "seed", "tolerance", "max_cycles") if k in doc}
        recorded["replan"] = "replanned" in doc  # max_cycles is recorded with it only
        return all(recorded[k] == v for k, v in keyed.items() if k in recorded)

    doc = _cached_study("robustness", path, keyed, schema.RobustnessDocument(), asked, use_cache, progress, compute)
    return RobustnessResult.from_document(doc)


def cached_sweep(
    path, params, *, exact=False, use_cache=True, progress=lambda message, done=None: None, **options
) -> SweepResult:
    """The sweep of ``params`` [(name, lo, hi, N)] (`eectl.studies.sweep.sweep`), cached alike."""

    def compute():
        from eectl.studies.sweep import sweep  # sympy and numpy: on a cache miss only

        return sweep(path, params, exact=exact, progress=progress, **options)

    def asked(doc):
        swept = [(p["name"], p["values"][0], p["values"][-1], len(p["values"])) for p in doc["parameters"]]
        return doc["exact"] == bool(exact) and swept == [(n, lo, hi if k > 1 else lo, k) for n, lo, hi, k in params]

    keyed = {"params": [list(p) for p in params], **({"exact": True} if exact else {})}
    doc = _cached_study("sweep", path, keyed, schema.SweepDocument(), asked, use_cache, progress, compute)
    return SweepResult.from_document(doc)


def _cached_study(kind, path, keyed, document, asked, use_cache, progress, compute) -> dict:
    """The study ``kind`` from the cache if its entry validates as ``document``, is of this file
    and ``asked(doc)`` (its recorded options are those asked for), else ``compute()``, cached."""
    cache = Cache(enabled=use_cache)
    content = read_robot_bytes(path)
    key = cache.key(kind, content, keyed)
    doc = cache.get(key, document)
    if doc is not None and not (same_file(doc, content) and asked(doc)):
        doc = None
    if doc is None:
        doc = compute()
        cache.put(key, doc)
    else:
        progress(f"the {kind} study read from the cache")
    return doc
