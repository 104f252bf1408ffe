"""The shared, cached steps of the three commands, as typed results (`eectl.store.results`).

A cache hit needs only the robot file's bytes: neither sympy nor numpy is
imported on that path.  An entry is used only if it validates against its
schema (`eectl.store.cache.Cache.get`) and is of this very file and these options:
its ``content_hash`` (and a plant's) is the file's sha256, and the options it
records are those asked for; anything else is a miss.
"""

from __future__ import annotations

import hashlib

from eectl.options import RUN_OPTIONS
from eectl.options import execution as execution_options
from eectl.options import robustness as checked_robustness
from eectl.store import schema
from eectl.store.cache import Cache
from eectl.store.files import read_robot_bytes
from eectl.store.results import Analysis, SteerResult


def cached_analysis(
    path, *, grid, passive, symbolic, use_cache=True, progress=lambda message, done=None: None
) -> Analysis:
    """The analysis of a robot file (its ``analysis.json``), from the cache when possible."""
    content = read_robot_bytes(path)
    options = {"grid": grid, "passive": list(passive) if passive else None, "symbolic": symbolic}
    cache = Cache(enabled=use_cache)
    key = cache.key("analysis", content, options)
    doc = cache.get(key, schema.AnalysisDocument())
    if doc is not None and not (_of(doc, content) and doc["options"] == options):
        doc = None
    if doc is None:
        from eectl.analysis.analyze import AnalysisOptions, analyze
        from eectl.model.robot import load_robot

        robot = load_robot(path)
        doc = analyze(robot, AnalysisOptions(grid, passive, symbolic), progress)
        cache.put(key, doc)
    else:
        progress("analysis read from the cache")
    return Analysis.from_document({**doc, "robot_file": str(path)})


def cached_steer(path, *, use_cache=True, progress=lambda message, done=None: None, **given) -> SteerResult:
    """The plan of a robot file (steer.json, trajectory.csv), from the cache when possible.

    The key is the file's content with the options as given (the file holds the
    defaults), so that a cache hit needs neither the robot nor sympy.
    """
    content = read_robot_bytes(path)
    cache = Cache(enabled=use_cache)
    given = {k: v for k, v in given.items() if v is not None and v is not False}  # as left out
    plant = given.pop("plant", None)
    run = execution_options({k: given.pop(k) for k in RUN_OPTIONS if k in given})
    plant_hash = hashlib.sha256(read_robot_bytes(plant)).hexdigest() if plant else None
    keyed = {**given, **run, **({"plant": plant_hash} if plant else {})}
    key = cache.key("steer", content, {k: list(v) if isinstance(v, tuple) else v for k, v in sorted(keyed.items())})
    entry = cache.get(key, schema.SteerEntry())
    if entry is not None and not (_of(entry["steer"], content) and _same_plant(entry["steer"], plant_hash, run)):
        entry = None
    if entry is None:
        from eectl.model.robot import load_robot
        from eectl.steering.run import resolve_options, run_steer

        robot = load_robot(path)
        options = resolve_options(robot, **given)
        execution = None
        if plant is not None or run:  # the plant file read and checked before anything is computed
            from eectl.steering.plant import Execution, load_plant

            execution = Execution(None if plant is None else load_plant(plant, robot), **run)
        analysis = cached_analysis(path, grid=101, passive=None, symbolic=False, use_cache=use_cache, progress=progress)
        doc, csv, timing = run_steer(robot, analysis, options, progress, execution)
        entry = {"steer": doc, "trajectory_csv": csv, "timing": timing}
        cache.put(key, entry)
    else:
        progress("plan read from the cache")
        entry["timing"] = {**entry["timing"], "cached": True}
    return SteerResult.from_document(
        {**entry["steer"], "robot_file": str(path)}, entry["trajectory_csv"], entry["timing"]
    )


def _of(doc, content: bytes) -> bool:
    """Whether ``doc`` is a document of the robot file of these bytes."""
    return doc["content_hash"] == hashlib.sha256(content).hexdigest()


def _same_plant(doc, plant_hash, run) -> bool:
    """Whether the plan ``doc`` was run as asked: executed exactly when a plant or a run option is
    given, on the plant file of sha256 ``plant_hash`` (None: on the model itself)."""
    execution = doc.get("execution")
    if execution is None:
        return plant_hash is None and not run
    return (execution["plant"] or {}).get("content_hash") == plant_hash


def cached_robustness(path, *, use_cache=True, progress=lambda message, done=None: None, **options) -> dict:
    """The robustness.json document (`eectl.studies.robustness.robustness`), from the cache when possible.

    The key leaves out ``scheduler`` and ``workers``: the results do not depend on them.  Bad
    options are refused before the key is made (`eectl.options.robustness`)."""
    options = checked_robustness(**options)
    keyed = {k: v for k, v in sorted(options.items()) if k not in ("scheduler", "workers") and v is not None}

    def compute():
        from eectl.studies.robustness import robustness

        return robustness(path, use_cache=use_cache, progress=progress, **options)

    def asked(doc):
        recorded = {k: doc[k] for k in ("perturb", "trials", "seed", "tolerance", "max_cycles") if k in doc}
        recorded["replan"] = "replanned" in doc  # max_cycles is recorded with it only
        return all(recorded[k] == v for k, v in keyed.items() if k in recorded)

    return _cached_study("robustness", path, keyed, schema.RobustnessDocument(), asked, use_cache, progress, compute)


def cached_sweep(
    path, params, *, exact=False, use_cache=True, progress=lambda message, done=None: None, **options
) -> dict:
    """The sweep.json document of ``params`` [(name, lo, hi, N)] (`eectl.studies.sweep.sweep`), cached alike."""

    def compute():
        from eectl.studies.sweep import sweep

        return sweep(path, params, exact=exact, progress=progress, **options)

    def asked(doc):
        swept = [(p["name"], p["values"][0], p["values"][-1], len(p["values"])) for p in doc["parameters"]]
        return doc["exact"] == bool(exact) and swept == [(n, lo, hi if k > 1 else lo, k) for n, lo, hi, k in params]

    keyed = {"params": [list(p) for p in params], **({"exact": True} if exact else {})}
    return _cached_study("sweep", path, keyed, schema.SweepDocument(), asked, use_cache, progress, compute)


def _cached_study(kind, path, keyed, document, asked, use_cache, progress, compute) -> dict:
    """The study ``kind`` from the cache if its entry validates as ``document``, is of this file
    and ``asked(doc)`` (its recorded options are those asked for), else ``compute()``, cached."""
    cache = Cache(enabled=use_cache)
    content = read_robot_bytes(path)
    key = cache.key(kind, content, keyed)
    doc = cache.get(key, document)
    if doc is not None and not (_of(doc, content) and asked(doc)):
        doc = None
    if doc is None:
        doc = compute()
        cache.put(key, doc)
    else:
        progress(f"the {kind} study read from the cache")
    return doc
