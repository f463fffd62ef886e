"""planners.check_planner over every registered planner: determinism for a seed, no NaN,
speeds within each planner's declared limit, agents inside the workspace, parameters described
and validated, the episode's save/load round trip."""

from __future__ import annotations

import pytest

from planners.conformance import PlannerNonConformance, check_planner
from planners.registry import available

@pytest.mark.parametrize("name", sorted(available()))
def test_every_registered_planner_conforms(name: str) -> None:
    report = check_planner(name)
    assert report["planner"] == name and report["episodes"] == 4 and report["steps"] > 0


def test_a_planner_that_breaks_a_promise_is_named_with_the_promise(monkeypatch) -> None:
    from planners.policies.straight import StraightLine

    monkeypatch.setattr(StraightLine, "speed_limit", classmethod(lambda cls, params, v: v * 0.5))
    with pytest.raises(PlannerNonConformance, match="'straight': an agent moved .* faster"):
        check_planner("straight", seeds=(0,))
