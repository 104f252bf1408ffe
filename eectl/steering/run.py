"""`eectl steer`: the models, the search for a plan (`choice.Search`), its verification on the full
model (and a refinement where it misses), the run on a plant, and steer.json."""

from __future__ import annotations

import time
from dataclasses import asdict, replace
from functools import partial

import numpy as np

from eectl.analysis.linearization import linearize
from eectl.errors import ComputationError, OptionError, UnreachableGoalError
from eectl.limits import MAX_SAMPLES
from eectl.model.dynamics import derive
from eectl.model.robot import Robot
from eectl.steering.budget import Budget
from eectl.steering.choice import Search, candidates_of, equilibria, no_plan, task_of
from eectl.steering.coasts import coast_again
from eectl.steering.constants import (
    CROSSING_BUDGET,
    FORM_PREFERENCE,
    GOAL_TOL,
    REFINE_TOL,
    SHOOTING_BUDGET,
    SINGULAR_TOL,
)
from eectl.steering.cycle import IntegrationError, State, amplitudes, cycle_pieces, propagate
from eectl.steering.meeting import flow_many
from eectl.steering.model import NumericModel
from eectl.steering.plan import Short, path_margin, then, timed
from eectl.steering.planner import plan
from eectl.steering.plant import Plant
from eectl.steering.replan import replanned_run
from eectl.steering.request import SteerOptions, check_steerable
from eectl.steering.simulation import execute, simulate
from eectl.store.results import Analysis, Segment
from eectl.store.schema import trajectory_header
from eectl.version import __version__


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
    candidates = candidates_of(robot, analysis, options)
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
    candidates, tried = equilibria(robot, candidates, models, options)
    forms = {k: form for k, form in forms.items() if options.passive is not None or k in dict(candidates)}
    model_s = time.perf_counter() - t_model

    t_plan = time.perf_counter()
    start = State(np.array(options.start, float), np.array(options.start_velocity, float))
    search = Search(models, model_of, forms, candidates, tried, start, options, budget, progress)
    search.run()
    plans = search.plans
    if not plans:
        raise no_plan(search.failures)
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
    the_plan, trajectory, error = _verified(model, models, chosen, the_plan, cycle_time, options, progress)
    verify_s = time.perf_counter() - t_verify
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
    doc["effort"] = _effort(budget, search.shares)
    timing = {"model_s": model_s, "plan_s": plan_s, "verify_s": verify_s}
    if execution is not None:
        progress("running the plan on the plant" if execution.plant else "running the plan with noise / sampling")
        t_run = time.perf_counter()
        doc["execution"], trajectory = _executed(execution, plant, model, models, the_plan, options)
        timing["execute_s"] = time.perf_counter() - t_run
    return doc, _csv(robot, trajectory), timing


def _verified(model, models, chosen, the_plan, cycle_time, options, progress):
    """(plan, full-model trajectory, distance to the goal) of the plan run on the full model (3),
    planned again from the full model's state where it misses by more than REFINE_TOL
    (`_refined`, keeping the better); ComputationError past GOAL_TOL."""
    trajectory = simulate(model, options.start, options.start_velocity, the_plan.segments, options.dt, models)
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
    if not error <= GOAL_TOL:
        raise ComputationError(
            f"the plan misses the goal on the full model by {error:.3g} (more than {GOAL_TOL:g}); "
            "the reduced model predicted "
            f"{np.linalg.norm(np.concatenate([the_plan.predicted.q - goal, the_plan.predicted.dq])):.3g}"
        )
    return the_plan, trajectory, error


def _executed(execution, plant, model, models, the_plan, options):
    """(steer.json's ``execution``, the trajectory run) of the verified plan on ``plant``, measured
    as ``execution`` says, re-planned from the measured state if asked (`replan.replanned_run`)."""

    def measurement():  # the same noise draws for the open-loop and the re-planned run
        return {"noise": execution.noise, "rng": np.random.default_rng(execution.seed), "hold": execution.hold}

    goal = np.array(options.goal, float)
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
    entry = {
        **execution.document(),
        "final_state": {"q": trajectory.final_q.tolist(), "qd": trajectory.final_dq.tolist()},
        "final_error": _error(trajectory, goal),
        "max_force": trajectory.max_force,
    }
    if execution.replan:  # beside it, the open-loop plan on the same plant
        entry["replan"].update(
            reached=run.reached,
            stopped=run.stopped,
            history=list(run.history),
            open_loop_error=_error(open_loop, goal),
        )
    return entry, trajectory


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
        tail = plan(model, replace(task_of(State(q, dq), options), cycle_time=cycle_time), phase2=phase2)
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
