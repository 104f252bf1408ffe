"""`eectl robustness`: the plan of a robot file run on many plants whose parameters are off
(Monte Carlo, issue 15, parts 3 and 4), open loop and re-planned, on Dask.

The plan, the model and the plants' dynamics are derived once, here: the plants' B, h, J are
compiled with a factor per link mass, inertia and length as extra arguments (a link's COM
distance scales with its length), so that each trial is a numeric simulation only.  What the
workers get pickles as numbers and generated source (`eectl.model.numeric.Compiled`), never a sympy
object.  Trial i draws its factors from a generator seeded by (seed, i): the results do not
depend on the number of workers nor on the order in which they finish.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace

import numpy as np
import sympy

from eectl import options as checks
from eectl.analysis.linearization import linearize
from eectl.defaults import GRID
from eectl.errors import BadInputError, OptionError, RobotFileError
from eectl.model.dynamics import derive
from eectl.model.numeric import full_model
from eectl.model.robot import load_robot
from eectl.pipeline import cached_analysis, cached_steer
from eectl.steering import plan as plans
from eectl.steering.budget import Budget
from eectl.steering.model import NumericModel
from eectl.steering.plant import Execution, Plant
from eectl.steering.replan import replanned_run
from eectl.steering.request import SteerOptions, resolve_options
from eectl.steering.simulation import execute

#: Largest relative parameter error accepted (factors in [1 - p, 1 + p]; 1 - p stays > 0.5).
MAX_PERTURB = checks.REALS["perturb"][1]


@dataclass(frozen=True)
class Family:
    """B, h, J of the plants as a numpy function of (q, q', factors), and the factors' names."""

    full: object  # eectl.model.numeric.Compiled
    names: tuple[str, ...]

    def plant(self, factors):
        """The plant of these factors (`eectl.steering.plant.Plant`)."""
        return Plant(self.full, tuple(float(f) for f in factors))


def family(robot) -> Family:
    """The robot's dynamics with a factor on every link mass, inertia and length."""
    if robot.joints is None:
        raise BadInputError(
            f"{robot.path}: an explicit model has no link parameters to perturb; give a [[joints]] chain"
        )
    joints, names, symbols = [], [], []
    for joint in robot.joints:
        link, scaled = joint.link, {}
        for field, others in (("mass", ()), ("inertia", ()), ("length", ("com",))):
            if sympy.sympify(getattr(link, field)) != 0:
                k = sympy.Symbol(f"k_{field}_{joint.name}", real=True)  # a [parameters] symbol, value 1
                names.append(f"{field} of {joint.name}")
                symbols.append(k)
                scaled.update({x: getattr(link, x) * k for x in (field, *others)})
        joints.append(replace(joint, link=replace(link, **scaled)))
    factors = tuple((k.name, sympy.Integer(1)) for k in symbols)
    variant = replace(
        robot,
        joints=tuple(joints),
        parameters=robot.parameters + factors,
        content_hash="perturbed:" + robot.content_hash,
    )
    dyn = derive(variant, symbolic=True)  # the factors stay symbols; the file's parameters get their values
    values = {s: v for s, v in dyn.parameters.items() if s not in set(symbols)}
    return Family(full_model(dyn, values, symbols), tuple(names))


def factors(seed: int, trial: int, size: int, perturb: float) -> np.ndarray:
    """The factors of one trial, uniform in [1 - perturb, 1 + perturb]."""
    return np.random.default_rng([seed, trial]).uniform(1 - perturb, 1 + perturb, size)


@dataclass(frozen=True)
class Trials:
    """Everything a worker needs for any trial (numbers and compiled functions only)."""

    model: object  # NumericModel of the plan's partition
    models: dict
    family: Family
    plan: object  # the nominal steering.plan.Plan
    options: object  # SteerOptions
    perturb: float
    seed: int
    replan: bool
    tolerance: float
    max_cycles: int


def trial(task: Trials, i: int) -> dict:
    """Trial i: the plant's factors, the open-loop error and, with re-planning, its error and cycles."""
    k = factors(task.seed, i, len(task.family.names), task.perturb)
    plant = task.family.plant(k)
    o = task.options
    goal = np.asarray(o.goal, float)

    def error(trajectory):
        return float(np.linalg.norm(np.concatenate([trajectory.final_q - goal, trajectory.final_dq])))

    def worst(trajectory):
        return float(np.abs(np.concatenate([trajectory.final_q - goal, trajectory.final_dq])).max())

    out = {"trial": i, "factors": k.tolist()}
    try:
        run = execute(task.model, plant, o.start, o.start_velocity, task.plan.segments, o.dt, task.models)
        out["open_loop"] = {"error": error(run), "largest": worst(run)}
    except Exception as problem:  # noqa: BLE001 - a plant that fails is a trial outcome, counted
        out["open_loop"] = {"error": None, "largest": None, "failed": str(problem)}
    if task.replan:
        try:
            r = replanned_run(
                task.model, task.models, plant, task.plan, o, 0.0, None, False, task.tolerance, task.max_cycles
            )
            out["replanned"] = {
                "error": error(r.trajectory),
                "largest": worst(r.trajectory),
                "reached": r.reached,
                "cycles": sum(h["after"] == "cycle" for h in r.history),
            }
        except Exception as problem:  # noqa: BLE001
            out["replanned"] = {
                "error": None,
                "largest": None,
                "reached": False,
                "cycles": None,
                "failed": str(problem),
            }
    return out


def check(perturb, trials, option="perturb") -> None:
    """Refuse P outside [0, `MAX_PERTURB`) (named as ``option``) and N not an integer in [1, 10^7]."""
    checks.bounded("perturb", perturb, option)
    checks.bounded("trials", trials)


def summary(results, key, tolerance) -> dict:
    """Median, 95th percentile and worst of the final errors (norm) and the fraction of trials whose
    every coordinate and velocity ends within ``tolerance``; failed trials count as not within."""
    rows = [r[key] for r in results]
    errors = np.array([np.inf if x["error"] is None else x["error"] for x in rows])
    largest = np.array([np.inf if x["largest"] is None else x["largest"] for x in rows])
    out = {
        "median": float(np.median(errors)),
        "p95": float(np.percentile(errors, 95)),
        "worst": float(errors.max()),
        "within_tolerance": float(np.mean(largest <= tolerance)),
        "failed": int(sum("failed" in x for x in rows)),
    }
    if key == "replanned":
        cycles = np.array([x["cycles"] for x in rows if x["cycles"] is not None])
        out["cycles"] = {
            "median": float(np.median(cycles)) if cycles.size else None,
            "p95": float(np.percentile(cycles, 95)) if cycles.size else None,
            "max": int(cycles.max()) if cycles.size else None,
        }
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in out.items()}


def robustness(
    path,
    *,
    perturb,
    trials,
    replan=False,
    seed=0,
    tolerance=None,
    max_cycles=None,
    scheduler=None,
    workers=2,
    use_cache=True,
    progress=lambda message, done=None: None,
) -> dict:
    """The robustness.json document: the file's [steer] task planned once (cached), run on
    ``trials`` plants with factors in [1 - perturb, 1 + perturb], open loop and re-planned."""
    given = checks.robustness(
        perturb=perturb,
        trials=trials,
        replan=replan,
        seed=seed,
        tolerance=tolerance,
        max_cycles=max_cycles,
        scheduler=scheduler,
        workers=workers,
    )
    perturb, trials, replan, seed = given["perturb"], given["trials"], given["replan"], given["seed"]
    settings = Execution(
        None,
        replan=replan,
        **{k: v for k, v in (("tolerance", tolerance), ("max_cycles", max_cycles)) if v is not None},
    )
    # Dask: when the study runs, not when its options are checked
    from eectl.studies import cluster

    cluster.check(scheduler)  # one that cannot be used is refused before anything is planned
    robot = load_robot(path)
    with _the_files_task(robot):
        resolve_options(robot)  # the [steer] task checked before anything is computed
    progress("the plants' dynamics, with a factor per link mass, inertia and length")
    fam = family(robot)  # an explicit model is refused before anything is planned
    with _the_files_task(robot):
        nominal = cached_steer(path, use_cache=use_cache, progress=progress)
    dyn = derive(robot)
    forms = {p.passive: p.form for p in nominal_partitions(path, use_cache, progress)}
    doc = nominal.to_document()
    names = {s.passive or nominal.passive for s in nominal.segments} | {nominal.passive}
    budget = Budget()  # the replans' models share it, as a task's do
    models = {
        x: NumericModel.build(
            linearize(dyn, tuple(robot.coordinates.index(c) for c in x)), forms[x], robot.ranges, budget=budget
        )
        for x in names
    }
    the_plan = plans.Plan(nominal.segments, nominal.cycles, nominal.phase1_time, nominal.total_time, None, None, 0.0)
    model = models[nominal.passive]
    given = {k: tuple(v) if isinstance(v, list) else v for k, v in doc["options"].items()}
    given["cycle_time"] = given.pop("cycle_time_used")
    options = SteerOptions(**given)
    task = Trials(
        model,
        models,
        fam,
        the_plan,
        options,
        float(perturb),
        int(seed),
        replan,
        settings.tolerance,
        settings.max_cycles,
    )
    results = cluster.run(
        trial, task, range(trials), scheduler=scheduler, workers=workers, label="trials", progress=progress
    )
    out = {
        "robot": robot.name,
        "content_hash": robot.content_hash,
        "task": {
            "start": doc["start"],
            "goal": doc["goal"],
            "passive": doc["passive"],
            "nominal_error": doc["final_error"],
        },
        "perturb": perturb,
        "trials": trials,
        "seed": seed,
        "factors": list(fam.names),
        "tolerance": settings.tolerance,
        "open_loop": summary(results, "open_loop", settings.tolerance),
        "results": results,
    }
    if replan:
        out["max_cycles"] = settings.max_cycles
        out["replanned"] = summary(results, "replanned", settings.tolerance)
    return out


@contextlib.contextmanager
def _the_files_task(robot):
    """An `OptionError` of planning the file's [steer] task, as an error of the file: this command
    has none of the options of `eectl steer`."""
    try:
        yield
    except OptionError as error:
        problem = BadInputError(error.problem).render(lambda name: f"[steer].{name}")
        raise RobotFileError(robot.path, f"steer.{error.option}", problem) from None


def nominal_partitions(path, use_cache, progress):
    return cached_analysis(
        path, grid=GRID, passive=None, symbolic=False, use_cache=use_cache, progress=progress
    ).admissible
