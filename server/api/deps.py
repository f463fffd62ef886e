"""Dependencies of the routes, as ``Annotated`` aliases (after full-stack-fastapi-template).

- ``SettingsDep`` — the app's :class:`~server.settings.Settings`;
- ``DatabaseDep`` — the app's :class:`~server.db.Database` (for routes that manage their own
  sessions);
- ``SessionDep`` — a session that may write (SQLite: ``BEGIN IMMEDIATE`` on first use);
- ``ReadSessionDep`` — a session for reads only (never takes the write lock);
- ``ParticipantDep`` — the :class:`~server.crud.CurrentParticipant` of the ``X-Session-Token``
  header (401 when missing, unknown or expired).

The researcher side (``server.api.routes.auth``) adds its dependencies in the marked section at
the end of this file.
"""

from __future__ import annotations

from typing import Annotated, Iterator, Optional

from fastapi import Depends, Header, HTTPException, Request, status
from sqlalchemy.orm import Session

from server import crud
from server.db import Database
from server.ratelimit import TokenBuckets
from server.settings import Settings


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_database(request: Request) -> Database:
    return request.app.state.db


SettingsDep = Annotated[Settings, Depends(get_settings)]
DatabaseDep = Annotated[Database, Depends(get_database)]


def get_session(db: DatabaseDep) -> Iterator[Session]:
    with db.session() as session:
        yield session


def get_read_session(db: DatabaseDep) -> Iterator[Session]:
    with db.read_session() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]
ReadSessionDep = Annotated[Session, Depends(get_read_session)]


def get_current_participant(
        db: DatabaseDep,
        x_session_token: Annotated[Optional[str], Header(max_length=128)] = None,
) -> crud.CurrentParticipant:
    if not x_session_token:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "missing X-Session-Token header")
    with db.read_session() as session:
        current = crud.participant_by_token(session, x_session_token)
    if current is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "unknown or expired session token")
    return current


ParticipantDep = Annotated[crud.CurrentParticipant, Depends(get_current_participant)]


async def get_answer_limiter(request: Request) -> TokenBuckets:
    return request.app.state.answer_limiter


AnswerLimiterDep = Annotated[TokenBuckets, Depends(get_answer_limiter)]


def rate_limited(wait_s: float) -> HTTPException:
    """A 429 telling the client when to retry."""
    return HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, "too many requests; retry later",
                         headers={"Retry-After": str(max(1, int(wait_s + 0.999)))})


# --------------------------------------------------------------------------------------------
# Researcher authentication (server.auth, server.api.routes.auth).
# --------------------------------------------------------------------------------------------

from server import auth as _auth  # noqa: E402  (kept with the section it serves)


def get_current_researcher(request: Request, db: DatabaseDep) -> _auth.Researcher:
    """The logged-in researcher: 401 without a live ``socnav_session`` cookie, 403 when a
    POST/PUT/PATCH/DELETE lacks the session's ``X-CSRF-Token`` (see :mod:`server.auth`)."""
    with db.read_session() as session:
        return _auth.researcher_from_request(request, session)


#: Every researcher route depends on this (cookie session + CSRF on state-changing methods).
ResearcherDep = Annotated[_auth.Researcher, Depends(get_current_researcher)]
