"""Public study information, enrolment (consent given) and consent declines."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Path, Response, status

from server import crud
from server.api.deps import (DatabaseDep, EnrolLimiterDep, ReadSessionDep, SessionDep,
                             SettingsDep, rate_limited)
from server.schemas import DeclinePublic, EnrolmentCreate, EnrolmentPublic, StudyPublic

router = APIRouter(prefix="/api/studies", tags=["studies"])

Slug = Annotated[str, Path(pattern=r"^[A-Za-z0-9_-]{1,64}$")]


@router.get("/{slug}", response_model=StudyPublic)
def read_study(slug: Slug, session: ReadSessionDep) -> StudyPublic:
    """The study's title, status, number of trials, instructions, scoring rule and practice video."""
    study = crud.study_public(session, slug)
    if study is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no study {slug!r}")
    return study


@router.post("/{slug}/sessions", response_model=EnrolmentPublic, status_code=status.HTTP_201_CREATED,
             responses={200: {"description": "resumed an unfinished participant (same PROLIFIC_PID)"},
                        403: {"description": "the study is closed"},
                        409: {"description": "this PROLIFIC_PID already completed the study"}})
def enrol(slug: Slug, body: EnrolmentCreate, response: Response, session: SessionDep,
          db: DatabaseDep, settings: SettingsDep, limiter: EnrolLimiterDep) -> EnrolmentPublic:
    """Enrol after consent: 201 with a new session token and the trial sequence, or 200 when an
    unfinished participant with the same PROLIFIC_PID resumes (a new token, the same trials)."""
    wait_s = limiter.take(None)
    if wait_s:
        raise rate_limited(wait_s)
    try:
        enrolment = crud.enrol(session, slug, body, ttl_s=settings.participant_session_ttl_s)
    except crud.NotFound as error:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(error)) from None
    except crud.StudyClosed as error:
        raise HTTPException(status.HTTP_403_FORBIDDEN, str(error)) from None
    except crud.AlreadyCompleted as error:
        raise HTTPException(status.HTTP_409_CONFLICT, str(error)) from None
    if not enrolment.created:
        response.status_code = status.HTTP_200_OK
    with db.read_session() as read:
        current = crud.participant_by_token(read, enrolment.session_token)
        assert current is not None
        state = crud.session_state(read, current)
    return EnrolmentPublic(session_token=enrolment.session_token, state=state)


@router.post("/{slug}/declines", response_model=DeclinePublic, status_code=status.HTTP_201_CREATED)
def decline(slug: Slug, session: SessionDep) -> DeclinePublic:
    """Someone declined consent: only a count (and the hour) is stored, nothing about them."""
    if crud.record_decline(session, slug) is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no study {slug!r}")
    return DeclinePublic()
