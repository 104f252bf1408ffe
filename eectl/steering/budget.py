"""The model evaluations a steering task may spend: one object, passed down with the task's models.

Budgets count work, not seconds, so that a plan is found or refused alike on a busy and an idle
machine: every evaluation of a partition's numeric model (`model.NumericModel`) adds its cost
(constants.AT, DET_AT, CALL, POINT) to the `Budget` the task's models share.  Three kinds of
limit bound parts of the search, each relative to what was spent when it was set:

- a *share* (`Budget.share`): past it the evaluation itself raises `ShareSpent`, wherever the
  search is (the automatic choice of partition, `shares.Shares`);
- the *shooting* budget (`Budget.shooting`, `Budget.capped`): least-squares shooting and the other
  searches of cycles check it between their steps (`Budget.check_shooting`);
- the *crossing* budget (`Budget.crossing`): a search for a way across a singular set and the plans
  after it check it (`Budget.check_crossing`).
"""

from __future__ import annotations

from contextlib import contextmanager

from eectl.errors import UnreachableGoalError
from eectl.steering.constants import CROSSING_BUDGET, SHOOTING_BUDGET

INFINITE = float("inf")


class BudgetSpent(UnreachableGoalError):
    """A search stopped at its budget of model evaluations (the shooting's, or a crossing's, which
    stops `elsewhere.elsewhere_plan` too)."""


class ShareSpent(UnreachableGoalError):
    """A search went past the model evaluations `Budget.share` allowed it."""


class Budget:
    """The model evaluations one steering task has spent (``spent``) and the limits in force.

    Not thread-safe: one task, one budget."""

    def __init__(self) -> None:
        self.spent = 0.0
        self._share = (INFINITE, "")  # (spent at which an evaluation raises ShareSpent, its reason)
        self._shooting = (INFINITE, 0.0)  # (spent at which the shooting stops, evaluations allowed)
        self._suggest_passive = True
        self._crossing = INFINITE

    def spend(self, cost: float) -> None:
        """Count an evaluation of cost ``cost``; past a share, raise its `ShareSpent`."""
        self.spent += cost
        if self.spent > self._share[0]:
            raise ShareSpent(self._share[1])

    @contextmanager
    def share(self, evaluations: float, reason: str):
        """Within the block, an evaluation past ``evaluations`` more (or the share in force, if
        smaller) raises `ShareSpent` with ``reason``, wherever the search is."""
        previous = self._share
        if self.spent + evaluations < previous[0]:
            self._share = (self.spent + evaluations, reason)
        try:
            yield
        finally:
            self._share = previous

    @contextmanager
    def shooting(self, evaluations: float | None = None, suggest_passive: bool | None = None):
        """Within the block, the plans together spend at most ``evaluations`` (default
        SHOOTING_BUDGET) in least-squares shooting; ``suggest_passive`` False: the robot has no
        triangular or Caplygin partition for the refusal to suggest (None: as outside)."""
        allowed = SHOOTING_BUDGET if evaluations is None else evaluations
        previous = self._shooting, self._suggest_passive
        self._shooting = (self.spent + allowed, allowed)
        if suggest_passive is not None:
            self._suggest_passive = suggest_passive
        try:
            yield
        finally:
            self._shooting, self._suggest_passive = previous

    def capped(self, evaluations: float):
        """`shooting` of at most ``evaluations``, within what is left of the one in force."""
        return self.shooting(min(evaluations, self._shooting[0] - self.spent))

    def check_shooting(self) -> None:
        """Raise `BudgetSpent` once the shooting budget in force is spent."""
        deadline, allowed = self._shooting
        if self.spent > deadline:
            raise BudgetSpent(
                f"no plan found within the {allowed:,.0f} model evaluations of shooting allowed: "
                "there every cycle is solved by least squares on the integrated reduced model (the search of the "
                "general form (8)-(9), and the last resort of the others), "
                f"and no cycle count and start tried reached the goal; {self.suggestion()}"
            )

    def suggestion(self) -> str:
        """What a refusal for want of evaluations advises."""
        return (
            "try {passive} with a triangular or Caplygin partition, " if self._suggest_passive else "try "
        ) + "a longer {cycle_time} or larger {max_accel}"

    @contextmanager
    def crossing(self):
        """Within the block, a search across the singular set and its plans spend at most
        CROSSING_BUDGET; a nested block shares the outermost one's."""
        outermost = self._crossing == INFINITE
        if outermost:
            self._crossing = self.spent + CROSSING_BUDGET
        try:
            yield
        finally:
            if outermost:
                self._crossing = INFINITE

    def check_crossing(self) -> None:
        """Raise `BudgetSpent` once the crossing search in force has used its evaluations."""
        if self.spent > self._crossing:
            raise BudgetSpent(
                f"no way across the singular set of (5) found within the {CROSSING_BUDGET:,} model evaluations "
                "allowed for the search"
            )
