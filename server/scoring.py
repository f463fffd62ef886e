"""The scoring rule of the legibility study, computed on the server.

Thesis §5.3.2: "a scoring system that awarded points for quick and accurate answers and deducted
points for wrong or slow responses". The rule (``response_s = response_ms / 1000``, the time from
the video's first frame to the click, and ``duration_s`` the length of the video):

- **correct, before the video ends** (``response_s <= duration_s``):
  ``points = max(min_points, round(max_points * (1 - response_s / duration_s)))``
  — ``max_points`` for an instant answer, falling linearly to ``min_points`` at the last frame;
- **wrong**: ``points = -wrong_penalty``;
- **slow**: no answer at all (``answer = null``: the time ran out), or a correct answer given
  after the video ended: ``points = -slow_penalty``.

With the defaults: 100 points at most, 10 at least for a correct answer, -50 for a wrong one and
-20 for a slow one. A participant's score is the running total of their points in trial order,
never below ``score_floor`` (default 0: ``score = max(0, score + points)`` answer by answer), so
a participant is never shown a negative score (issue 12; the thesis does not say how the total
is shown — ``score_floor=None`` is the plain sum, which can be negative). The points of each
answer are the thesis rule's either way, and the exports keep them.
``round`` is Python's (half to even). The rule is returned to the browser in
``GET /api/studies/{slug}`` as ``scoring`` so the page can explain it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Iterable, Optional


@dataclass(frozen=True)
class ScoringRule:
    """Parameters of the rule (points are integers)."""

    max_points: int = 100
    min_points: int = 10
    wrong_penalty: int = 50
    slow_penalty: int = 20
    #: The least the running score can be (``None``: the plain sum).
    score_floor: Optional[int] = 0

    def total(self, points: Iterable[int]) -> int:
        """The score after answers worth ``points`` (in trial order): the running total,
        floored at :attr:`score_floor` after each answer."""
        score = 0
        for value in points:
            score += int(value)
            if self.score_floor is not None and score < self.score_floor:
                score = self.score_floor
        return score

    def score(self, *, answer: Optional[str], truth: str, response_s: float,
              duration_s: float) -> tuple[bool, int]:
        """``(correct, points)`` of one answer.

        Args:
            answer: ``"left"``, ``"right"`` or ``None`` (no answer before the time ran out).
            truth: the side on which the red agent passes the blue one.
            response_s: seconds from the first frame to the click (>= 0).
            duration_s: the video's length in seconds (> 0).
        """
        if duration_s <= 0:
            raise ValueError(f"duration_s must be > 0, got {duration_s}")
        if answer is None:
            return False, -self.slow_penalty
        if answer != truth:
            return False, -self.wrong_penalty
        if response_s > duration_s:
            return True, -self.slow_penalty
        fraction_left = 1.0 - max(0.0, response_s) / duration_s
        return True, max(self.min_points, round(self.max_points * fraction_left))

    def describe(self) -> dict[str, Any]:
        """The rule as JSON for the browser: its parameters and a one-line summary per case."""
        return {
            **asdict(self),
            "correct": f"max({self.min_points}, round({self.max_points} * (1 - response_s / duration_s)))",
            "wrong": -self.wrong_penalty,
            "slow": -self.slow_penalty,
            "slow_means": "no answer before the time ran out, or a correct answer after the video ended",
            "score": ("sum of points over the trials" if self.score_floor is None else
                      f"running total of the points, never below {self.score_floor}"),
        }


#: The rule every study uses.
DEFAULT_RULE = ScoringRule()
