"""The cached analysis and plan of a robot file, as typed results (`eectl.store.results`).

A cache hit needs only the robot file's bytes: neither sympy nor numpy is
imported on that path.  An entry is used only if it validates against its
schema (`eectl.store.cache.Cache.get`) and is of this very file and these options:
its ``content_hash`` (and a plant's) is the file's sha256, and the options it
records are those asked for; anything else is a miss.
"""

from __future__ import annotations

import hashlib

from eectl.defaults import GRID
from eectl.options import RUN_OPTIONS
from eectl.options import execution as execution_options
from eectl.store import schema
from eectl.store.cache import Cache
from eectl.store.files import read_robot_bytes
from eectl.store.results import Analysis, SteerResult


def cached_analysis(
    path, *, grid, passive, symbolic, conditions=False, use_cache=True, progress=lambda message, done=None: None
) -> Analysis:
    """The analysis of a robot file (its ``analysis.json``), from the cache when possible; with
    ``conditions``, the parameter conditions too (part of the key, recorded only when asked)."""
    content = read_robot_bytes(path)
    options = {"grid": grid, "passive": list(passive) if passive else None, "symbolic": symbolic}
    options |= {"conditions": True} if conditions else {}
    cache = Cache(enabled=use_cache)
    key = cache.key("analysis", content, options)
    doc = cache.get(key, schema.AnalysisDocument())
    if doc is not None and not (same_file(doc, content) and doc["options"] == options):
        doc = None
    if doc is None:
        # sympy and numpy: on a cache miss only
        from eectl.analysis.analyze import AnalysisOptions, analyze
        from eectl.model.robot import load_robot

        robot = load_robot(path)
        doc = analyze(robot, AnalysisOptions(grid, passive, symbolic, conditions), progress)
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
    if entry is not None and not (same_file(entry["steer"], content) and _same_plant(entry["steer"], plant_hash, run)):
        entry = None
    if entry is None:
        # sympy and numpy: on a cache miss only
        from eectl.model.robot import load_robot
        from eectl.steering.request import check_steerable, resolve_options
        from eectl.steering.run import run_steer

        robot = load_robot(path)
        check_steerable(robot)
        options = resolve_options(robot, **given)
        execution = None
        if plant is not None or run:  # the plant file read and checked before anything is computed
            # sympy and numpy: on a cache miss only
            from eectl.steering.plant import Execution, load_plant

            execution = Execution(None if plant is None else load_plant(plant, robot), **run)
        analysis = cached_analysis(
            path, grid=GRID, passive=None, symbolic=False, use_cache=use_cache, progress=progress
        )
        doc, csv, timing = run_steer(robot, analysis, options, progress, execution)
        entry = {"steer": doc, "trajectory_csv": csv, "timing": timing}
        cache.put(key, entry)
    else:
        progress("plan read from the cache")
        entry["timing"] = {**entry["timing"], "cached": True}
    return SteerResult.from_document(
        {**entry["steer"], "robot_file": str(path)}, entry["trajectory_csv"], entry["timing"]
    )


def same_file(doc, content: bytes) -> bool:
    """Whether ``doc`` is a document of the robot file of these bytes."""
    return doc["content_hash"] == hashlib.sha256(content).hexdigest()


def _same_plant(doc, plant_hash, run) -> bool:
    """Whether the plan ``doc`` was run as asked: executed exactly when a plant or a run option is
    given, on the plant file of sha256 ``plant_hash`` (None: on the model itself)."""
    execution = doc.get("execution")
    if execution is None:
        return plant_hash is None and not run
    return (execution["plant"] or {}).get("content_hash") == plant_hash
