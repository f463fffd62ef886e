"""planners.check_planner over every registered planner: determinism for a seed, no NaN,
speeds within each planner's declared limit, agents inside the workspace, parameters described
and validated, the episode's save/load round trip."""

from __future__ import annotations

import pytest

from planners.conformance import PlannerNonConformance, check_planner
from planners.registry import available

#: Planners that break a promise today, with the broken promise: a finding, kept visible. When
#: a fix lands the test below fails, saying to take the planner off this list.
KNOWN_NONCONFORMING = {
    # TANP's velocities are not clamped to the workspace: on antipodal seed 1 an agent reaches
    # 2.60 m from the centre of the 2.5 m circle (2.98 m with its additions).
    "tanp": "an agent left the workspace",
}


@pytest.mark.parametrize("name", sorted(available()))
def test_every_registered_planner_conforms(name: str) -> None:
    if name in KNOWN_NONCONFORMING:
        with pytest.raises(PlannerNonConformance, match=KNOWN_NONCONFORMING[name]):
            check_planner(name)
        return
    report = check_planner(name)
    assert report["planner"] == name and report["episodes"] == 4 and report["steps"] > 0


def test_a_planner_that_breaks_a_promise_is_named_with_the_promise(monkeypatch) -> None:
    from planners.policies.straight import StraightLine

    monkeypatch.setattr(StraightLine, "speed_limit", classmethod(lambda cls, params, v: v * 0.5))
    with pytest.raises(PlannerNonConformance, match="'straight': an agent moved .* faster"):
        check_planner("straight", seeds=(0,))
