"""Forms of Sect. 3 for the paper's robots, derived (not transcribed)."""

import pytest

from eectl.analysis.forms import classify
from eectl.analysis.linearization import linearize


def _reasons(result):
    return {r.id: r.holds for r in result.reasons}


@pytest.mark.parametrize("name", ["ppr", "ppr_explicit"])
def test_ppr_is_caplygin_with_q1_or_q2_passive(dynamics, name):
    """Sect. 3.2: Assumption 1 holds for q_b = q1 or q2, c in R(J^T), e = 0: Prop. 2 applies."""
    dyn = dynamics(name)
    for passive in [(0,), (1,)]:
        result = classify(linearize(dyn, passive))
        assert result.form == "caplygin"
        assert result.assumption1
        reasons = _reasons(result)
        assert reasons["prop2.18"] and reasons["case2"] and reasons["def.16-17"]


def test_ppr_with_q3_passive_is_general(dynamics):
    result = classify(linearize(dynamics("ppr"), (2,)))
    assert result.form == "general"
    assert not result.assumption1  # B depends on q3


def test_prr_is_triangular_with_q1_passive(dynamics):
    """Sect. 3.1: Assumption 1 with q_b = q1, Case 1 ((15) holds), c not in R(J^T): triangular, f~ != 0."""
    result = classify(linearize(dynamics("prr"), (0,)))
    reasons = _reasons(result)
    assert result.form == "triangular"
    assert reasons["assumption1"] and reasons["prop1.13"] and reasons["case1.15"] and reasons["case1.c''=0"]
    assert not reasons["case2"] and not reasons["def.16-17"]


def test_prr_other_partitions_are_general(dynamics):
    for passive in [(1,), (2,)]:
        assert classify(linearize(dynamics("prr"), passive)).form == "general"
