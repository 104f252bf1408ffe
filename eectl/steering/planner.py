"""The two-phase plan of Sect. 5 for one partition, and the order in which its strategies are tried.

A plan is phase 1 (`route.phase1_route`), then the cycles of phase 2 solved for U*.  The
strategies of phase 2 and their order, by form (`phase2_amplitudes`):

- sequential (Caplygin, G~ free of q_a1: the PPR): one cycle (Sect. 6.1, briefly), the coasts of
  `coasts.coast_plan`, then the braking cycles and rest-to-rest moves of `braking.braking_plans`;
- triangular and Caplygin otherwise: one cycle (briefly), the coasts, then k cycles by
  least-squares shooting (`solve.interpolated`, k = 2..max_cycles);
- general: the cycle-coast-cycle search (`coasts.met`), then least-squares shooting briefly.

And for the whole plan (`plan`): phase 2 at the goal's q_a without shooting, then at another
configuration (`elsewhere.elsewhere_plan`), then the shooting at the goal's q_a (dear, and seldom
plans what they do not).  Changing partition on the way is `switching.py`'s; crossing a singular
set with another partition's feedback, `crossing.py`'s; a goal under gravity, `gravity.py`'s.
"""

from __future__ import annotations

from eectl.errors import UnreachableGoalError
from eectl.steering.braking import braking_plans
from eectl.steering.budget import BudgetSpent
from eectl.steering.coasts import coast_plan, met
from eectl.steering.constants import BRIEF_SEARCH, PLAN_TOL
from eectl.steering.cycle import IntegrationError
from eectl.steering.elsewhere import elsewhere_plan
from eectl.steering.here import here_plan
from eectl.steering.model import NumericModel
from eectl.steering.plan import Plan, Task
from eectl.steering.route import SeparatedRegions
from eectl.steering.solve import interpolated, sequential


def plan(model: NumericModel, task: Task, phase2=None) -> Plan:
    """Plan phase 1 and the cycles of phase 2 for one partition (n - m = 1, m = 2); ``phase2``
    (state after phase 1, q_b's goal, delta, U_max) -> amplitudes, if given, instead of `phase2_amplitudes`.
    In the triangular and Caplygin forms, where the cycles at the goal's q_a find no plan, phase
    2 at another configuration (`elsewhere_plan`)."""

    def stage(which):
        return lambda state, p_goal, delta, U_max: phase2_amplitudes(
            model, state, p_goal, delta, U_max, task.max_cycles, which
        )

    if phase2 is not None or not model.quadrature:
        return here_plan(model, task, phase2 or stage("all"))

    try:
        return here_plan(model, task, stage("closed"))
    except SeparatedRegions:
        raise
    except UnreachableGoalError as error:
        here = error
    try:
        return elsewhere_plan(model, task)
    except BudgetSpent:
        raise
    except (UnreachableGoalError, IntegrationError) as error:
        elsewhere = getattr(error, "template", str(error))
    if not sequential(model):  # the shooting at the goal's q_a last: dear, and seldom plans what they do not
        try:
            return here_plan(model, task, stage("shooting"))
        except UnreachableGoalError as error:
            here = error
    raise UnreachableGoalError(f"{here.template}; {elsewhere}")


def phase2_amplitudes(model, state, p_goal, delta, U_max, max_cycles, which="all"):
    """Amplitudes of the cycles taking (q_b, q_b') to (p_goal, 0), or UnreachableGoalError.
    ``which``: "closed" leaves out a triangular form's least-squares shooting of several cycles,
    "shooting" is that alone."""
    b = model.passive[0]
    p0, v0 = state.q[b], state.dq[b]
    if abs(p0 - p_goal) <= PLAN_TOL and abs(v0) <= PLAN_TOL:
        return []
    single = lambda: interpolated(model, state, p_goal, delta, U_max, 1)  # noqa: E731
    coast = [lambda: coast_plan(model, state, p_goal, delta, U_max, max_cycles)] if model.quadrature else []
    if coast:  # the one-cycle search first (Sect. 6.1), but not with the budget the closed forms may need
        single = _briefly(model.budget, single)
    one = [single] if abs(v0) > PLAN_TOL else []
    if sequential(model):
        js = range(0 if abs(v0) <= PLAN_TOL else 1, max_cycles + 1)
        attempts = one + coast + [lambda: braking_plans(model, state, p_goal, delta, U_max, js, max_cycles)]
    elif model.quadrature:
        closed = [single] + coast
        shooting = [lambda k=k: interpolated(model, state, p_goal, delta, U_max, k) for k in range(2, max_cycles + 1)]
        attempts = {"all": closed + shooting, "closed": closed, "shooting": shooting}[which]
    else:  # the cycle-coast-cycle search, then least-squares shooting briefly (on the benchmarks'
        # tasks, it planned none that the search did not)
        ks = range(1, max_cycles + 1)
        attempts = [
            lambda: met(model, state, p_goal, delta, U_max),
            _briefly(
                model.budget,
                lambda: next(filter(None, (interpolated(model, state, p_goal, delta, U_max, k) for k in ks)), None),
            ),
        ]
    spent = None
    for attempt in attempts:
        model.budget.check_crossing()  # a crossing's plan after it shares its search's budget
        try:
            amplitudes = attempt()
        except UnreachableGoalError as error:  # a search out of its budget: the closed forms may still plan
            spent = error  # the last: the whole budget's, when a brief search came first
            continue
        if amplitudes is not None and len(amplitudes) <= max_cycles:
            return amplitudes
    if spent is not None:
        raise spent
    raise UnreachableGoalError(
        f"no plan reaches q_b = {p_goal:.6g} with q_b' = 0 in up to {max_cycles} cycles of {4 * delta:g} s "
        f"under |U| <= ({U_max[0]:g}, {U_max[1]:g}); try a longer {{cycle_time}} or larger {{max_accel}}"
    )


def _briefly(budget, attempt):
    """``attempt`` with at most BRIEF_SEARCH of what is left of ``budget``'s shooting budget."""

    def run():
        budget.check_shooting()  # the whole budget spent already: its refusal, not a brief one's
        try:
            with budget.capped(BRIEF_SEARCH):
                return attempt()
        except BudgetSpent:  # the brief search's, unless a whole budget is spent too
            budget.check_crossing()
            budget.check_shooting()
            raise BudgetSpent(
                "no plan found: neither the searches of cycles and coasts nor a brief least-squares shooting "
                f"({BRIEF_SEARCH:,} model evaluations) reached the goal; {budget.suggestion()}"
            ) from None

    return run
