"""Who is analysed: a study's exclusion rules and researchers' decisions, applied to data.

A participant's :class:`Stats` come from their answers (:func:`stats_from_answers`); the
study's :class:`Rules` are thresholds (``None`` = off); :func:`decide` combines them with the
participant's flags and the latest manual decision into a :class:`Decision`. The order of the
reasons, first that applies wins: preview, withdrawn, pilot, bot (unless bots are included),
a manual exclusion, a manual inclusion (overrides the rules), then the rules in the order
accuracy, dropped frames, re-watches, catch trials.

Rules are evaluated whenever data is read (participants table, analysis, exports), so a
participant who finishes after a rule was set is judged by it too; manual decisions are rows
of :class:`server.models.Exclusion`.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Optional

__all__ = ["Rules", "Stats", "Decision", "stats_from_answers", "rule_failures", "decide"]


@dataclass(frozen=True)
class Rules:
    """A study's thresholds; ``None`` leaves one off.

    ``min_accuracy``: the least fraction of correct answers over the scored trials (0-1);
    ``max_dropped_fraction``: the most dropped frames / (dropped + presented) over all trials;
    ``max_rewatches``: the most trials presented again after a reload; ``catch_max_failures``:
    the most catch trials answered wrongly (or not at all).
    """

    min_accuracy: Optional[float] = None
    max_dropped_fraction: Optional[float] = None
    max_rewatches: Optional[int] = None
    catch_max_failures: Optional[int] = None

    @classmethod
    def of(cls, study: Any) -> "Rules":
        """The rules of a :class:`server.models.Study` row."""
        return cls(min_accuracy=study.min_accuracy, max_dropped_fraction=study.max_dropped_fraction,
                   max_rewatches=study.max_rewatches, catch_max_failures=study.catch_max_failures)

    def as_dict(self) -> dict[str, Any]:
        return {"min_accuracy": self.min_accuracy, "max_dropped_fraction": self.max_dropped_fraction,
                "max_rewatches": self.max_rewatches, "catch_max_failures": self.catch_max_failures}


@dataclass(frozen=True)
class Stats:
    """One participant's answers summarised. ``scored``/``correct``: answers to scored trials
    (not catch trials) and how many were right; ``catch_total``/``catch_correct`` the same for
    catch trials; ``dropped``/``presented``: video frames over all answers; ``rewatches``:
    answers whose video was presented more than once; ``median_rt_ms``: over the given answers
    (``None`` without any)."""

    answered: int = 0
    scored: int = 0
    correct: int = 0
    catch_total: int = 0
    catch_correct: int = 0
    dropped: int = 0
    presented: int = 0
    rewatches: int = 0
    median_rt_ms: Optional[float] = None

    @property
    def accuracy(self) -> Optional[float]:
        return self.correct / self.scored if self.scored else None

    @property
    def dropped_fraction(self) -> Optional[float]:
        frames = self.dropped + self.presented
        return self.dropped / frames if frames else None

    @property
    def catch_failures(self) -> int:
        return self.catch_total - self.catch_correct


def stats_from_answers(answers: Iterable[Mapping[str, Any]]) -> Stats:
    """:class:`Stats` of one participant's answers (dicts with ``correct``, ``is_catch``,
    ``answer``, ``response_ms``, ``dropped_frames``, ``presented_frames``, ``presentations``)."""
    answered = scored = correct = catch_total = catch_correct = dropped = presented = 0
    rewatches = 0
    times = []
    for row in answers:
        answered += 1
        if row.get("is_catch"):
            catch_total += 1
            catch_correct += bool(row["correct"])
        else:
            scored += 1
            correct += bool(row["correct"])
        dropped += int(row.get("dropped_frames") or 0)
        presented += int(row.get("presented_frames") or 0)
        rewatches += (row.get("presentations") or 0) > 1
        if row.get("answer") is not None:
            times.append(float(row["response_ms"]))
    return Stats(answered=answered, scored=scored, correct=correct, catch_total=catch_total,
                 catch_correct=catch_correct, dropped=dropped, presented=presented,
                 rewatches=rewatches, median_rt_ms=statistics.median(times) if times else None)


def rule_failures(stats: Stats, rules: Rules) -> list[tuple[str, str]]:
    """``(rule, reason)`` of every rule the participant fails, in the rules' order."""
    failures = []
    if rules.min_accuracy is not None and stats.accuracy is not None \
            and stats.accuracy < rules.min_accuracy:
        failures.append(("min_accuracy", f"accuracy {stats.accuracy:.2f} below "
                                         f"{rules.min_accuracy:.2f} ({stats.correct} of "
                                         f"{stats.scored} correct)"))
    fraction = stats.dropped_fraction
    if rules.max_dropped_fraction is not None and fraction is not None \
            and fraction > rules.max_dropped_fraction:
        failures.append(("max_dropped_fraction",
                         f"{fraction:.1%} of video frames dropped ({stats.dropped} of "
                         f"{stats.dropped + stats.presented}), more than "
                         f"{rules.max_dropped_fraction:.1%}"))
    if rules.max_rewatches is not None and stats.rewatches > rules.max_rewatches:
        failures.append(("max_rewatches", f"{stats.rewatches} videos re-watched after a reload, "
                                          f"more than {rules.max_rewatches}"))
    if rules.catch_max_failures is not None and stats.catch_failures > rules.catch_max_failures:
        failures.append(("catch_max_failures",
                         f"{stats.catch_failures} of {stats.catch_total} attention checks failed, "
                         f"more than {rules.catch_max_failures}"))
    return failures


@dataclass(frozen=True)
class Decision:
    """Whether a participant is analysed and, if not, why. ``excluded``: left out by a rule or
    a manual exclusion (as opposed to being a pilot, a preview, a bot or withdrawn);
    ``rule``: ``"manual"``, a rule's name, or ``"pilot"``/``"preview"``/``"withdrawn"``/``"bot"``."""

    analysed: bool
    excluded: bool = False
    rule: Optional[str] = None
    reason: Optional[str] = None


def decide(stats: Stats, rules: Rules, *, is_preview: bool = False, withdrawn: bool = False,
           is_pilot: bool = False, is_bot: bool = False, include_bots: bool = False,
           manual: Optional[Mapping[str, Any]] = None) -> Decision:
    """The participant's :class:`Decision` (see the module's order of reasons). ``manual`` is
    the latest :class:`~server.models.Exclusion` as ``{action, reason}`` or ``None``."""
    if is_preview:
        return Decision(False, rule="preview", reason="a researcher's preview")
    if withdrawn:
        return Decision(False, rule="withdrawn", reason="withdrew from the study")
    if is_pilot:
        return Decision(False, rule="pilot", reason="pilot participant")
    if is_bot and not include_bots:
        return Decision(False, rule="bot", reason="synthetic participant (bot)")
    action = manual.get("action") if manual else None
    if action == "exclude":
        return Decision(False, excluded=True, rule="manual", reason=str(manual.get("reason") or ""))
    if action == "include":
        return Decision(True)
    failures = rule_failures(stats, rules)
    if failures:
        rule, reason = failures[0]
        return Decision(False, excluded=True, rule=rule, reason="; ".join(r for _, r in failures))
    return Decision(True)
