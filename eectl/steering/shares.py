"""The automatic choice of partition's budget: each step of the search (a candidate partition's
plan, a change of partition on the way) gets a share of the model evaluations, weighted by what
it can plan, so that a candidate whose search cannot succeed does not spend them all (a vertical
sloped PPR's general form searched for 150 s, to the time limit, after its two triangular forms
had failed)."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from eectl.steering.gravity import drift_scale
from eectl.steering.model import ShareSpent, effort, effort_limit

#: Model evaluations (`model.effort`) the search of the automatic choice may spend in all: about
#: 50 s at this 2-core machine's usual speed, 140 s at its slowest (the sloped PPR's failed search
#: of all its steps took 1.35 million).
CHOICE_BUDGET = 1_000_000
#: A step's weight by form; times GRAVITY for a general form whose drift moves q_b at rest (its
#: cycles fight gravity: the sloped PPR's), times its clearance (below).
FORM_WEIGHT = {"caplygin": 4.0, "triangular": 2.0, "general": 1.0}
GRAVITY = 0.25
#: The clearance of a candidate: the smaller normalized |det (5)| at the start and the goal,
#: over CLEAR (at most 1), at least LEAST of the weight.
CLEAR, LEAST = 0.1, 0.1
#: The weights of the changes of partition on the way, among the triangular and Caplygin
#: partitions and among every partition.
SWITCH_WEIGHT = {"switching": 2.0, "every partition": 1.0}


def weight(model, form, start_q, goal_q) -> float:
    """What a candidate partition can plan, as a weight of its share (FORM_WEIGHT, GRAVITY, CLEAR)."""
    clearance = min(abs(float(model.det(np.asarray(q, dtype=float)))) for q in (start_q, goal_q))
    w = FORM_WEIGHT[form] * (GRAVITY if form == "general" and drift_scale(model) > 0 else 1.0)
    return w * max(LEAST, min(1.0, clearance / CLEAR))


class Shares:
    """``total`` model evaluations shared among the steps of ``weights`` (name -> weight, in the
    order they may run): a step gets what is left times its weight over the weights of the steps
    not yet run, so that what one leaves goes to the others."""

    def __init__(self, weights: dict, total: float | None = None):
        total = CHOICE_BUDGET if total is None else total
        self.weights, self.left, self.total = dict(weights), float(total), total

    @contextmanager
    def share(self, step):
        """The block spends at most ``step``'s share (`model.effort_limit`); past it, the block ends
        and the `Step` it yields keeps the `ShareSpent` error."""
        own = self.weights.pop(step, 1.0)
        allowed = self.left * own / (sum(self.weights.values()) + own)
        before, outcome = effort(), Step()
        reason = (
            f"no plan within this step's share of the search, {allowed:,.0f} of the {self.total:,} model "
            "evaluations eectl spends choosing the partition; try {passive}"
        )
        try:
            with effort_limit(allowed, reason):
                yield outcome
        except ShareSpent as error:
            outcome.spent = error
        finally:
            self.left -= effort() - before


class Step:
    """What a step of `Shares.share` left: ``spent``, its `ShareSpent` error, if its share ran out."""

    spent: ShareSpent | None = None
