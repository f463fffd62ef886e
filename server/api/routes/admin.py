"""Researcher routes (``/api/admin``): studies, progress, the Fig 5.8 analysis, exports and the
stimuli with their answers.

Every route depends on :data:`~server.api.deps.ResearcherDep`: 401 without a login, 403 for a
state-changing request without the CSRF header. A missing study is 404, a slug that is taken
(or being built) 409: :mod:`server.errors` refusals, answered by the app's exception handler.

Creating a study (``POST /api/admin/studies``) starts a background build
(:mod:`server.study_build`) and answers 202 at once with ``status: "creating"``; poll the list.

Bots (participants enrolled with ``bot: true``) are left out of progress and analysis unless
``include_bots=true``; exports include them unless ``include_bots=false``, with an ``is_bot``
column either way. Responses whose video was presented again after a reload
(``presentations > 1`` in the export) are left out of the analysis unless
``include_rewatched=true``; the result says how many (:mod:`server.export`).
"""

from __future__ import annotations

import logging
from typing import Annotated

from fastapi import APIRouter, Path as PathParam, Query, Request, status
from fastapi.responses import JSONResponse, StreamingResponse
from sqlalchemy.orm import Session

from server.api.methods import AllowAllMethodsRoute
from server import crud, export, study_build
from server.api.deps import ReadSessionDep, ResearcherDep, SessionDep, SettingsDep
from server.errors import NotFound
from server.models import Study, utcnow
from server.schemas import (IdentityConflictPublic, ProgressPublic, QuarantinedAnswerPublic,
                            ReleasePublic, StudyAdminPublic, StudyCreate, StudyStimuliPublic)

log = logging.getLogger(__name__)

router = APIRouter(prefix="/api/admin", tags=["admin"], route_class=AllowAllMethodsRoute, responses={
    401: {"description": "login required (the socnav_session cookie)"},
    403: {"description": "a state-changing request without the session's X-CSRF-Token"}})

#: For the routes under ``/studies/{slug}``.
_NOT_FOUND = {404: {"description": "no such study"}}


class CSVResponse(StreamingResponse):
    """A CSV download (documented as ``text/csv``)."""

    media_type = "text/csv"

Slug = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_-]{1,64}$")]
IncludeBots = Annotated[bool, Query(description="count synthetic participants too")]
IncludeRewatched = Annotated[bool, Query(
    description="keep responses whose video was presented again after a reload "
                "(presentations > 1)")]


def _study(session: Session, slug: str) -> Study:
    study = crud.get_study(session, slug)
    if study is None:
        raise NotFound(f"no study {slug!r}")
    return study


@router.get("/studies", response_model=list[StudyAdminPublic])
def list_studies(researcher: ResearcherDep, request: Request, session: ReadSessionDep,
                 settings: SettingsDep) -> list[StudyAdminPublic]:
    """Every study with its progress, and the studies being built."""
    return study_build.list_studies(request.app, session, settings.base_url)


@router.post("/studies", response_model=StudyAdminPublic, status_code=status.HTTP_202_ACCEPTED,
             responses={400: {"description": "the body is not parsable JSON"},
                        409: {"description": "the slug is taken (or being built)"}})
def create_study(body: StudyCreate, researcher: ResearcherDep, request: Request,
                 settings: SettingsDep) -> StudyAdminPublic:
    """Start building a study in the background: 202 with ``status: "creating"`` (poll the list)."""
    # looked up at request time, so a test can swap study_build.build_stimuli for a fast one
    job = study_build.start_build(request.app, body, build=study_build.build_stimuli)
    log.info("researcher %s started building study %s", researcher.username, body.slug)
    return job.public(settings.base_url)


@router.get("/studies/{slug}", response_model=StudyAdminPublic, responses=_NOT_FOUND)
def read_study(slug: Slug, researcher: ResearcherDep, request: Request, session: ReadSessionDep,
               settings: SettingsDep) -> StudyAdminPublic:
    """One study (or the state of its build)."""
    return study_build.read_study(request.app, session, slug, settings.base_url)


def _set_status(slug: str, new_status: str, session: Session, base_url: str) -> StudyAdminPublic:
    study = crud.set_study_status(session, slug, new_status)
    if study is None:
        raise NotFound(f"no study {slug!r}")
    return crud.study_admin_public(session, study, base_url)


@router.post("/studies/{slug}/open", response_model=StudyAdminPublic, responses=_NOT_FOUND)
def open_study(slug: Slug, researcher: ResearcherDep, session: SessionDep,
               settings: SettingsDep) -> StudyAdminPublic:
    """Open the study to new participants."""
    return _set_status(slug, "open", session, settings.base_url)


@router.post("/studies/{slug}/close", response_model=StudyAdminPublic, responses=_NOT_FOUND)
def close_study(slug: Slug, researcher: ResearcherDep, session: SessionDep,
                settings: SettingsDep) -> StudyAdminPublic:
    """Close the study to new participants (unfinished ones may still finish)."""
    return _set_status(slug, "closed", session, settings.base_url)


@router.get("/studies/{slug}/progress", response_model=ProgressPublic, responses=_NOT_FOUND)
def progress(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
             include_bots: IncludeBots = False) -> ProgressPublic:
    """``{started, completed, declined, median_duration_s}`` (bots left out unless asked)."""
    return crud.study_progress(session, _study(session, slug).id, include_bots=include_bots)


@router.get("/studies/{slug}/stimuli", response_model=StudyStimuliPublic, responses=_NOT_FOUND)
def stimuli(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep) -> StudyStimuliPublic:
    """The study's stimuli by position, with their ground truth and how to simulate them again
    (what a synthetic participant needs to play the observer: :mod:`server.bot`)."""
    result = crud.study_stimuli_public(session, slug)
    if result is None:
        raise NotFound(f"no study {slug!r}")
    return result


@router.get("/studies/{slug}/analysis", responses=_NOT_FOUND)
def analysis(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
             include_bots: IncludeBots = False,
             include_rewatched: IncludeRewatched = False) -> JSONResponse:
    """The Fig 5.8 analysis (:func:`studies.legibility.analysis.analyse`) of the responses.

    Responses whose video was presented more than once (the page was reloaded during the trial,
    so it could be re-watched: ``presentations > 1``) are left out unless
    ``include_rewatched=true``; ``n_rewatched_excluded`` and a message say how many.
    """
    study = _study(session, slug)
    rows = crud.response_rows(session, study, include_bots=include_bots)
    payload = export.analysis_body(study.slug, rows, include_bots=include_bots,
                                   include_rewatched=include_rewatched)
    return JSONResponse(payload, headers={"Cache-Control": "no-store"})


@router.get("/studies/{slug}/export.json", responses=_NOT_FOUND)
def export_json(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
                include_bots: IncludeBots = True) -> JSONResponse:
    """Every response as JSON: ``{study, exported_at, columns, rows: [...]}``."""
    study = _study(session, slug)
    rows = crud.response_rows(session, study, include_bots=include_bots)
    body = export.export_body(study.slug, rows, include_bots=include_bots,
                              exported_at=utcnow().isoformat())
    return JSONResponse(body, headers={
        "Cache-Control": "no-store",
        "Content-Disposition": f'attachment; filename="{study.slug}-responses.json"'})


@router.get("/studies/{slug}/export.csv", response_class=CSVResponse, responses={
    **_NOT_FOUND, 200: {"description": "one row per response, a header row first",
                        "content": {"text/csv": {"schema": {"type": "string"}}}}})
def export_csv(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
               include_bots: IncludeBots = True) -> CSVResponse:
    """Every response as CSV (one row per response, a header row first)."""
    study = _study(session, slug)
    rows = crud.response_rows(session, study, include_bots=include_bots)
    return CSVResponse(export.csv_chunks(rows), media_type="text/csv; charset=utf-8", headers={
        "Cache-Control": "no-store",
        "Content-Disposition": f'attachment; filename="{study.slug}-responses.csv"'})


# ------------------------------------------------------------------ participant identity, refused answers


@router.get("/studies/{slug}/participants/conflicts", response_model=list[IdentityConflictPublic],
            responses=_NOT_FOUND)
def identity_conflicts(slug: Slug, researcher: ResearcherDep,
                       session: ReadSessionDep) -> list[IdentityConflictPublic]:
    """Participants whose PROLIFIC_PID was enrolled again without its Prolific SESSION_ID or the
    page's resume secret (refused 409), most recent first: the dashboard lists them, with a
    release button for the one the researcher has confirmed (e.g. through Prolific messages)."""
    rows = crud.identity_conflicts(session, slug)
    if rows is None:
        raise NotFound(f"no study {slug!r}")
    return [IdentityConflictPublic(**row) for row in rows]


@router.post("/studies/{slug}/participants/{participant_id}/release", response_model=ReleasePublic,
             responses={404: {"description": "no such study or participant"},
                        409: {"description": "the participant has no PROLIFIC_PID"}})
def release_participant(slug: Slug, participant_id: Annotated[int, PathParam(ge=1, le=2**62)],
                        researcher: ResearcherDep, session: SessionDep,
                        settings: SettingsDep) -> ReleasePublic:
    """Release a participant: the next enrolment with their PROLIFIC_PID (within
    ``participant_release_ttl_s``) continues their session without proof, and their older
    session tokens stop working."""
    until = crud.release_participant(session, slug, participant_id,
                                     ttl_s=settings.participant_release_ttl_s)
    if until is None:
        raise NotFound(f"no participant {participant_id} in study {slug!r}")
    log.info("researcher %s released participant %s of %s", researcher.username, participant_id, slug)
    return ReleasePublic(participant_id=participant_id, released_until=until)


@router.get("/studies/{slug}/quarantine", response_model=list[QuarantinedAnswerPublic],
            responses=_NOT_FOUND)
def quarantine(slug: Slug, researcher: ResearcherDep,
               session: ReadSessionDep) -> list[QuarantinedAnswerPublic]:
    """Answers the server refused (409/422) that participants' pages reported instead of
    dropping them, newest first, as sent."""
    rows = crud.quarantined_answers(session, slug)
    if rows is None:
        raise NotFound(f"no study {slug!r}")
    return [QuarantinedAnswerPublic(**row) for row in rows]
