"""Non-reactive agents that walk straight to their goal at preferred speed, ignoring everyone."""

from __future__ import annotations

import numpy as np

from planners.registry import register
from planners.policies.base import Planner
from planners.snapshot import WorldSnapshot, preferred_velocities


@register
class StraightLine(Planner):
    """Walks the straight line to its (current) goal at preferred speed; reacts to nothing."""

    name = "straight"
    summary = "non-reactive: straight line to the goal at preferred speed"

    def compute(self, snapshot: WorldSnapshot) -> np.ndarray:
        return preferred_velocities(snapshot, self.agents)
