"""Studies: get, create, open/close, what participants and researchers see of them, declines,
and the stimuli of a study.

Functions take a :class:`~sqlalchemy.orm.Session` and return plain values, schemas or ``None``
(no such study); writers commit.
"""

from __future__ import annotations

import statistics
from datetime import datetime
from typing import Iterable, Optional

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.models import Decline, Participant, Stimulus, Study, utcnow
from server.schemas import (PracticePublic, ProgressPublic, StimulusCreate, StudyAdminPublic,
                            StudyPublic, StudyStimuliPublic)
from server.scoring import DEFAULT_RULE, ScoringRule
from server.stimulus_rows import stimulus_public, video_url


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


def list_studies(session: Session) -> list[Study]:
    """Every study, the newest first."""
    return list(session.execute(
        select(Study).order_by(Study.created_at.desc(), Study.id.desc())).scalars().all())


def study_progress(session: Session, study_id: int, *, include_bots: bool = False) -> ProgressPublic:
    """Participants who started (consented), completed, declines, median completion time (s);
    synthetic participants (bots) left out unless ``include_bots``."""
    people = select(Participant.consented_at, Participant.completed_at).where(
        Participant.study_id == study_id)
    if not include_bots:
        people = people.where(Participant.is_bot.is_(False))
    rows = session.execute(people).all()
    durations = [(done - start).total_seconds() for start, done in rows if done is not None]
    declined = session.execute(select(func.count()).select_from(Decline)
                               .where(Decline.study_id == study_id)).scalar_one()
    return ProgressPublic(started=len(rows), completed=len(durations), declined=int(declined),
                          median_duration_s=statistics.median(durations) if durations else None)


def study_admin_public(session: Session, study: Study, base_url: str) -> StudyAdminPublic:
    """A study as researchers see it: its settings, trial count, participant URL and progress."""
    count = session.execute(select(func.count()).select_from(Stimulus).where(
        Stimulus.study_id == study.id, Stimulus.is_practice.is_(False))).scalar_one()
    return StudyAdminPublic(
        slug=study.slug, title=study.title, status=study.status, stimulus_count=int(count),
        stimulus_seed=study.stimulus_seed, completion_code=study.completion_code,
        redirect_url=study.redirect_url, created_at=study.created_at,
        participant_url=f"{base_url}/study/{study.slug}",
        progress=study_progress(session, study.id))


def study_stimuli(session: Session, study: Optional[str] = None,
                  key: Optional[str] = None) -> list[tuple[str, Stimulus]]:
    """``(study slug, stimulus row)`` of every stimulus (of study ``study``, with key ``key``
    when given), by study and position."""
    query = select(Study.slug, Stimulus).join(Stimulus, Stimulus.study_id == Study.id) \
        .order_by(Study.slug, Stimulus.position)
    if study is not None:
        query = query.where(Study.slug == study)
    if key is not None:
        query = query.where(Stimulus.key == key)
    return [(slug, row) for slug, row in session.execute(query).all()]


def study_stimuli_public(session: Session, slug: str) -> Optional[StudyStimuliPublic]:
    """The study's stimuli by position, as researchers see them (ground truth included), or
    ``None`` if there is no such study."""
    study = get_study(session, slug)
    if study is None:
        return None
    return StudyStimuliPublic(study=study.slug, stimuli=[
        stimulus_public(row) for _, row in study_stimuli(session, study.slug)])
