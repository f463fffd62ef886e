"""The database tables, as SQLAlchemy 2 typed models.

One home for every table, so the Alembic migrations in ``server/migrations`` have one source:
the participant side (studies, stimuli, participants, their session tokens, trial assignments,
responses, consent declines) and the researcher side (users and their login sessions, used by the
auth routes).

Privacy: no table holds an IP address, a user agent or any other browser fingerprint. A
participant is known by the Prolific ids the recruitment platform put in the study URL (if any);
a consent decline is a bare timestamp truncated to the hour.

Times are stored as UTC (naive in SQLite, ``timestamptz`` in PostgreSQL) and read back as aware
UTC :class:`datetime.datetime`. Session tokens are stored only as SHA-256 hex digests.
"""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Any, Optional

from sqlalchemy import (JSON, BigInteger, Boolean, CheckConstraint, DateTime, Float, ForeignKey,
                        Index, Integer, MetaData, String, Text, UniqueConstraint)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship
from sqlalchemy.types import TypeDecorator

#: Constraint naming convention, so migrations name constraints the same on every backend.
NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}

STUDY_STATUSES = ("open", "closed")
ANSWERS = ("left", "right")


def utcnow() -> datetime:
    """The current time, aware, in UTC."""
    return datetime.now(timezone.utc)


class UTCDateTime(TypeDecorator[datetime]):
    """A timestamp stored in UTC and always returned timezone-aware (UTC)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: Optional[datetime], dialect: Any) -> Optional[datetime]:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given to a UTCDateTime column; use server.models.utcnow()")
        value = value.astimezone(timezone.utc)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: Optional[datetime], dialect: Any) -> Optional[datetime]:
        if value is None:
            return None
        if value.tzinfo is None:
            return value.replace(tzinfo=timezone.utc)
        return value.astimezone(timezone.utc)


class Base(DeclarativeBase):
    """Declarative base of every table."""

    metadata = MetaData(naming_convention=NAMING_CONVENTION)


# --------------------------------------------------------------------------- participant side


class Study(Base):
    """A study that participants take: an ordered set of stimuli and a completion code."""

    __tablename__ = "study"
    __table_args__ = (CheckConstraint("status IN ('open', 'closed')", name="status"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    slug: Mapped[str] = mapped_column(String(64), unique=True)
    title: Mapped[str] = mapped_column(String(200))
    instructions: Mapped[str] = mapped_column(Text, default="")
    status: Mapped[str] = mapped_column(String(16), default="open")
    #: Shown (with ``redirect_url``) only after a participant's last answer is committed.
    completion_code: Mapped[str] = mapped_column(String(64))
    redirect_url: Mapped[Optional[str]] = mapped_column(String(500))
    #: The seed the stimulus set was designed from (``None`` for hand-made sets).
    stimulus_seed: Mapped[Optional[int]] = mapped_column(BigInteger)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    stimuli: Mapped[list["Stimulus"]] = relationship(
        back_populates="study", order_by="Stimulus.position", cascade="all, delete-orphan")


class Stimulus(Base):
    """One video of a study, with the ground truth the answers are scored against.

    ``red`` and ``blue`` are agent indices in the scene; ``truth`` is the side ("left"/"right") on
    which red passes blue; ``passing_time_s`` is when they pass and ``duration_s`` the video length
    (seconds of video time). ``file_name`` is the file in ``Settings.stimuli_dir`` (normally
    ``<file_sha256>.mp4``). ``meta`` keeps any further design fields (JSON).
    """

    __tablename__ = "stimulus"
    __table_args__ = (
        UniqueConstraint("study_id", "key"),
        CheckConstraint("truth IN ('left', 'right')", name="truth"),
        Index("ix_stimulus_study_position", "study_id", "position"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("study.id", ondelete="CASCADE"))
    position: Mapped[int] = mapped_column(Integer)
    key: Mapped[str] = mapped_column(String(128))
    seed: Mapped[Optional[int]] = mapped_column(BigInteger)
    planner: Mapped[str] = mapped_column(String(64))
    complexity: Mapped[float] = mapped_column(Float)
    red: Mapped[int] = mapped_column(Integer)
    blue: Mapped[int] = mapped_column(Integer)
    truth: Mapped[str] = mapped_column(String(8))
    passing_time_s: Mapped[float] = mapped_column(Float)
    duration_s: Mapped[float] = mapped_column(Float)
    file_sha256: Mapped[str] = mapped_column(String(64))
    file_name: Mapped[str] = mapped_column(String(128))
    is_practice: Mapped[bool] = mapped_column(Boolean, default=False)
    meta: Mapped[Optional[dict[str, Any]]] = mapped_column(JSON)

    study: Mapped[Study] = relationship(back_populates="stimuli")


class Participant(Base):
    """One person (or bot) taking a study.

    ``prolific_pid``, ``study_id_param`` and ``session_id_param`` are the ``PROLIFIC_PID``,
    ``STUDY_ID`` and ``SESSION_ID`` query parameters as given (all optional); a PROLIFIC_PID takes
    a study at most once. ``order_seed`` reproduces the trial order (see
    :func:`server.crud.trial_order`). ``is_bot`` marks synthetic participants, which analyses
    leave out unless asked.
    """

    __tablename__ = "participant"
    __table_args__ = (UniqueConstraint("study_id", "prolific_pid"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("study.id", ondelete="CASCADE"), index=True)
    prolific_pid: Mapped[Optional[str]] = mapped_column(String(64))
    study_id_param: Mapped[Optional[str]] = mapped_column(String(64))
    session_id_param: Mapped[Optional[str]] = mapped_column(String(64))
    is_bot: Mapped[bool] = mapped_column(Boolean, default=False)
    order_seed: Mapped[int] = mapped_column(BigInteger)
    consented_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    completed_at: Mapped[Optional[datetime]] = mapped_column(UTCDateTime)
    #: SHA-256 of the resume secret handed to the page at enrolment (proof of holding the session).
    resume_secret_hash: Mapped[Optional[str]] = mapped_column(String(64), index=True)
    #: Enrolments with this PROLIFIC_PID refused for lacking that proof, and the last one's time.
    identity_conflicts: Mapped[int] = mapped_column(Integer, server_default="0", default=0)
    last_conflict_at: Mapped[Optional[datetime]] = mapped_column(UTCDateTime)
    #: Set by a researcher (dashboard): until then the next enrolment with this PROLIFIC_PID
    #: takes the participant over without proof (their older tokens are revoked).
    released_until: Mapped[Optional[datetime]] = mapped_column(UTCDateTime)

    study: Mapped[Study] = relationship()


class ParticipantSession(Base):
    """A participant's bearer token (``X-Session-Token``), stored as its SHA-256 hex digest."""

    __tablename__ = "participant_session"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(
        ForeignKey("participant.id", ondelete="CASCADE"), index=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime)


class TrialAssignment(Base):
    """Trial ``order_index`` (0-based) of a participant shows ``stimulus_id``; fixed at enrolment.

    ``presented_at`` is the server's clock when the trial's video was first presented (the page
    reports its first frame: ``POST /api/session/trials/{index}/presented``), ``presentations``
    how many page loads presented it (0 = never reported; 2 or more = the video was shown again
    after a reload, so the participant could re-watch it), and ``presentation_client_id`` the
    client id of the last report (a retry with the same id counts nothing).
    """

    __tablename__ = "trial_assignment"
    __table_args__ = (UniqueConstraint("participant_id", "order_index"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participant.id", ondelete="CASCADE"))
    order_index: Mapped[int] = mapped_column(Integer)
    stimulus_id: Mapped[int] = mapped_column(ForeignKey("stimulus.id", ondelete="CASCADE"))
    presented_at: Mapped[Optional[datetime]] = mapped_column(UTCDateTime)
    presentations: Mapped[int] = mapped_column(Integer, server_default="0")
    presentation_client_id: Mapped[Optional[str]] = mapped_column(String(36))

    stimulus: Mapped[Stimulus] = relationship()


class Response(Base):
    """A participant's one answer to one trial, as committed.

    ``client_answer_id`` is generated by the client and UNIQUE: resubmitting it returns this row.
    ``answer`` is ``None`` when the participant gave no answer before the time ran out. The client
    timing fields are stored as sent: ``response_ms`` (first frame → click, client clock),
    ``media_time_s`` (video position at the click), frame counters, and the client's epoch
    milliseconds of the first frame and of the click; ``server_received_at`` is the server's
    clock when the request arrived. ``correct`` and ``points`` are computed by
    :mod:`server.scoring`. ``presentations`` is the trial assignment's count when the answer was
    committed (1 = seen once; more = re-watched after a reload; 0 = not reported).
    """

    __tablename__ = "response"
    __table_args__ = (
        UniqueConstraint("participant_id", "trial_index"),
        CheckConstraint("answer IS NULL OR answer IN ('left', 'right')", name="answer"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participant.id", ondelete="CASCADE"))
    trial_index: Mapped[int] = mapped_column(Integer)
    stimulus_id: Mapped[int] = mapped_column(ForeignKey("stimulus.id", ondelete="CASCADE"), index=True)
    client_answer_id: Mapped[str] = mapped_column(String(36), unique=True)
    answer: Mapped[Optional[str]] = mapped_column(String(8))
    correct: Mapped[bool] = mapped_column(Boolean)
    points: Mapped[int] = mapped_column(Integer)
    response_ms: Mapped[float] = mapped_column(Float)
    media_time_s: Mapped[float] = mapped_column(Float)
    dropped_frames: Mapped[int] = mapped_column(Integer)
    presented_frames: Mapped[int] = mapped_column(Integer)
    client_first_frame_at: Mapped[float] = mapped_column(Float)
    client_clicked_at: Mapped[float] = mapped_column(Float)
    server_received_at: Mapped[datetime] = mapped_column(UTCDateTime)
    presentations: Mapped[int] = mapped_column(Integer, server_default="0")


class QuarantinedAnswer(Base):
    """An answer the server refused (409/422) that the participant's page reported instead of
    dropping it: kept as sent (``body``, JSON) with the refusal, for the researcher to review.
    One row per participant and ``client_answer_id`` (a retried report stores nothing new)."""

    __tablename__ = "quarantined_answer"
    __table_args__ = (UniqueConstraint("participant_id", "client_answer_id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(
        ForeignKey("participant.id", ondelete="CASCADE"), index=True)
    client_answer_id: Mapped[str] = mapped_column(String(64))
    trial_index: Mapped[Optional[int]] = mapped_column(Integer)
    status_code: Mapped[int] = mapped_column(Integer)
    detail: Mapped[str] = mapped_column(Text, default="")
    body: Mapped[dict[str, Any]] = mapped_column(JSON)
    reported_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class Decline(Base):
    """Someone declined consent: only the study and the hour it happened are kept."""

    __tablename__ = "decline"

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("study.id", ondelete="CASCADE"), index=True)
    at: Mapped[datetime] = mapped_column(UTCDateTime)


# --------------------------------------------------------------------------- researcher side


class User(Base):
    """A researcher account (``socnav admin create-user``); ``password_hash`` is an argon2 hash."""

    __tablename__ = "user_account"

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    password_hash: Mapped[str] = mapped_column(String(255))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class ResearcherSession(Base):
    """A researcher's login: the cookie token's SHA-256 hex digest and the CSRF token."""

    __tablename__ = "researcher_session"

    id: Mapped[int] = mapped_column(primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("user_account.id", ondelete="CASCADE"), index=True)
    csrf_token: Mapped[str] = mapped_column(String(128))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime)

    user: Mapped[User] = relationship()
