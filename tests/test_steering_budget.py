"""The steering's budget (`eectl.steering.budget.Budget`): what each limit allows and when it refuses."""

from __future__ import annotations

import pytest

from eectl.steering import budget as B
from eectl.steering.budget import Budget, BudgetSpent, ShareSpent


def test_a_share_refuses_the_evaluation_past_it_and_nested_shares_keep_the_smaller():
    b = Budget()
    b.spend(10.0)
    with b.share(5.0, "outer"):
        with b.share(100.0, "inner"):  # larger than what the outer share leaves: the outer one holds
            b.spend(4.0)
            with pytest.raises(ShareSpent, match="outer"):
                b.spend(2.0)
    with b.share(5.0, "outer"), b.share(0.5, "inner"):  # smaller than the outer one: it holds
        with pytest.raises(ShareSpent, match="inner"):
            b.spend(1.0)
    b.spend(1e6)  # outside every share: no limit
    assert b.spent == pytest.approx(10.0 + 4.0 + 2.0 + 1.0 + 1e6)


def test_the_shooting_budget_is_checked_between_steps_and_capped_within_the_one_in_force(monkeypatch):
    monkeypatch.setattr(B, "SHOOTING_BUDGET", 1_000)
    b = Budget()
    b.check_shooting()  # no budget in force: nothing to refuse
    with b.shooting(suggest_passive=False):
        b.spend(600.0)
        with b.capped(5_000):  # at most what is left of the 1,000: 400
            b.spend(300.0)
            b.check_shooting()
            b.spend(200.0)
            with pytest.raises(BudgetSpent, match="within the 400 model evaluations") as refusal:
                b.check_shooting()
        assert "triangular or Caplygin" not in str(refusal.value)  # nothing to suggest
        with pytest.raises(BudgetSpent, match="within the 1,000 model evaluations"):
            b.check_shooting()
    b.check_shooting()  # the block's budget ended with it
    with b.shooting(50.0):
        b.spend(10.0)
        with b.capped(20.0):
            b.spend(25.0)
            with pytest.raises(BudgetSpent, match="20 model evaluations"):
                b.check_shooting()
        b.check_shooting()  # 35 of the outer 50
        assert "{passive} with a triangular or Caplygin partition" in b.suggestion()


def test_a_crossing_search_and_the_searches_inside_it_share_the_outermost_budget(monkeypatch):
    monkeypatch.setattr(B, "CROSSING_BUDGET", 100)
    b = Budget()
    with b.crossing():
        b.spend(60.0)
        with b.crossing():  # nested: no new budget
            b.spend(50.0)
            with pytest.raises(BudgetSpent, match="100 model evaluations"):
                b.check_crossing()
    b.check_crossing()  # ended with the outermost block
    with b.crossing():  # a new search: a new budget from what is spent now
        b.spend(99.0)
        b.check_crossing()
