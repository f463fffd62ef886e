"""The online interaction session's tables (thesis chapter 6 run in browsers, issue 14 item 2).

- :class:`InteractionSession`: one session of the lab study: its join code (the capability in
  the participants' link), seats, trial length, the simulation step, the Latin-square row that
  ordered its conditions and the conditions in that order;
- :class:`InteractionSeat`: a participant's seat (agent ``seat`` of every trial; the robot is
  agent 0), the SHA-256 of its resume secret, when they consented;
- :class:`InteractionTrial`: one of the session's trials: its condition (the robot's planner,
  or teleoperation), seed, state, the protocol's gongs and departures, the step timing measured;
- :class:`InteractionState`: every agent's state at every simulation step of a trial (metres,
  m/s, the station it was heading to) and ``held``: the agent's driver was disconnected, so it
  was held still;
- :class:`InteractionAnswer`: one Likert rating (Table 6.4) of one seat after one trial; stored
  once (a unique seat-trial-item triple).

The tables are registered on :class:`server.models.Base` (``server/models.py`` imports this
module at its end), so Alembic's metadata and migration ``0005`` describe them.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Optional

from sqlalchemy import (JSON, BigInteger, Boolean, CheckConstraint, Float, ForeignKey, Integer,
                        SmallInteger, String, UniqueConstraint)
from sqlalchemy.orm import Mapped, mapped_column

from server.models import Base, UTCDateTime, utcnow

__all__ = ["InteractionSession", "InteractionSeat", "InteractionTrial", "InteractionState",
           "InteractionAnswer", "TRIAL_STATUSES"]

#: A trial's states: not run yet, running, ran to its end, stopped by the researcher (or the
#: server stopping) before its end.
#: ``interrupted``: the server stopped (a crash) while the trial ran; closed at the next start.
TRIAL_STATUSES = ("pending", "running", "done", "stopped", "interrupted")


class InteractionSession(Base):
    """One lab-study session: ``seats`` participants and a robot, its trials."""

    __tablename__ = "interaction_session"
    __table_args__ = (CheckConstraint("status IN ('open', 'closed')", name="status"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(32), unique=True)
    title: Mapped[str] = mapped_column(String(200))
    seats: Mapped[int] = mapped_column(Integer)
    trial_seconds: Mapped[float] = mapped_column(Float)
    dt: Mapped[float] = mapped_column(Float)
    #: The row of the Latin square the conditions were ordered by (0-based).
    order_index: Mapped[int] = mapped_column(Integer)
    #: ``[{"label", "planner", "params"}, ...]`` in this session's order (planner
    #: ``"teleop"``: the researcher drives the robot).
    conditions: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    seed: Mapped[int] = mapped_column(BigInteger)
    status: Mapped[str] = mapped_column(String(16), default="open")
    created_by: Mapped[Optional[str]] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class InteractionSeat(Base):
    """A participant's seat: agent ``seat`` (1-based) in every trial of the session."""

    __tablename__ = "interaction_seat"
    __table_args__ = (UniqueConstraint("session_id", "seat"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(
        ForeignKey("interaction_session.id", ondelete="CASCADE"), index=True)
    seat: Mapped[int] = mapped_column(Integer)
    #: The helmet label of the analysis' random effect (``H1``, ``H2``...).
    helmet: Mapped[str] = mapped_column(String(8))
    resume_secret_hash: Mapped[str] = mapped_column(String(64), index=True)
    consented_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class InteractionTrial(Base):
    """One trial of a session (``number`` 1-based), one condition."""

    __tablename__ = "interaction_trial"
    __table_args__ = (
        UniqueConstraint("session_id", "number"),
        CheckConstraint("status IN ('pending', 'running', 'done', 'stopped', 'interrupted')",
                        name="status"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(
        ForeignKey("interaction_session.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    condition: Mapped[str] = mapped_column(String(32))
    planner: Mapped[str] = mapped_column(String(64))
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    seed: Mapped[int] = mapped_column(BigInteger)
    status: Mapped[str] = mapped_column(String(16), default="pending")
    #: The last simulation step run (0: the start state only); ``None`` before the trial ran.
    last_step: Mapped[Optional[int]] = mapped_column(Integer)
    started_at: Mapped[Optional[datetime]] = mapped_column(UTCDateTime)
    ended_at: Mapped[Optional[datetime]] = mapped_column(UTCDateTime)
    #: ``{"gongs": [s...], "visits": [{time, agent, station, origin, rule_break}...]}``.
    events: Mapped[Optional[dict[str, Any]]] = mapped_column(JSON)
    #: The step loop as measured: steps/s achieved, step compute time, late steps.
    timing: Mapped[Optional[dict[str, Any]]] = mapped_column(JSON)


class InteractionState(Base):
    """Agent ``disc``'s state at simulation step ``step`` of a trial (time ``step * dt``)."""

    __tablename__ = "interaction_state"

    trial_id: Mapped[int] = mapped_column(
        ForeignKey("interaction_trial.id", ondelete="CASCADE"), primary_key=True)
    step: Mapped[int] = mapped_column(Integer, primary_key=True)
    #: The agent's index: 0 the robot, k the participant of seat k (not named "agent": the
    #: privacy test reads that as a user agent).
    disc: Mapped[int] = mapped_column(SmallInteger, primary_key=True)
    x: Mapped[float] = mapped_column(Float)
    y: Mapped[float] = mapped_column(Float)
    vx: Mapped[float] = mapped_column(Float)
    vy: Mapped[float] = mapped_column(Float)
    #: The station (0-5) the agent was heading to or standing at; -1: the room's centre.
    station: Mapped[int] = mapped_column(SmallInteger)
    #: The agent's driver (a participant's browser; the researcher in TE) was disconnected
    #: during the step that led here: the agent was held still.
    held: Mapped[bool] = mapped_column(Boolean, default=False)


class InteractionAnswer(Base):
    """One Likert rating (1 negative .. 5 positive) of one item after one trial."""

    __tablename__ = "interaction_answer"
    __table_args__ = (
        UniqueConstraint("seat_id", "trial_id", "item"),
        CheckConstraint("rating BETWEEN 1 AND 5", name="rating"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    seat_id: Mapped[int] = mapped_column(ForeignKey("interaction_seat.id", ondelete="CASCADE"),
                                         index=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("interaction_trial.id", ondelete="CASCADE"),
                                          index=True)
    item: Mapped[str] = mapped_column(String(32))
    rating: Mapped[int] = mapped_column(SmallInteger)
    answered_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
