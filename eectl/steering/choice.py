"""Which partition plans: the search of `eectl steer`, in the order `Search.run` states.

1. Each admissible partition alone, the preferred forms first (Caplygin, triangular, general): a
   plan ends the search before any partition of a less preferred form, and before any general
   form's search.  Before the first general form, the changes of partition on the way among the
   triangular and Caplygin partitions (`switching.switching_plan`).  Where a triangular or Caplygin
   partition's start and goal of q_a lie apart for its feedback (`route.SeparatedRegions`, or a
   start on its singular set), the changes of partition ending in it, then the crossing of its
   singular set with another partition's feedback (`crossing.crossing_plan`).
2. The changes of partition among the triangular and Caplygin partitions (or among the general
   ones, where the robot has no other).
3. The changes of partition among every partition.

When eectl chooses, every step spends at most its share of CHOICE_BUDGET (`shares.Shares`); the
least-squares shooting of all of them at most SHOOTING_BUDGET (`budget.Budget.shooting`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from eectl.errors import ComputationError, OptionError, RobotFileError, SingularConfigurationError, UnreachableGoalError
from eectl.limits import MAX_SAMPLES
from eectl.steering.constants import FORM_PREFERENCE, SINGULAR_TOL, SWITCH_WEIGHT
from eectl.steering.crossing import crossing_plan
from eectl.steering.cycle import IntegrationError, State
from eectl.steering.gravity import equilibrium_problem, gravity_plan, residual
from eectl.steering.phase1 import phase1_pieces
from eectl.steering.plan import Task
from eectl.steering.request import SteerOptions
from eectl.steering.route import SeparatedRegions
from eectl.steering.shares import Shares, weight
from eectl.steering.switching import switching_plan


class Search:
    """The search for a plan among the partitions (module docstring), from ``start`` under
    ``options``: ``models`` (passive names -> `model.NumericModel`, sharing one budget) holds those
    built so far, ``model_of`` builds the others on first use; ``candidates`` are (passive names,
    form) in the order tried, ``forms`` every partition that may take part; ``budget`` the one
    the models share, ``shares`` its parts for the steps.  After `run`: ``plans`` (passive names
    -> (plan, cycle time)), ``failures`` ((what, error), in order) and ``tried`` (steer.json's
    ``partition_choice.candidates``)."""

    def __init__(self, models, model_of, forms, candidates, tried, start, options, budget, progress):
        self.models, self.model_of, self.forms = models, model_of, forms
        self.candidates, self.tried, self.start, self.options = candidates, tried, start, options
        self.progress = progress
        self.plans, self.failures = {}, []
        self.special = [k for k, form in forms.items() if form != "general"]
        # change partition on the way, if need be: among the triangular and Caplygin partitions, or
        # among the general ones where the robot has no other (its last partition's cycles then
        # need the general form's search, after every partition has been tried alone)
        self.switchable = self.special or list(forms)
        self.switching = options.passive is None and len(self.switchable) > 1
        self.budget = budget
        # shared by the partitions: a general-form search cannot run for minutes
        self.every = len(forms) > len(self.switchable)  # general partitions beside the switchable ones
        self.shares = _shares(budget, candidates, models, start, options, len(self.switchable) > 1, self.every)

    def run(self) -> None:
        """Try the steps of the module docstring in order, each in its share of the budget."""
        special, switchable, forms, plans, shares = self.special, self.switchable, self.forms, self.plans, self.shares
        with self.budget.shooting(suggest_passive=bool(special)):
            for names, form in self.candidates:
                if not plans and self.switching and form == "general" and special:  # before the general form's searches
                    with shares.share("switching"):
                        self._switch(special)
                    self.switching = False
                if plans and (
                    form == "general" or FORM_PREFERENCE[form] > min(FORM_PREFERENCE[forms[k]] for k in plans)
                ):
                    break  # a plan in a preferred form exists, or any plan before a general form's search
                self._alone(names, form)
            if not plans and self.switching:
                with shares.share("switching"):
                    self._switch(switchable)
            if not plans and self.options.passive is None and self.every:  # last, with the general ones too
                with shares.share("every partition"):
                    self._switch(forms, label="with every partition")

    def _alone(self, names, form) -> None:
        """One candidate partition: its plan, or across its singular set (module docstring, step 1)."""
        start, options, plans = self.start, self.options, self.plans
        self.progress(f"planning with q_b = ({', '.join(names)}), {form} form")
        model, problem = self.models[names], None
        with self.shares.share(names) as step:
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
                self.progress(
                    f"planning with q_b = ({', '.join(names)}), crossing its singular set with another partition"
                )
                given = options.passive is not None
                if len(self.special) > 1 and (given or self.switching):  # first changing partition on the way
                    self._switch(self.special, final=names if given else None)
                    self.switching = False
                if names not in plans and (given or not plans):
                    self._cross(names)
                problem = None if names in plans else problem
        problem = None if names in plans else step.spent or problem
        self.tried.append(
            {
                "passive": list(names),
                "form": form,
                "margin": plans[names][0].margin if names in plans else None,
                "problem": None if problem is None else str(problem),
            }
        )
        if problem:
            self.failures.append((names, problem))

    def _cross(self, names) -> None:
        """`crossing_plan` of ``names`` over every partition: its plan into ``plans``, or its reason
        into ``failures``."""
        models = {k: self.model_of(k) for k in self.forms}
        try:
            whole = crossing_plan(models, names, task_of(self.start, self.options))
        except (UnreachableGoalError, IntegrationError) as error:
            label = f"crossing the singular set of q_b = ({', '.join(names)}) with another partition"
            self.failures.append(
                (label, UnreachableGoalError(error.template if hasattr(error, "template") else str(error)))
            )
        else:
            self.plans[names] = (whole, self.options.cycle_time)

    def _switch(self, keys, final=None, label="") -> None:
        """`switching_plan` over the partitions ``keys`` (ending in ``final`` if given): its plan goes
        into ``plans`` under its last partition, or its reason into ``failures`` (under ``label`` too)."""
        label = f"changing partition on the way {label}".strip()
        models = {k: self.model_of(k) for k in keys}
        try:
            whole, last = switching_plan(models, task_of(self.start, self.options), final=final)
        except UnreachableGoalError as error:
            self.failures.append((label, error))
        except IntegrationError as error:
            self.failures.append((label, UnreachableGoalError(f"the reduced model could not be integrated ({error})")))
        else:
            self.plans[last] = (whole, self.options.cycle_time)


def candidates_of(robot, analysis, options):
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


def no_plan(failures) -> ComputationError:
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


def equilibria(robot, candidates, models, options):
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


def task_of(start: State, options: SteerOptions) -> Task:
    """The planners' `plan.Task` from ``start`` under ``options``."""
    return Task(start, options.goal, options.cycle_time, options.max_accel, options.phase1_gain)


def _plan(model, start, options):
    """The plan, and the cycle time it uses (with ``fastest``, the shortest cycle time
    whose plan needs no more cycles, at most two, than the first feasible one)."""

    def attempt(T, max_cycles=12):
        return gravity_plan(model, replace(task_of(start, options), cycle_time=T, max_cycles=max_cycles))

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


def _across(problem, model, start, options) -> bool:
    """Whether another partition may help: the start's q_a and the goal's lie in different regions
    of ``model``'s regular set, or the start is on its singular set and the goal is not."""
    if isinstance(problem, SeparatedRegions):
        return True
    goal = np.array(options.goal, float)
    return isinstance(problem, SingularConfigurationError) and abs(model.det(goal)) > SINGULAR_TOL
