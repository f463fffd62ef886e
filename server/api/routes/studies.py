"""Public study information, enrolment (consent given) and consent declines.

Refusals (no such study 404, a closed study 403, a completed PROLIFIC_PID 409) are
:mod:`server.errors` classes raised by :mod:`server.crud` or here, answered by the app's one
exception handler.
"""

from __future__ import annotations

from typing import Annotated, Optional

from fastapi import APIRouter, Path, Request, Response, status

from server import crud
from server.api.deps import ReadSessionDep, rate_limited
from server.db import Database
from server.errors import NotFound
from server.schemas import DeclinePublic, EnrolmentCreate, EnrolmentPublic, StudyPublic

router = APIRouter(prefix="/api/studies", tags=["studies"])

Slug = Annotated[str, Path(pattern=r"^[A-Za-z0-9_-]{1,64}$")]


@router.get("/{slug}", response_model=StudyPublic)
def read_study(slug: Slug, session: ReadSessionDep) -> StudyPublic:
    """The study's title, status, number of trials, instructions, scoring rule and practice video."""
    study = crud.study_public(session, slug)
    if study is None:
        raise NotFound(f"no study {slug!r}")
    return study


def _enrol(db: Database, slug: str, body: EnrolmentCreate, ttl_s: float) -> tuple[bool, EnrolmentPublic]:
    with db.session() as session:
        enrolment = crud.enrol(session, slug, body, ttl_s=ttl_s)
    with db.read_session() as session:
        current = crud.participant_by_token(session, enrolment.session_token)
        assert current is not None
        state = crud.session_state(session, current)
    return enrolment.created, EnrolmentPublic(session_token=enrolment.session_token, state=state)


@router.post("/{slug}/sessions", response_model=EnrolmentPublic, status_code=status.HTTP_201_CREATED,
             responses={200: {"description": "resumed an unfinished participant (same PROLIFIC_PID)"},
                        403: {"description": "the study is closed"},
                        409: {"description": "this PROLIFIC_PID already completed the study"},
                        429: {"description": "too many enrolments; retry after Retry-After seconds"}})
async def enrol(slug: Slug, body: EnrolmentCreate, request: Request, response: Response) -> EnrolmentPublic:
    """Enrol after consent: 201 with a new session token and the trial sequence, or 200 when an
    unfinished participant with the same PROLIFIC_PID resumes (a new token, the same trials)."""
    state = request.app.state
    wait_s = state.enrol_limiter.take(None)
    if wait_s:
        raise rate_limited(wait_s)
    created, public = await state.db.run_write(_enrol, state.db, slug, body,
                                               state.settings.participant_session_ttl_s)
    if not created:
        response.status_code = status.HTTP_200_OK
    return public


def _decline(db: Database, slug: str) -> Optional[bool]:
    with db.session() as session:
        return crud.record_decline(session, slug)


@router.post("/{slug}/declines", response_model=DeclinePublic, status_code=status.HTTP_201_CREATED)
async def decline(slug: Slug, request: Request) -> DeclinePublic:
    """Someone declined consent: only a count (and the hour) is stored, nothing about them."""
    if await request.app.state.db.run_write(_decline, request.app.state.db, slug) is None:
        raise NotFound(f"no study {slug!r}")
    return DeclinePublic()
