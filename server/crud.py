"""Persistence functions of the participant side.

Functions take a :class:`~sqlalchemy.orm.Session` (from :meth:`server.db.Database.session` when
they write — they commit — or :meth:`~server.db.Database.read_session` when they only read) and
return plain values or ``None``; what the caller may not do raises a :class:`Refused` subclass,
which the routes turn into an HTTP status.

The answer path (:func:`add_answer`, :func:`record_answer`) is four statements in one short write
transaction: the participant's responses so far, their trial assignments (with the stimuli's
ground truth), the INSERT, and — on the last trial only — the UPDATE of ``completed_at``. The
server runs it through :meth:`server.db.Database.run_batched`, so answers arriving together share
one transaction and one commit.

Nothing lost, nothing doubled: ``response.client_answer_id`` and
``response(participant_id, trial_index)`` are UNIQUE. A resubmitted id returns the stored row.
On SQLite the write lock taken by ``BEGIN IMMEDIATE`` serializes submissions, so the check
before the INSERT is exact; on PostgreSQL two concurrent duplicates can both pass the check and
one INSERT then fails on the constraint: that IntegrityError is caught, and the stored row is
read back and returned.
"""

from __future__ import annotations

import hashlib
import random
import secrets
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Iterable, Optional, Sequence

from sqlalchemy import BigInteger, bindparam, cast, func, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server.models import (Decline, Participant, ParticipantSession, Response, Stimulus, Study,
                           TrialAssignment, UTCDateTime, utcnow)
from server.schemas import (AnswerCreate, AnswerPublic, CompletionPublic, EnrolmentCreate,
                            PracticePublic, PresentationCreate, PresentationPublic, SessionState,
                            StimulusCreate, StudyPublic, TrialPublic)
from server.scoring import DEFAULT_RULE, ScoringRule

#: Where the browser fetches a stimulus video (``server.api.routes.media``).
MEDIA_PREFIX = "/media/stimuli/"


# ---------------------------------------------------------------------- refusals


class Refused(Exception):
    """The request is well-formed but not allowed in the current state."""


class NotFound(Refused):
    """No such study (or stimulus, or trial)."""


class StudyClosed(Refused):
    """The study is closed to new participants."""


class AlreadyCompleted(Refused):
    """This PROLIFIC_PID has already completed the study."""


class AnswerConflict(Refused):
    """The answer contradicts what is stored (trial already answered, id reused, out of order)."""


class NotNextTrial(Refused):
    """The trial is not the participant's next unanswered one (presentations are taken for it only)."""


class InvalidTrial(Refused):
    """The trial index is not one of the participant's trials."""


# ---------------------------------------------------------------------- tokens and orders


def new_token() -> str:
    """A fresh bearer token (256 random bits, URL-safe text)."""
    return secrets.token_urlsafe(32)


def hash_token(token: str) -> str:
    """The SHA-256 hex digest under which a token is stored."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def trial_order(stimulus_ids: Sequence[int], seed: int) -> list[int]:
    """The order in which a participant sees the stimuli: a shuffle seeded by ``seed``.

    Reproducible: ``trial_order(ids, participant.order_seed)`` gives back the stored assignment
    (the ids are sorted first, so the input order does not matter).
    """
    order = sorted(stimulus_ids)
    random.Random(seed).shuffle(order)
    return order


def video_url(file_name: str) -> str:
    """The URL path of a stimulus video."""
    return MEDIA_PREFIX + file_name


# ---------------------------------------------------------------------- studies


def get_study(session: Session, slug: str) -> Optional[Study]:
    """The study with this slug, or ``None``."""
    return session.execute(select(Study).where(Study.slug == slug)).scalar_one_or_none()


def create_study(session: Session, *, slug: str, title: str, completion_code: str,
                 stimuli: Iterable[StimulusCreate], redirect_url: Optional[str] = None,
                 instructions: str = "", stimulus_seed: Optional[int] = None,
                 status: str = "open") -> Study:
    """Insert a study and its stimuli; commits and returns the study."""
    study = Study(slug=slug, title=title, completion_code=completion_code,
                  redirect_url=redirect_url, instructions=instructions,
                  stimulus_seed=stimulus_seed, status=status)
    study.stimuli = [Stimulus(**item.model_dump()) for item in stimuli]
    session.add(study)
    session.commit()
    return study


def set_study_status(session: Session, slug: str, status: str) -> Optional[Study]:
    """Open or close a study; commits; ``None`` if there is no such study."""
    if status not in ("open", "closed"):
        raise ValueError(f"status must be 'open' or 'closed', got {status!r}")
    study = get_study(session, slug)
    if study is None:
        return None
    study.status = status
    session.commit()
    return study


def study_public(session: Session, slug: str, *, rule: ScoringRule = DEFAULT_RULE) -> Optional[StudyPublic]:
    """What ``GET /api/studies/{slug}`` shows, or ``None`` if there is no such study."""
    study = get_study(session, slug)
    if study is None:
        return None
    trial_count = session.execute(
        select(func.count()).select_from(Stimulus)
        .where(Stimulus.study_id == study.id, Stimulus.is_practice.is_(False))).scalar_one()
    practice = session.execute(
        select(Stimulus).where(Stimulus.study_id == study.id, Stimulus.is_practice.is_(True))
        .order_by(Stimulus.position).limit(1)).scalar_one_or_none()
    return StudyPublic(
        slug=study.slug, title=study.title, status=study.status, trial_count=trial_count,
        instructions=study.instructions, scoring=rule.describe(),
        practice=None if practice is None else PracticePublic(
            video_url=video_url(practice.file_name), duration_s=practice.duration_s,
            truth=practice.truth))


def record_decline(session: Session, slug: str, *, now: Optional[datetime] = None) -> Optional[bool]:
    """Count one consent decline (the time truncated to the hour); ``None`` if no such study."""
    study_id = session.execute(select(Study.id).where(Study.slug == slug)).scalar_one_or_none()
    if study_id is None:
        return None
    at = (now or utcnow()).replace(minute=0, second=0, microsecond=0)
    session.add(Decline(study_id=study_id, at=at))
    session.commit()
    return True


# ---------------------------------------------------------------------- participants


@dataclass(frozen=True)
class CurrentParticipant:
    """The participant a session token belongs to, with what the answer path needs of the study."""

    participant_id: int
    study_id: int
    study_slug: str
    completion_code: str
    redirect_url: Optional[str]
    is_bot: bool

    def completion(self) -> CompletionPublic:
        return CompletionPublic(code=self.completion_code, redirect_url=self.redirect_url)


@dataclass(frozen=True)
class Enrolment:
    """The outcome of :func:`enrol`: whose token, and whether the participant is new."""

    participant_id: int
    session_token: str
    created: bool


def _issue_token(session: Session, participant_id: int, *, ttl_s: float, now: datetime) -> str:
    token = new_token()
    session.add(ParticipantSession(participant_id=participant_id, token_hash=hash_token(token),
                                   created_at=now, expires_at=now + timedelta(seconds=ttl_s)))
    return token


def enrol(session: Session, slug: str, body: EnrolmentCreate, *, ttl_s: float,
          now: Optional[datetime] = None, seed: Optional[int] = None) -> Enrolment:
    """Enrol a consenting participant, or resume one (same PROLIFIC_PID, not completed).

    A new participant gets a trial order seeded by ``seed`` (default: 63 random bits, stored as
    ``order_seed``) and one :class:`TrialAssignment` row per trial. Every call issues a new
    session token (only its hash is stored). Commits.

    Raises:
        NotFound: no such study. StudyClosed: the study is closed (to new participants; an
        unfinished one may resume). AlreadyCompleted: this PROLIFIC_PID completed the study.
    """
    now = now or utcnow()
    for attempt in range(2):
        try:
            return _enrol_once(session, slug, body, ttl_s=ttl_s, now=now, seed=seed)
        except IntegrityError:
            # Two enrolments of one PROLIFIC_PID raced (PostgreSQL); the second one resumes.
            session.rollback()
            if attempt:
                raise
    raise AssertionError("unreachable")


def _enrol_once(session: Session, slug: str, body: EnrolmentCreate, *, ttl_s: float,
                now: datetime, seed: Optional[int]) -> Enrolment:
    study = get_study(session, slug)
    if study is None:
        raise NotFound(f"no study {slug!r}")
    if body.prolific_pid is not None:
        existing = session.execute(
            select(Participant.id, Participant.completed_at)
            .where(Participant.study_id == study.id, Participant.prolific_pid == body.prolific_pid)
        ).one_or_none()
        if existing is not None:
            if existing.completed_at is not None:
                raise AlreadyCompleted("this PROLIFIC_PID has already completed the study")
            token = _issue_token(session, existing.id, ttl_s=ttl_s, now=now)
            session.commit()
            return Enrolment(existing.id, token, created=False)
    if study.status != "open":
        raise StudyClosed(f"study {slug!r} is closed")
    stimulus_ids = session.execute(
        select(Stimulus.id).where(Stimulus.study_id == study.id, Stimulus.is_practice.is_(False))
    ).scalars().all()
    if not stimulus_ids:
        raise StudyClosed(f"study {slug!r} has no stimuli")
    order_seed = secrets.randbits(63) if seed is None else seed
    participant = Participant(
        study_id=study.id, prolific_pid=body.prolific_pid, study_id_param=body.study_id,
        session_id_param=body.session_id, is_bot=body.bot, order_seed=order_seed,
        consented_at=now)
    session.add(participant)
    session.flush()
    session.execute(insert(TrialAssignment), [
        {"participant_id": participant.id, "order_index": index, "stimulus_id": stimulus_id}
        for index, stimulus_id in enumerate(trial_order(stimulus_ids, order_seed))])
    token = _issue_token(session, participant.id, ttl_s=ttl_s, now=now)
    session.commit()
    return Enrolment(participant.id, token, created=True)


_SELECT_BY_TOKEN = (
    select(Participant.id, Participant.study_id, Study.slug, Study.completion_code,
           Study.redirect_url, Participant.is_bot)
    .select_from(ParticipantSession)
    .join(Participant, Participant.id == ParticipantSession.participant_id)
    .join(Study, Study.id == Participant.study_id)
    .where(ParticipantSession.token_hash == bindparam("token_hash"),
           ParticipantSession.expires_at > bindparam("now")))


def participant_by_token(session: Session, token: str, *,
                         now: Optional[datetime] = None) -> Optional[CurrentParticipant]:
    """The participant of an unexpired session token, or ``None`` (one query)."""
    row = session.connection().execute(
        _SELECT_BY_TOKEN, {"token_hash": hash_token(token), "now": now or utcnow()}).one_or_none()
    if row is None:
        return None
    return CurrentParticipant(*row)


def session_state(session: Session, current: CurrentParticipant) -> SessionState:
    """The participant's trials, what is answered, the score and (when done) the debrief."""
    trials = session.execute(
        select(TrialAssignment.order_index, Stimulus.id, Stimulus.file_name, Stimulus.duration_s)
        .join(Stimulus, Stimulus.id == TrialAssignment.stimulus_id)
        .where(TrialAssignment.participant_id == current.participant_id)
        .order_by(TrialAssignment.order_index)).all()
    answered = session.execute(
        select(Response.trial_index, Response.points)
        .where(Response.participant_id == current.participant_id)
        .order_by(Response.trial_index)).all()
    done = {row.trial_index for row in answered}
    next_index = next((t.order_index for t in trials if t.order_index not in done), None)
    completed = bool(trials) and next_index is None
    return SessionState(
        study_slug=current.study_slug,
        trials=[TrialPublic(index=t.order_index, stimulus_id=t.id, video_url=video_url(t.file_name),
                            duration_s=t.duration_s) for t in trials],
        answered=[row.trial_index for row in answered],
        next_index=next_index,
        score=sum(row.points for row in answered),
        completed=completed,
        completion=current.completion() if completed else None)


# ---------------------------------------------------------------------- answers


def _public(current: CurrentParticipant, *, client_answer_id: str, trial_index: int,
            answer: Optional[str], correct: bool, points: int, score: int,
            trial_count: int) -> AnswerPublic:
    # Answers are committed in trial order, so everything here is as of this answer's commit.
    completed = trial_index == trial_count - 1
    return AnswerPublic(
        client_answer_id=client_answer_id, trial_index=trial_index, answer=answer,
        correct=correct, points=points, score=score,
        next_index=None if completed else trial_index + 1, completed=completed,
        completion=current.completion() if completed else None)


def _replay(session: Session, current: CurrentParticipant, stored: Response,
            body: AnswerCreate) -> AnswerPublic:
    if stored.participant_id != current.participant_id:
        raise AnswerConflict("client_answer_id was already used by another participant")
    if stored.trial_index != body.trial_index or stored.answer != body.answer:
        raise AnswerConflict(
            f"client_answer_id was already used for trial {stored.trial_index} "
            f"with answer {stored.answer!r}")
    score, trial_count = session.execute(
        select(
            select(func.coalesce(func.sum(Response.points), 0))
            .where(Response.participant_id == current.participant_id,
                   Response.trial_index <= stored.trial_index).scalar_subquery(),
            select(func.count()).select_from(TrialAssignment)
            .where(TrialAssignment.participant_id == current.participant_id).scalar_subquery())
    ).one()
    return _public(current, client_answer_id=stored.client_answer_id,
                   trial_index=stored.trial_index, answer=stored.answer, correct=stored.correct,
                   points=stored.points, score=int(score), trial_count=int(trial_count))


def get_answer(session: Session, current: CurrentParticipant, body: AnswerCreate) -> Optional[AnswerPublic]:
    """The stored answer with ``body.client_answer_id`` (as :func:`record_answer` returned it)."""
    stored = session.execute(
        select(Response).where(Response.client_answer_id == str(body.client_answer_id))
    ).scalar_one_or_none()
    return None if stored is None else _replay(session, current, stored, body)


# The answer path's statements, built once (the hot path runs them on the session's connection,
# skipping the ORM layer).
_SELECT_ANSWERED = (
    select(Response.trial_index, Response.client_answer_id, Response.answer, Response.correct,
           Response.points)
    .where(Response.participant_id == bindparam("pid")))
_SELECT_TRIALS = (
    select(TrialAssignment.order_index, TrialAssignment.stimulus_id, Stimulus.truth,
           Stimulus.duration_s, TrialAssignment.presentations)
    .join(Stimulus, Stimulus.id == TrialAssignment.stimulus_id)
    .where(TrialAssignment.participant_id == bindparam("pid")))
_INSERT_RESPONSE = insert(Response)
_MARK_COMPLETED = (update(Participant).where(Participant.id == bindparam("pid"))
                   .values(completed_at=bindparam("done_at")))


def record_answer(session: Session, current: CurrentParticipant, body: AnswerCreate, *,
                  received_at: datetime, rule: ScoringRule = DEFAULT_RULE) -> AnswerPublic:
    """Store one answer, scored, exactly once; returns it with the score so far. Commits.

    Idempotent: the same ``client_answer_id`` (same participant, trial and answer) returns the
    stored answer again, however often and however concurrently it is sent.

    Raises:
        InvalidTrial: ``trial_index`` is not one of the participant's trials.
        AnswerConflict: the trial already has another answer, the trial is not the next
            unanswered one, or the id was used for something else.
    """
    try:
        result = add_answer(session, current, body, received_at=received_at, rule=rule)
    except BaseException:
        session.rollback()
        raise
    session.commit()
    return result


def add_answer(session: Session, current: CurrentParticipant, body: AnswerCreate, *,
               received_at: datetime, rule: ScoringRule = DEFAULT_RULE) -> AnswerPublic:
    """:func:`record_answer` without the commit (the caller commits; used for group commit).

    Its writes happen inside a savepoint: when it raises, nothing of it remains.
    """
    client_answer_id = str(body.client_answer_id)
    pid = current.participant_id
    connection = session.connection()
    answered = connection.execute(_SELECT_ANSWERED, {"pid": pid}).all()
    trials = connection.execute(_SELECT_TRIALS, {"pid": pid}).all()
    for row in answered:
        if row.client_answer_id == client_answer_id:
            if row.trial_index != body.trial_index or row.answer != body.answer:
                raise AnswerConflict(
                    f"client_answer_id was already used for trial {row.trial_index} "
                    f"with answer {row.answer!r}")
            return _public(current, client_answer_id=client_answer_id, trial_index=row.trial_index,
                           answer=row.answer, correct=row.correct, points=row.points,
                           score=sum(r.points for r in answered if r.trial_index <= row.trial_index),
                           trial_count=len(trials))
    by_index = {t.order_index: t for t in trials}
    trial = by_index.get(body.trial_index)
    if trial is None:
        raise InvalidTrial(f"trial_index {body.trial_index} is not in 0..{len(trials) - 1}")
    done = {row.trial_index for row in answered}
    if body.trial_index in done:
        raise AnswerConflict(f"trial {body.trial_index} is already answered (with another client_answer_id)")
    next_index = min(set(by_index) - done)
    if body.trial_index != next_index:
        raise AnswerConflict(f"trial {body.trial_index} is out of order: the next trial is {next_index}")
    correct, points = rule.score(answer=body.answer, truth=trial.truth,
                                 response_s=body.response_ms / 1000.0, duration_s=trial.duration_s)
    try:
        with session.begin_nested():
            # begin_nested() is lazy: the SAVEPOINT is emitted when the session hands out its
            # connection, so ask for it here (the same connection) rather than reusing the one
            # from above, whose statements would run outside the savepoint; on PostgreSQL a
            # failed INSERT would then abort the whole transaction.
            connection = session.connection()
            connection.execute(_INSERT_RESPONSE, {
                "participant_id": pid, "trial_index": body.trial_index,
                "stimulus_id": trial.stimulus_id, "client_answer_id": client_answer_id,
                "answer": body.answer, "correct": correct, "points": points,
                "response_ms": body.response_ms, "media_time_s": body.media_time_s,
                "dropped_frames": body.dropped_frames, "presented_frames": body.presented_frames,
                "client_first_frame_at": body.client_first_frame_at,
                "client_clicked_at": body.client_clicked_at, "server_received_at": received_at,
                "presentations": trial.presentations})
            if len(done) + 1 == len(trials):
                connection.execute(_MARK_COMPLETED, {"pid": pid, "done_at": received_at})
    except IntegrityError:
        # A concurrent duplicate committed first (PostgreSQL: the INSERT waited for it and then
        # hit the constraint), or the id belongs to someone else: return the stored row.
        result = get_answer(session, current, body)
        if result is None:
            raise AnswerConflict(
                f"trial {body.trial_index} is already answered (with another client_answer_id)") from None
        return result
    return _public(current, client_answer_id=client_answer_id, trial_index=body.trial_index,
                   answer=body.answer, correct=correct, points=points,
                   score=sum(row.points for row in answered) + points, trial_count=len(trials))


# ---------------------------------------------------------------------- presentations


_NEXT_UNANSWERED = (
    select(func.min(TrialAssignment.order_index))
    .where(TrialAssignment.participant_id == bindparam("pid"),
           ~select(Response.id).where(Response.participant_id == TrialAssignment.participant_id,
                                      Response.trial_index == TrialAssignment.order_index)
           .exists()))
# Counts a presentation unless it is the last one reported (a retry): on PostgreSQL a concurrent
# duplicate waits for the row lock and then re-checks the WHERE, so it counts once too.
_COUNT_PRESENTATION = (
    update(TrialAssignment)
    .where(TrialAssignment.participant_id == bindparam("pid"),
           TrialAssignment.order_index == bindparam("idx"),
           (TrialAssignment.presentation_client_id.is_(None))
           | (TrialAssignment.presentation_client_id != bindparam("cid")))
    .values(presentations=TrialAssignment.presentations + 1,
            presentation_client_id=bindparam("cid"),
            presented_at=func.coalesce(TrialAssignment.presented_at,
                                       bindparam("now", type_=UTCDateTime()))))
_SELECT_PRESENTATION = (
    select(TrialAssignment.presented_at, TrialAssignment.presentations)
    .where(TrialAssignment.participant_id == bindparam("pid"),
           TrialAssignment.order_index == bindparam("idx")))


def add_presentation(session: Session, current: CurrentParticipant, trial_index: int,
                     body: PresentationCreate, *, received_at: datetime) -> PresentationPublic:
    """Count one page load's presentation of trial ``trial_index`` (the caller commits).

    The first report sets ``presented_at`` (server time) and ``presentations = 1``; a report
    with another ``client_presentation_id`` (a new page load) adds one; a retry with the last
    reported id changes nothing. (Only the last id is kept: a retry from an earlier page load
    arriving after a newer one counts again — the page cannot send it once it has been left.)

    Raises:
        NotNextTrial: ``trial_index`` is not the participant's next unanswered trial.
    """
    pid = current.participant_id
    connection = session.connection()
    # Refusals are raised before anything is written (the batched writer's contract).
    next_index = connection.execute(_NEXT_UNANSWERED, {"pid": pid}).scalar_one_or_none()
    if next_index is None or next_index != trial_index:
        raise NotNextTrial(
            f"trial {trial_index} is not the next unanswered trial"
            + ("" if next_index is None else f" (that is {next_index})"))
    connection.execute(_COUNT_PRESENTATION, {
        "pid": pid, "idx": trial_index, "cid": str(body.client_presentation_id),
        "now": received_at})
    row = connection.execute(_SELECT_PRESENTATION, {"pid": pid, "idx": trial_index}).one()
    return PresentationPublic(trial_index=trial_index, presented_at=row.presented_at,
                              presentations=row.presentations)


# ---------------------------------------------------------------------- counts (tests, bench)


def response_counts(session: Session, study_slug: str, *, include_bots: bool = True) -> dict[str, int]:
    """``{responses, distinct_client_ids, distinct_trials, participants, completed}`` of a study."""
    study_id = session.execute(select(Study.id).where(Study.slug == study_slug)).scalar_one()
    base = (select(Response).join(Participant, Participant.id == Response.participant_id)
            .where(Participant.study_id == study_id))
    people = select(Participant).where(Participant.study_id == study_id)
    if not include_bots:
        base = base.where(Participant.is_bot.is_(False))
        people = people.where(Participant.is_bot.is_(False))
    sub = base.subquery()
    row = session.execute(select(
        func.count(), func.count(func.distinct(sub.c.client_answer_id)),
        # BIGINT: on PostgreSQL an INTEGER product overflows from participant id 21475 on.
        func.count(func.distinct(cast(sub.c.participant_id, BigInteger) * 100_000
                                 + sub.c.trial_index)))
        .select_from(sub)).one()
    psub = people.subquery()
    participants, completed = session.execute(
        select(func.count(), func.count(psub.c.completed_at)).select_from(psub)).one()
    return {"responses": row[0], "distinct_client_ids": row[1], "distinct_trials": row[2],
            "participants": participants, "completed": completed}
