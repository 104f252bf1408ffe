"""`eectl steer`: choose the partition, plan, verify on the full model, build steer.json."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from functools import partial

import numpy as np

from eectl.analysis.linearization import linearize
from eectl.errors import ComputationError, OptionError, RobotFileError, SingularConfigurationError, UnreachableGoalError
from eectl.limits import MAX_SAMPLES
from eectl.model.dynamics import derive
from eectl.model.robot import Robot
from eectl.options import bounded
from eectl.steering.budget import Budget
from eectl.steering.coasts import coast_again
from eectl.steering.constants import (
    CROSSING_BUDGET,
    FORM_PREFERENCE,
    GOAL_TOL,
    OPTION_LIMITS,
    REFINE_TOL,
    SHOOTING_BUDGET,
    SINGULAR_TOL,
    SWITCH_WEIGHT,
)
from eectl.steering.crossing import crossing_plan
from eectl.steering.cycle import IntegrationError, State, amplitudes, cycle_pieces, propagate
from eectl.steering.gravity import equilibrium_problem, gravity_plan, residual
from eectl.steering.meeting import flow_many
from eectl.steering.model import NumericModel
from eectl.steering.phase1 import phase1_pieces
from eectl.steering.plan import Segment, Short, Task, path_margin, then, timed
from eectl.steering.planner import plan
from eectl.steering.plant import Plant
from eectl.steering.replan import replanned_run
from eectl.steering.route import SeparatedRegions
from eectl.steering.shares import Shares, weight
from eectl.steering.simulation import execute, simulate
from eectl.steering.switching import switching_plan
from eectl.store.results import Analysis
from eectl.store.schema import trajectory_header
from eectl.version import __version__


@dataclass(frozen=True)
class SteerOptions:
    """Everything that changes the result of `eectl steer` (resolved from the CLI and [steer])."""

    start: tuple[float, ...]
    start_velocity: tuple[float, ...]
    goal: tuple[float, ...]
    passive: tuple[str, ...] | None
    cycle_time: float
    max_accel: tuple[float, ...]
    phase1_gain: tuple[float, ...]
    dt: float = 0.01
    fastest: bool = False


def resolve_options(robot: Robot, **given) -> SteerOptions:
    """Command-line values over the file's [steer] table over the defaults; checks lengths.

    A start given without a start velocity starts at rest: the file's
    start_velocity belongs to the file's start.
    """
    n, m, d = robot.n, robot.m, robot.steer

    def pick(name, default):
        value = given.get(name)
        return value if value is not None else (getattr(d, name) if getattr(d, name) is not None else default)

    if given.get("start") is not None and given.get("start_velocity") is None:
        given = {**given, "start_velocity": (0.0,) * n}  # the file's start velocity goes with its start
    goal = pick("goal", None)
    if goal is None:
        raise OptionError("goal", "no goal given, and the robot file has no [steer].goal")
    max_accel = pick("max_accel", (1.0,) * m)
    options = SteerOptions(
        start=tuple(pick("start", (0.0,) * n)),
        start_velocity=tuple(pick("start_velocity", (0.0,) * n)),
        goal=tuple(goal),
        passive=pick("passive", None),
        cycle_time=float(pick("cycle_time", 8.0)),
        max_accel=tuple(max_accel),
        phase1_gain=tuple(pick("phase1_gain", max_accel)),
        dt=float(given["dt"] if given.get("dt") is not None else 0.01),
        fastest=bool(given.get("fastest")),
    )
    for name, length in [("start", n), ("start_velocity", n), ("goal", n), ("max_accel", m), ("phase1_gain", m)]:
        value = getattr(options, name)
        if len(value) != length:
            raise OptionError(name, f"expected {length} values, got {len(value)}")
        if not all(np.isfinite(value)) or max(abs(x) for x in value) > OPTION_LIMITS[name][1]:
            raise OptionError(name, f"values must be finite, at most {OPTION_LIMITS[name][1]:g} in size")
    for name in ("max_accel", "phase1_gain"):
        if min(getattr(options, name)) < OPTION_LIMITS[name][0]:
            raise OptionError(name, f"values must be at least {OPTION_LIMITS[name][0]:g}")
    for name in ("cycle_time", "dt"):  # the file's cycle time too
        bounded(name, getattr(options, name))
    if options.cycle_time / options.dt > MAX_SAMPLES:
        raise OptionError(
            "dt",
            f"one cycle of {{cycle_time}} would take {options.cycle_time / options.dt:.3g} samples "
            f"(at most {MAX_SAMPLES:,} in all); use a larger {{dt}}",
        )
    if options.passive is not None:
        robot.passive_indices(options.passive)
    return options


def check_steerable(robot: Robot) -> None:
    """Refuse, before any computation, a robot the cycles of Sect. 5 cannot steer: a rectangular cycle
    moves two active coordinates (m = 2) to displace one passive coordinate (n - m = 1)."""
    n, m = robot.n, robot.m
    if n - m != 1 or m != 2:
        need = "two inputs" if m < 2 else "m = 2 inputs and one passive coordinate"
        raise ComputationError(
            f"the rectangular cycles of Sect. 5 (phase 2) need {need}; this robot has n = {n}, m = {m} "
            f"(its structure is decided by eectl analyze)"
        )


def run_steer(
    robot: Robot, analysis: Analysis, options: SteerOptions, progress=lambda message, done=None: None, execution=None
):
    """Plan and verify; return (the steer.json document, the trajectory.csv text, seconds by step).

    With an `Execution`, the verified plan is then run on its plant (or on the model, with noise
    or a sampled controller): steer.json gains ``execution`` with the end state reached there, and
    trajectory.csv is that run.  The timings stay out of steer.json, so that the same task gives
    the same document."""
    check_steerable(robot)
    progress(f"building the numeric models of {robot.name}")
    t_model = time.perf_counter()
    plant = None if execution is None else Plant.of(execution.plant or robot, robot)  # bad input first
    dyn = derive(robot)
    candidates = _candidates(robot, analysis, options)
    forms = {p.passive: p.form for p in analysis.admissible}
    budget, models = Budget(), {}  # the task's models share one budget
    turns = [i for i, joint in enumerate(robot.joints or ()) if joint.type == "revolute"]

    def model_of(names):  # built on first use: a task planned in the given partition builds one
        if names not in models:
            passive = robot.passive_indices(names)
            models[names] = NumericModel.build(linearize(dyn, passive), forms[names], robot.ranges, turns, budget)
        return models[names]

    for names, _ in candidates:
        model_of(names)
    candidates, tried = _equilibria(robot, candidates, models, options)
    forms = {k: form for k, form in forms.items() if options.passive is not None or k in dict(candidates)}
    model_s = time.perf_counter() - t_model

    t_plan = time.perf_counter()
    start = State(np.array(options.start, float), np.array(options.start_velocity, float))
    plans, failures = {}, []
    special = [k for k, form in forms.items() if form != "general"]
    # change partition on the way, if need be: among the triangular and Caplygin partitions, or
    # among the general ones where the robot has no other (its last partition's cycles then
    # need the general form's search, after every partition has been tried alone)
    switchable = special or list(forms)
    switching = options.passive is None and len(switchable) > 1
    # shared by the partitions: a general-form search cannot run for minutes
    shares = _shares(budget, candidates, models, start, options, len(switchable) > 1, len(forms) > len(switchable))
    with budget.shooting(suggest_passive=bool(special)):
        for names, form in candidates:
            if not plans and switching and form == "general" and special:  # before the general form's searches
                with shares.share("switching"):
                    _switch({k: models[k] for k in special}, start, options, failures, plans)
                switching = False
            if plans and (form == "general" or FORM_PREFERENCE[form] > min(FORM_PREFERENCE[forms[k]] for k in plans)):
                break  # a plan in a preferred form exists, or any plan before a general form's search
            progress(f"planning with q_b = ({', '.join(names)}), {form} form")
            model, problem = models[names], None
            with shares.share(names) as step:
                _check_phase1_length(model, start, options)
                problem = _singular(model, start.q, options.goal)
                if problem is None:
                    try:
                        plans[names] = _plan(model, start, options)
                    except UnreachableGoalError as error:
                        problem = error
                    except IntegrationError as error:
                        problem = UnreachableGoalError(
                            f"the reduced model could not be integrated along the plan ({error})"
                        )
                if problem and form != "general" and _across(problem, model, start, options):
                    # the start's q_a and the goal's are apart, for this partition's feedback: other
                    # partitions take q_a across its singular set, and the cycles are this partition's
                    progress(
                        f"planning with q_b = ({', '.join(names)}), crossing its singular set with another partition"
                    )
                    given = options.passive is not None
                    if len(special) > 1 and (given or switching):  # first changing partition on the way
                        _switch(
                            {k: model_of(k) for k in special},
                            start,
                            options,
                            failures,
                            plans,
                            final=names if given else None,
                        )
                        switching = False
                    if names not in plans and (given or not plans):
                        _cross({k: model_of(k) for k in forms}, names, start, options, failures, plans)
                    problem = None if names in plans else problem
            problem = None if names in plans else step.spent or problem
            tried.append(
                {
                    "passive": list(names),
                    "form": form,
                    "margin": plans[names][0].margin if names in plans else None,
                    "problem": None if problem is None else str(problem),
                }
            )
            if problem:
                failures.append((names, problem))
        if not plans and switching:
            with shares.share("switching"):
                _switch({k: model_of(k) for k in switchable}, start, options, failures, plans)
        if not plans and options.passive is None and len(forms) > len(switchable):  # last, with the general ones too
            with shares.share("every partition"):
                _switch({k: model_of(k) for k in forms}, start, options, failures, plans, label="with every partition")
    if not plans:
        raise _no_plan(failures)
    chosen = min(plans, key=lambda k: (FORM_PREFERENCE[forms[k]], -plans[k][0].margin))
    the_plan, cycle_time = plans[chosen]
    switches = any(s.passive is not None for s in the_plan.segments)
    model = models[chosen]
    plan_s = time.perf_counter() - t_plan

    if the_plan.total_time / options.dt > MAX_SAMPLES:
        raise OptionError(
            "dt",
            f"the plan lasts {the_plan.total_time:.6g} s, {the_plan.total_time / options.dt:.3g} "
            f"samples at {{dt}} {options.dt:g} (at most {MAX_SAMPLES:,}); use a larger {{dt}}",
        )
    progress("verifying the plan on the full model (3)")
    t_verify = time.perf_counter()
    trajectory = simulate(model, options.start, options.start_velocity, the_plan.segments, options.dt, models)
    verify_s = time.perf_counter() - t_verify
    goal = np.array(options.goal, float)
    error = _error(trajectory, goal)
    for T, keep in _refinement_times(the_plan) if error > REFINE_TOL else ():
        progress(f"planning again from the full model's state at t = {T:.6g} s")
        refined = _refined(model, chosen, the_plan, trajectory, T, cycle_time, options, keep)
        if refined is not None:  # the same up to T: only the rest is integrated again
            again = simulate(
                model, options.start, options.start_velocity, refined.segments, options.dt, models, (trajectory, T)
            )
            if _error(again, goal) < error:
                the_plan, trajectory, error = refined, again, _error(again, goal)
        if error <= REFINE_TOL:
            break
    verify_s = time.perf_counter() - t_verify
    if not error <= GOAL_TOL:
        raise ComputationError(
            f"the plan misses the goal on the full model by {error:.3g} (more than {GOAL_TOL:g}); "
            "the reduced model predicted "
            f"{np.linalg.norm(np.concatenate([the_plan.predicted.q - goal, the_plan.predicted.dq])):.3g}"
        )
    doc = _document(
        switches,
        robot,
        options,
        model,
        chosen,
        forms[chosen],
        tried,
        the_plan,
        cycle_time,
        trajectory,
        error,
    )
    doc["effort"] = _effort(budget, shares)
    timing = {"model_s": model_s, "plan_s": plan_s, "verify_s": verify_s}
    if execution is not None:
        progress("running the plan on the plant" if execution.plant else "running the plan with noise / sampling")
        t_run = time.perf_counter()

        def measurement():  # the same noise draws for the open-loop and the re-planned run
            return {"noise": execution.noise, "rng": np.random.default_rng(execution.seed), "hold": execution.hold}

        start, segments = (options.start, options.start_velocity), the_plan.segments
        trajectory = open_loop = execute(model, plant, *start, segments, options.dt, models, **measurement())
        if execution.replan:
            run = replanned_run(
                model,
                models,
                plant,
                the_plan,
                options,
                **measurement(),
                tolerance=execution.tolerance,
                max_cycles=execution.max_cycles,
            )
            trajectory = run.trajectory
        doc["execution"] = {
            **execution.document(),
            "final_state": {"q": trajectory.final_q.tolist(), "qd": trajectory.final_dq.tolist()},
            "final_error": _error(trajectory, goal),
            "max_force": trajectory.max_force,
        }
        if execution.replan:  # beside it, the open-loop plan on the same plant
            doc["execution"]["replan"].update(
                reached=run.reached,
                stopped=run.stopped,
                history=list(run.history),
                open_loop_error=_error(open_loop, goal),
            )
        timing["execute_s"] = time.perf_counter() - t_run
    return doc, _csv(robot, trajectory), timing


def _refinement_times(the_plan) -> list[tuple[float, bool]]:
    """Where a plan may be planned again from the full model's state (`_refined`), and whether
    its cycles before its last coast are kept: the start of the coast before the last cycle
    (which may be the end of phase 1), then the end of phase 1 keeping them, then not."""
    if not the_plan.cycles:
        return []
    T1 = the_plan.phase1_time
    coasts = [T for T, _ in _coasts(the_plan) if T > 0]
    last = the_plan.cycles[-1]  # a coast refined is followed by its stopping cycle alone
    coasts = [T for T in coasts if not any(T < c.t0 < last.t0 for c in the_plan.cycles)]
    again = [(T1, True), (T1, False)] if T1 > 0 and T1 not in coasts[:1] else []
    return [(T, False) for T in coasts[:1]] + again  # the coast first: it undoes phase 1's error too


def _coasts(the_plan) -> list[tuple[float, float]]:
    """(start, length) of the intervals of phase 2 with u = 0 between cycles."""
    inside = lambda t: any(c.t0 <= t < c.t0 + c.duration for c in the_plan.cycles)  # noqa: E731
    return [
        (s.t0, s.t1 - s.t0)
        for s in the_plan.segments
        if s.phase == 2 and s.t0 >= the_plan.phase1_time and not any(s.u) and not inside(s.t0)
    ]


def _refined(model, key, the_plan, trajectory, T, cycle_time, options, keep=False):
    """The plan from time T (the end of phase 1 or the start of a coast: q_a at rest at its goal)
    planned again from the full model's (q, q') there (``trajectory``, the plan's verification,
    kept it at the end of every segment), or None if that fails.  The
    reduced model's small errors (a crossing stretch's integration of (9), a long phase 1, a
    cycle) leave q_b' off by ~1e-10, which a long coast turns into a miss of 1e-7; planned from
    the full model's state, the coast starts from the truth.  From the end of phase 1 with
    ``keep``, the cycles before the last coast are kept and only the coast and its stopping cycle
    solved again (`coast_again`; a general form's whole search took 3 s on a 3R)."""
    head = [s for s in the_plan.segments if s.t1 <= T + 1e-12]
    a, goal = list(model.active), np.array(options.goal, float)
    q, dq = (x.copy() for x in trajectory.ends[head[-1].t1][:2])
    phase2 = None
    if T > the_plan.phase1_time:
        q[a], dq[a] = goal[a], 0.0  # as planned (at the end of phase 1 a short phase 1 corrects them)
    coasting = [s for s in the_plan.segments if s.t0 >= T - 1e-12][0]
    last = _as_planned(the_plan.cycles[-1], cycle_time)
    if not any(coasting.u) and not any(T - 1e-12 <= c.t0 < the_plan.cycles[-1].t0 for c in the_plan.cycles):
        # the coast and its stopping cycle, solved again for the speed reached
        phase2 = partial(coast_again, model, last=last, tau=coasting.t1 - coasting.t0)
    elif keep:
        coasts = _coasts(the_plan)
        if len(coasts) != 1 or abs(sum(coasts[0]) - the_plan.cycles[-1].t0) > 1e-9:
            return None  # not cycles, a coast and its stopping cycle
        kept = [_as_planned(c, cycle_time) for c in the_plan.cycles[:-1]]
        phase2 = partial(_kept_then_coast_again, model, kept=kept, last=last, tau=coasts[0][1])
    try:
        tail = plan(model, replace(_task(State(q, dq), options), cycle_time=cycle_time), phase2=phase2)
    except (UnreachableGoalError, IntegrationError):
        return None
    whole = then(head, tail, T, key if any(s.passive is not None for s in head) else None, the_plan.margin)
    if T <= the_plan.phase1_time:
        return whole
    return replace(  # a coast of phase 2: phase 1 and the cycles before it stay as they were
        whole,
        cycles=tuple(c for c in the_plan.cycles if c.t0 < T) + whole.cycles,
        phase1_time=the_plan.phase1_time,
        after_phase1=the_plan.after_phase1,
    )


def _as_planned(cycle, cycle_time):
    """A cycle's amplitudes as `plan` takes them: `Short` where its delta is not the cycle time's."""
    U = amplitudes(*cycle.U, cycle.skew)
    return U if abs(cycle.delta - cycle_time / 4) <= 1e-12 * cycle_time else Short(U, cycle.delta)


def _kept_then_coast_again(model, state, p_goal, delta, U_max, kept, last, tau):
    """Phase 2's amplitudes: the cycles ``kept`` as they were, then the coast and its stopping
    cycle ``last`` solved again from where they end (`coast_again`)."""
    for U in kept:
        state = propagate(model, state, cycle_pieces(*timed(U, delta)))
    return list(kept) + coast_again(model, state, p_goal, delta, U_max, last, tau)


def _error(trajectory, goal) -> float:
    """Norm of (q - q_d, q') at the end, the distance to the goal at rest."""
    return float(np.linalg.norm(np.concatenate([trajectory.final_q - goal, trajectory.final_dq])))


def _candidates(robot, analysis, options):
    """(passive names, form) of the admissible partitions to try, preferred forms first."""
    parts = list(analysis.admissible)
    if options.passive is not None:
        parts = [p for p in parts if sorted(p.passive) == sorted(options.passive)]
        if not parts:
            raise ComputationError(f"q_b = ({', '.join(options.passive)}): the rank condition (5) fails everywhere")
    parts.sort(key=lambda p: FORM_PREFERENCE[p.form])
    return [(p.passive, p.form) for p in parts]


def _check_phase1_length(model, start, options):
    """Refuse, before planning, a phase 1 (closed form) longer than the sample budget allows."""
    a = list(model.active)
    pieces = phase1_pieces(start.q[a], start.dq[a], np.array(options.goal, float)[a], options.phase1_gain)
    T1 = pieces[-1][1] if pieces else 0.0
    if T1 / options.dt > MAX_SAMPLES:
        raise OptionError(
            "phase1_gain",
            f"phase 1 would last {T1:.3g} s, {T1 / options.dt:.3g} samples at {{dt}} "
            f"{options.dt:g} (at most {MAX_SAMPLES:,}); use larger gains or a larger {{dt}}",
        )


def _no_plan(failures) -> ComputationError:
    """The error when no partition gives a plan: the last one's type, each reason once with the
    partitions (or the ways across them, named by a string) it stops."""
    _, last = failures[-1]

    def name(x):
        return x if isinstance(x, str) else f"q_b = ({', '.join(x)})"

    by_problem = {}
    for x, p in failures:
        by_problem.setdefault(p.template, []).append(name(x))
    text = "; ".join(f"{' and '.join(xs)}: {p}" for p, xs in by_problem.items())
    return type(last)(text if len(failures) == 1 else "no partition gives a plan: " + text)


def _equilibria(robot, candidates, models, options):
    """The candidates whose goal is an equilibrium of (9) (`gravity.equilibrium_problem`), and an
    entry of ``partition_choice.candidates`` for each of the others; bad input (the goal, named
    as the user gave it) where no candidate off its singular set at the goal has it as one."""
    goal = np.array(options.goal, float)
    regular = {k: form for k, form in candidates if abs(models[k].det(goal)) > SINGULAR_TOL}
    problems = {k: p for k in regular if (p := equilibrium_problem(models[k], k, goal))}
    if problems and len(problems) == len(regular):
        nearest = problems[min(problems, key=lambda k: residual(models[k], goal))]
        which = nearest if len(problems) == 1 else f"any of its {len(problems)} partitions (the nearest, {nearest})"
        problem = (
            f"the goal q = {np.round(goal, 6).tolist()} is not an equilibrium of (9) for {which}, so q_b cannot "
            "stay there at rest; give a goal where gravity is carried by the active coordinates"
        )
        if robot.steer.goal is not None and tuple(options.goal) == tuple(robot.steer.goal):  # the file's
            raise RobotFileError(robot.path, "steer.goal", problem)
        raise OptionError("goal", problem)
    why = "the goal is not an equilibrium of (9): "
    tried = [{"passive": list(k), "form": regular[k], "margin": None, "problem": why + p} for k, p in problems.items()]
    return [c for c in candidates if c[0] not in problems], tried


def _shares(budget, candidates, models, start, options, switching, every) -> Shares:
    """The shares of the search (`shares.Shares`) when eectl chooses the partition: each candidate's
    by `shares.weight`, then the changes of partition on the way (among the triangular and Caplygin
    partitions if ``switching``, among all of them if ``every``); with a given partition, no limit."""
    if options.passive is not None:
        return Shares(budget, {}, total=float("inf"))
    weights = {k: weight(models[k], form, start.q, options.goal) for k, form in candidates}
    steps = (["switching"] if switching else []) + (["every partition"] if every else [])
    return Shares(budget, {**weights, **{step: SWITCH_WEIGHT[step] for step in steps}})


def _singular(model, q0, goal) -> SingularConfigurationError | None:
    for label, q in (("start", q0), ("goal", np.array(goal, float))):
        value = float(abs(model.det(q)))
        if value <= SINGULAR_TOL:
            return SingularConfigurationError(
                f"the {label} q = {np.round(q, 6).tolist()} is on the singular set of (5) for this "
                f"partition (normalized |det| = {value:.2g}): the feedback (7) is undefined there"
            )
    return None


def _task(start: State, options: SteerOptions) -> Task:
    """The planners' `plan.Task` from ``start`` under ``options``."""
    return Task(start, options.goal, options.cycle_time, options.max_accel, options.phase1_gain)


def _plan(model, start, options):
    """The plan, and the cycle time it uses (with ``fastest``, the shortest cycle time
    whose plan needs no more cycles, at most two, than the first feasible one)."""

    def attempt(T, max_cycles=12):
        return gravity_plan(model, replace(_task(start, options), cycle_time=T, max_cycles=max_cycles))

    if not options.fastest:
        return attempt(options.cycle_time), options.cycle_time

    def feasible(T):
        try:
            return attempt(T, max_cycles=2)
        except UnreachableGoalError:
            return None

    cycle_time = options.cycle_time
    hi = cycle_time
    best = feasible(hi)
    while best is None and hi < 64 * cycle_time:
        hi *= 2
        best = feasible(hi)
    if best is None:
        raise UnreachableGoalError(f"no cycle time up to {hi:g} s reaches the goal in at most two cycles")
    fewest = len(best.cycles)
    lo = 0.0
    while hi - lo > 1e-4 * hi:
        mid = 0.5 * (lo + hi)
        p = feasible(mid)
        if p is not None and len(p.cycles) <= fewest:
            hi, best = mid, p
        else:
            lo = mid
    return best, hi


def _document(switches, robot, options, model, passive, form, tried, the_plan, cycle_time, trajectory, error):
    names = robot.coordinates
    a = [names[i] for i in model.active]
    chosen_reason = (
        "given (--passive or [steer].passive)"
        if options.passive is not None
        else f"{form} form preferred, then the largest smallest |det (5)| along the planned path "
        f"(normalized by its largest value over the joint ranges)"
    )
    if switches:
        chosen_reason = (
            "no one partition's phase 1 keeps off its singular set: the plan changes partition on the "
            "way (each segment's passive names the partition whose feedback drives it), and ends in "
            "this one"
        )
    return {
        "eectl_version": __version__,
        "robot": robot.name,
        "robot_file": robot.path,
        "content_hash": robot.content_hash,
        "coordinates": list(names),
        "inputs": list(robot.inputs),
        "active": a,
        "passive": list(passive),
        "form": form,
        "partition_choice": {"chosen": list(passive), "reason": chosen_reason, "candidates": tried},
        "options": {**asdict(options), "cycle_time_used": cycle_time},
        "start": {"q": list(options.start), "qd": list(options.start_velocity)},
        "goal": {"q": list(options.goal), "qd": [0.0] * robot.n},
        "segments": [_segment_entry(s) for s in the_plan.segments],
        "cycles": [_cycle_entry(model, names, c) for c in the_plan.cycles],
        "phase1_time": the_plan.phase1_time,
        "total_time": the_plan.total_time,
        "after_phase1": {"q": the_plan.after_phase1.q.tolist(), "qd": the_plan.after_phase1.dq.tolist()},
        "predicted_final_state": {"q": the_plan.predicted.q.tolist(), "qd": the_plan.predicted.dq.tolist()},
        "final_state": {"q": trajectory.final_q.tolist(), "qd": trajectory.final_dq.tolist()},
        "final_error": error,
        "max_force": trajectory.max_force,
        "min_normalized_det": trajectory.min_det,
        "velocity_change_curve": _velocity_curve(model, the_plan, options.max_accel),
    }


def _effort(budget, shares) -> dict:
    """steer.json's ``effort``: the model evaluations the task spent planning (its re-plans from
    the full model's state included), in the units of `budget.Budget`, and what it was allowed
    (``choice``: the automatic choice of partition's, when eectl chose)."""
    allowed = {"shooting": SHOOTING_BUDGET, "crossing": CROSSING_BUDGET}
    if shares.total != float("inf"):
        allowed["choice"] = shares.total
    return {"status": "reached", "model_evaluations": budget.spent, "allowed": allowed}


def _segment_entry(s):
    entry = {"t0": s.t0, "t1": s.t1, "u": list(s.u), "phase": s.phase}
    return entry if s.passive is None else {**entry, "passive": list(s.passive)}


def _across(problem, model, start, options) -> bool:
    """Whether another partition may help: the start's q_a and the goal's lie in different regions
    of ``model``'s regular set, or the start is on its singular set and the goal is not."""
    if isinstance(problem, SeparatedRegions):
        return True
    goal = np.array(options.goal, float)
    return isinstance(problem, SingularConfigurationError) and abs(model.det(goal)) > SINGULAR_TOL


def _cross(models, names, start, options, failures, plans) -> None:
    """Try `crossing_plan` of ``names`` over ``models``: its plan into ``plans``, or its reason into ``failures``."""
    try:
        whole = crossing_plan(models, names, _task(start, options))
    except (UnreachableGoalError, IntegrationError) as error:
        label = f"crossing the singular set of q_b = ({', '.join(names)}) with another partition"
        failures.append((label, UnreachableGoalError(error.template if hasattr(error, "template") else str(error))))
    else:
        plans[names] = (whole, options.cycle_time)


def _switch(models, start, options, failures, plans, final=None, label="") -> None:
    """Try `switching_plan` over ``models`` (ending in ``final`` if given): its plan goes into
    ``plans`` under its last partition, or its reason into ``failures`` (under ``label`` too)."""
    label = f"changing partition on the way {label}".strip()
    try:
        whole, last = switching_plan(models, _task(start, options), final=final)
    except UnreachableGoalError as error:
        failures.append((label, error))
    except IntegrationError as error:
        failures.append((label, UnreachableGoalError(f"the reduced model could not be integrated ({error})")))
    else:
        plans[last] = (whole, options.cycle_time)


def _cycle_entry(model, names, c):
    entry = {
        "t0": c.t0,
        "duration": c.duration,
        "U": list(c.U),
        "velocity_change": c.velocity_change,
        "position_change": c.position_change,
        "sides": {names[i]: side for i, side in zip(model.active, c.sides)},
    }
    return entry if c.skew == 1.0 else {**entry, "skew": c.skew}


def _velocity_curve(model, the_plan, max_accel, samples=101):
    """Fig. 4: the change of q_b' after one cycle against U2 (U1 of the first cycle), from its start.

    None where the cycle comes within SINGULAR_TOL (normalized |det (5)|) of the
    singular set of the feedback (the reduced model is meaningless there) or where q_b' is not
    finite (blown up by the drift).  In the general form the cycles are integrated together with
    fixed steps (`meeting.flow_many`, as the planner's search: about 1e-6 off the plan's own
    integration, far more than the figure shows), not one by one.
    """
    if not the_plan.cycles:
        return None
    b = model.passive[0]
    first = the_plan.cycles[0]
    state = the_plan.after_phase1
    U2 = np.linspace(-max_accel[1], max_accel[1], samples)
    variants = [cycle_pieces(first.delta, (first.U[0], x, first.skew)) for x in U2]
    clear = [
        path_margin(model, state, [Segment(t0, t1, u, 2) for t0, t1, u in p]) > 1e3 * SINGULAR_TOL for p in variants
    ]
    if model.quadrature:
        ends = [propagate(model, state, p).dq[b] if ok else None for p, ok in zip(variants, clear)]
    else:
        ends = flow_many(model, state, variants)[1][b]
    change = [float(end - state.dq[b]) if ok and np.isfinite(end) else None for end, ok in zip(ends, clear)]
    return {
        "U1": first.U[0],
        "U2": U2.tolist(),
        "velocity_change": change,
        "U2_star": first.U[1],
        "omitted": "None where the cycle passes within 1e-3 (normalized |det (5)|) of the singular set",
    }


def _csv(robot, trajectory) -> str:
    lines = [trajectory_header(robot.coordinates, robot.inputs)]
    table = np.column_stack([trajectory.t, trajectory.q, trajectory.dq, trajectory.u, trajectory.F])
    for row in table:
        lines.append(",".join(f"{x:.12g}" for x in row))
    return "\n".join(lines) + "\n"
