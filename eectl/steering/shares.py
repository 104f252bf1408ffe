"""The automatic choice of partition's budget: each step of the search (a candidate partition's
plan, a change of partition on the way) gets a share of the model evaluations, weighted by what
it can plan, so that a candidate whose search cannot succeed does not spend them all (a vertical
sloped PPR's general form searched for 150 s, to the time limit, after its two triangular forms
had failed)."""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from eectl.steering.budget import Budget, ShareSpent
from eectl.steering.constants import CHOICE_BUDGET, CLEAR, FORM_WEIGHT, GRAVITY, LEAST
from eectl.steering.gravity import drift_scale


def weight(model, form, start_q, goal_q) -> float:
    """What a candidate partition can plan, as a weight of its share (FORM_WEIGHT, GRAVITY, CLEAR)."""
    clearance = min(abs(float(model.det(np.asarray(q, dtype=float)))) for q in (start_q, goal_q))
    w = FORM_WEIGHT[form] * (GRAVITY if form == "general" and drift_scale(model) > 0 else 1.0)
    return w * max(LEAST, min(1.0, clearance / CLEAR))


class Shares:
    """``total`` model evaluations shared among the steps of ``weights`` (name -> weight, in the
    order they may run): a step gets what is left times its weight over the weights of the steps
    not yet run, so that what one leaves goes to the others."""

    def __init__(self, budget: Budget, weights: dict, total: float | None = None):
        total = CHOICE_BUDGET if total is None else total
        self.budget, self.weights, self.left, self.total = budget, dict(weights), float(total), total

    @contextmanager
    def share(self, step):
        """The block spends at most ``step``'s share (`Budget.share`); past it, the block ends
        and the `Step` it yields keeps the `ShareSpent` error."""
        own = self.weights.pop(step, 1.0)
        allowed = self.left * own / (sum(self.weights.values()) + own)
        before, outcome = self.budget.spent, Step()
        reason = (
            f"no plan within this step's share of the search, {allowed:,.0f} of the {self.total:,} model "
            "evaluations eectl spends choosing the partition; try {passive}"
        )
        try:
            with self.budget.share(allowed, reason):
                yield outcome
        except ShareSpent as error:
            outcome.spent = error
        finally:
            self.left -= self.budget.spent - before


class Step:
    """What a step of `Shares.share` left: ``spent``, its `ShareSpent` error, if its share ran out."""

    spent: ShareSpent | None = None
