"""A participant's session: the state to resume from, and answer submission."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, status

from server import crud
from server.api.deps import (AnswerLimiterDep, ParticipantDep, ReadSessionDep, SessionDep,
                             rate_limited)
from server.models import utcnow
from server.schemas import AnswerCreate, AnswerPublic, SessionState

router = APIRouter(prefix="/api/session", tags=["session"])


@router.get("", response_model=SessionState)
def read_session_state(current: ParticipantDep, session: ReadSessionDep) -> SessionState:
    """The trial sequence, the answered trials, the next one (``null`` when done), the score and,
    once the last answer is committed, the completion code and redirect URL."""
    return crud.session_state(session, current)


@router.post("/answers", response_model=AnswerPublic,
             responses={409: {"description": "the trial has another answer, or is not next"},
                        429: {"description": "too many answers; retry after Retry-After seconds"}})
def submit_answer(body: AnswerCreate, request: Request, current: ParticipantDep,
                  session: SessionDep, limiter: AnswerLimiterDep) -> AnswerPublic:
    """Commit one answer (idempotent on ``client_answer_id``) and return its points and the score."""
    received_at = request.scope.get("socnav_received_at") or utcnow()
    wait_s = limiter.take(current.participant_id)
    if wait_s:
        raise rate_limited(wait_s)
    try:
        return crud.record_answer(session, current, body, received_at=received_at)
    except crud.InvalidTrial as error:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, str(error)) from None
    except crud.AnswerConflict as error:
        raise HTTPException(status.HTTP_409_CONFLICT, str(error)) from None
