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

from server import crud, export, study_build
from server.api.deps import ReadSessionDep, ResearcherDep, SessionDep, SettingsDep
from server.errors import NotFound
from server.models import Study, utcnow
from server.schemas import ProgressPublic, StudyAdminPublic, StudyCreate, StudyStimuliPublic

log = logging.getLogger(__name__)

router = APIRouter(prefix="/api/admin", tags=["admin"])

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


@router.post("/studies", response_model=StudyAdminPublic, status_code=status.HTTP_202_ACCEPTED)
def create_study(body: StudyCreate, researcher: ResearcherDep, request: Request,
                 settings: SettingsDep) -> StudyAdminPublic:
    """Start building a study in the background: 202 with ``status: "creating"`` (poll the list)."""
    # looked up at request time, so a test can swap study_build.build_stimuli for a fast one
    job = study_build.start_build(request.app, body, build=study_build.build_stimuli)
    log.info("researcher %s started building study %s", researcher.username, body.slug)
    return job.public(settings.base_url)


@router.get("/studies/{slug}", response_model=StudyAdminPublic)
def read_study(slug: Slug, researcher: ResearcherDep, request: Request, session: ReadSessionDep,
               settings: SettingsDep) -> StudyAdminPublic:
    """One study (or the state of its build)."""
    return study_build.read_study(request.app, session, slug, settings.base_url)


def _set_status(slug: str, new_status: str, session: Session, base_url: str) -> StudyAdminPublic:
    study = crud.set_study_status(session, slug, new_status)
    if study is None:
        raise NotFound(f"no study {slug!r}")
    return crud.study_admin_public(session, study, base_url)


@router.post("/studies/{slug}/open", response_model=StudyAdminPublic)
def open_study(slug: Slug, researcher: ResearcherDep, session: SessionDep,
               settings: SettingsDep) -> StudyAdminPublic:
    """Open the study to new participants."""
    return _set_status(slug, "open", session, settings.base_url)


@router.post("/studies/{slug}/close", response_model=StudyAdminPublic)
def close_study(slug: Slug, researcher: ResearcherDep, session: SessionDep,
                settings: SettingsDep) -> StudyAdminPublic:
    """Close the study to new participants (unfinished ones may still finish)."""
    return _set_status(slug, "closed", session, settings.base_url)


@router.get("/studies/{slug}/progress", response_model=ProgressPublic)
def progress(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
             include_bots: IncludeBots = False) -> ProgressPublic:
    """``{started, completed, declined, median_duration_s}`` (bots left out unless asked)."""
    return crud.study_progress(session, _study(session, slug).id, include_bots=include_bots)


@router.get("/studies/{slug}/stimuli", response_model=StudyStimuliPublic)
def stimuli(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep) -> StudyStimuliPublic:
    """The study's stimuli by position, with their ground truth and how to simulate them again
    (what a synthetic participant needs to play the observer: :mod:`server.bot`)."""
    result = crud.study_stimuli_public(session, slug)
    if result is None:
        raise NotFound(f"no study {slug!r}")
    return result


@router.get("/studies/{slug}/analysis")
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


@router.get("/studies/{slug}/export.json")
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


@router.get("/studies/{slug}/export.csv")
def export_csv(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
               include_bots: IncludeBots = True) -> StreamingResponse:
    """Every response as CSV (one row per response, a header row first)."""
    study = _study(session, slug)
    rows = crud.response_rows(session, study, include_bots=include_bots)
    return StreamingResponse(export.csv_chunks(rows), media_type="text/csv; charset=utf-8", headers={
        "Cache-Control": "no-store",
        "Content-Disposition": f'attachment; filename="{study.slug}-responses.csv"'})
