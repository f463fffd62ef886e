"""Researcher routes (``/api/admin``): studies, progress, the Fig 5.8 analysis and exports.

Every route depends on :data:`~server.api.deps.ResearcherDep`: 401 without a login, 403 for a
state-changing request without the CSRF header.

Creating a study (``POST /api/admin/studies``) designs a stimulus set
(:func:`studies.legibility.stimuli.design_stimulus_set`, ``strict=False``: a best-effort set is
accepted and its coverage reported) plus a practice trial, renders every video
(:mod:`studies.legibility.render`) and inserts the study. That takes from seconds to many
minutes, so it ALWAYS runs in a background thread and the request answers 202 at once with
``status: "creating"``. While it runs, the study appears in ``GET /api/admin/studies`` (and
``GET /api/admin/studies/{slug}``) with ``status`` ``"creating"`` and ``creation``
``{stage: "queued"|"designing"|"rendering"|"saving", done, total, message}``; on success it is
an ordinary study (status ``closed``: open it once you have checked it); on failure its status is
``"failed"`` with ``error`` (the slug may then be reused). Builds run one at a time (a lock),
the job table lives in memory: a server restart forgets unfinished builds (nothing is written
to the database until the very end, in one transaction, so no half-made study is left).

Bots (participants enrolled with ``bot: true``) are left out of progress and analysis unless
``include_bots=true``; exports include them unless ``include_bots=false``, with an ``is_bot``
column either way. Responses whose video was presented again after a reload
(``presentations > 1`` in the export) are left out of the analysis unless
``include_rewatched=true``; the result says how many.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import statistics
import threading
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Annotated, Any, Iterator, Literal, Optional

from fastapi import APIRouter, HTTPException, Path as PathParam, Query, Request, status
from fastapi.responses import JSONResponse, StreamingResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import crud
from server.api.deps import ReadSessionDep, ResearcherDep, SessionDep, SettingsDep
from server.models import Decline, Participant, Response, Stimulus, Study, utcnow
from server.schemas import StimulusCreate

log = logging.getLogger(__name__)

router = APIRouter(prefix="/api/admin", tags=["admin"])

Slug = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_-]{1,64}$")]
IncludeBots = Annotated[bool, Query(description="count synthetic participants too")]


# ---------------------------------------------------------------------- bodies


class StudyCreate(BaseModel):
    """``POST /api/admin/studies``: a new study from a designed stimulus set."""

    model_config = ConfigDict(extra="forbid")

    slug: str = Field(..., pattern=r"^[a-z0-9][a-z0-9_-]{0,63}$")
    title: str = Field(..., min_length=1, max_length=200)
    stimulus_count: int = Field(15, ge=1, le=200, strict=True)
    stimulus_seed: int = Field(0, ge=0, le=2**62, strict=True)
    completion_code: str = Field(..., pattern=r"^[A-Za-z0-9_-]{1,64}$")
    redirect_url: Optional[str] = Field(None, max_length=500, pattern=r"^https?://")
    instructions: Optional[str] = Field(None, max_length=5000,
                                        description="default: the demo study's instructions")
    video_size_px: int = Field(720, ge=64, le=1440, multiple_of=2, strict=True)
    fps: int = Field(30, ge=10, le=60, strict=True)
    candidates: int = Field(600, ge=1, le=5000, strict=True,
                            description="most episodes simulated while designing the set")


class ProgressPublic(BaseModel):
    started: int
    completed: int
    declined: int
    median_duration_s: Optional[float]


class CreationPublic(BaseModel):
    stage: str
    done: int
    total: int
    message: str = ""


class StudyAdminPublic(BaseModel):
    slug: str
    title: str
    status: Literal["open", "closed", "creating", "failed"]
    stimulus_count: int
    stimulus_seed: Optional[int] = None
    completion_code: Optional[str] = None
    redirect_url: Optional[str] = None
    created_at: Optional[datetime] = None
    participant_url: str
    progress: Optional[ProgressPublic] = None
    creation: Optional[CreationPublic] = None
    error: Optional[str] = None
    design: Optional[dict[str, Any]] = None


# ---------------------------------------------------------------------- background builds


@dataclass
class CreationJob:
    """A study being built in the background (kept in ``app.state.study_jobs``)."""

    body: StudyCreate
    stage: str = "queued"
    done: int = 0
    total: int = 0
    message: str = ""
    error: Optional[str] = None
    design: Optional[dict[str, Any]] = None
    finished: threading.Event = field(default_factory=threading.Event)

    def public(self, base_url: str) -> StudyAdminPublic:
        b = self.body
        return StudyAdminPublic(
            slug=b.slug, title=b.title, status="failed" if self.error else "creating",
            stimulus_count=b.stimulus_count, stimulus_seed=b.stimulus_seed,
            completion_code=b.completion_code, redirect_url=b.redirect_url,
            participant_url=f"{base_url}/study/{b.slug}", error=self.error, design=self.design,
            creation=CreationPublic(stage=self.stage, done=self.done, total=self.total,
                                    message=self.message))


_build_lock = threading.Lock()
_jobs_lock = threading.Lock()


def _jobs(request_or_app: Any) -> dict[str, CreationJob]:
    app = getattr(request_or_app, "app", request_or_app)
    jobs = getattr(app.state, "study_jobs", None)
    if jobs is None:
        jobs = app.state.study_jobs = {}
    return jobs


def build_stimuli(body: StudyCreate, settings: Any, job: CreationJob) -> list[StimulusCreate]:
    """Design, render and install the stimuli of a new study (runs in the build thread).

    Returns the rows to insert: the practice trial (position 0) then the designed stimuli in
    order of complexity. Updates ``job`` (stage, done, total) as it goes.
    """
    from server.demo import install_video
    from studies.legibility.render import render_stimulus
    from studies.legibility.stimuli import design_stimulus_set, practice_stimulus

    job.stage, job.done, job.total = "designing", 0, body.candidates

    def on_design(done: int, total: int) -> None:
        job.done, job.total = done, total

    designed = design_stimulus_set(count=body.stimulus_count, seed=body.stimulus_seed,
                                   candidates=max(body.candidates, body.stimulus_count),
                                   strict=False, progress=on_design)
    job.design = designed.report()
    if not designed.covered:
        job.message = (f"best effort: the set misses the complexity targets by up to "
                       f"{designed.max_error:.3f}")
    practice = practice_stimulus(seed=body.stimulus_seed)
    everything = [practice, *designed.stimuli]
    job.stage, job.done, job.total = "rendering", 0, len(everything)
    render_dir = Path(settings.data_dir) / "renders"
    rows: list[StimulusCreate] = []
    for position, stimulus in enumerate(everything):
        video = render_stimulus(stimulus, out_dir=render_dir, size=body.video_size_px, fps=body.fps)
        sha, name = install_video(video.path, Path(settings.stimuli_dir))
        rows.append(stimulus_row(stimulus, position, sha, name, video=video.to_dict(),
                                 practice=position == 0))
        job.done = position + 1
    return rows


def stimulus_row(stimulus: Any, position: int, sha: str, name: str, *,
                 video: Optional[dict[str, Any]] = None, practice: bool = False) -> StimulusCreate:
    """The database row of a :class:`studies.legibility.stimuli.Stimulus` and its video."""
    meta = stimulus.to_dict()
    if video:
        meta["video"] = video
    return StimulusCreate(
        key=str(stimulus.id), position=position, seed=int(stimulus.seed), planner=str(stimulus.planner),
        complexity=float(stimulus.complexity), red=int(stimulus.red), blue=int(stimulus.blue),
        truth=str(stimulus.truth), passing_time_s=float(stimulus.passing_time_s),
        duration_s=float(stimulus.duration_s), file_sha256=sha, file_name=name,
        is_practice=practice, meta=meta)


def _run_build(app: Any, job: CreationJob) -> None:
    from server.demo import DEMO_INSTRUCTIONS

    body = job.body
    settings, database = app.state.settings, app.state.db
    started = time.perf_counter()
    try:
        with _build_lock:
            rows = build_stimuli(body, settings, job)
            job.stage = "saving"
            with database.session() as session:
                crud.create_study(session, slug=body.slug, title=body.title,
                                  completion_code=body.completion_code,
                                  redirect_url=body.redirect_url,
                                  instructions=body.instructions if body.instructions is not None
                                  else DEMO_INSTRUCTIONS,
                                  stimulus_seed=body.stimulus_seed, stimuli=rows, status="closed")
        log.info("study %s created in %.1f s", body.slug, time.perf_counter() - started)
        with _jobs_lock:
            _jobs(app).pop(body.slug, None)
    except IntegrityError:
        job.error = f"a study {body.slug!r} already exists"
    except Exception as error:  # noqa: BLE001 - reported to the researcher
        job.error = f"{type(error).__name__}: {error}"
        log.error("building study %s failed:\n%s", body.slug, traceback.format_exc())
    finally:
        job.finished.set()


# ---------------------------------------------------------------------- queries


def _study_or_404(session: Session, slug: str) -> Study:
    study = crud.get_study(session, slug)
    if study is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no study {slug!r}")
    return study


def study_progress(session: Session, study_id: int, *, include_bots: bool = False) -> ProgressPublic:
    """Participants who started (consented), completed, declines, median completion time."""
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


def _study_public(session: Session, study: Study, base_url: str) -> StudyAdminPublic:
    count = session.execute(select(func.count()).select_from(Stimulus).where(
        Stimulus.study_id == study.id, Stimulus.is_practice.is_(False))).scalar_one()
    return StudyAdminPublic(
        slug=study.slug, title=study.title, status=study.status, stimulus_count=int(count),
        stimulus_seed=study.stimulus_seed, completion_code=study.completion_code,
        redirect_url=study.redirect_url, created_at=study.created_at,
        participant_url=f"{base_url}/study/{study.slug}",
        progress=study_progress(session, study.id))


def response_rows(session: Session, study: Study, *, include_bots: bool) -> list[dict[str, Any]]:
    """One dict per stored response of the study (the export rows), in participant/trial order."""
    query = (select(Response, Participant, Stimulus)
             .join(Participant, Participant.id == Response.participant_id)
             .join(Stimulus, Stimulus.id == Response.stimulus_id)
             .where(Participant.study_id == study.id)
             .order_by(Participant.id, Response.trial_index))
    if not include_bots:
        query = query.where(Participant.is_bot.is_(False))
    rows = []
    for response, participant, stimulus in session.execute(query).all():
        rows.append({
            "study": study.slug,
            "participant_id": participant.id,
            "prolific_pid": participant.prolific_pid,
            "prolific_study_id": participant.study_id_param,
            "prolific_session_id": participant.session_id_param,
            "is_bot": participant.is_bot,
            "trial_index": response.trial_index,
            "stimulus_id": stimulus.id,
            "stimulus_key": stimulus.key,
            "planner": stimulus.planner,
            "complexity": stimulus.complexity,
            "duration_s": stimulus.duration_s,
            "passing_time_s": stimulus.passing_time_s,
            "truth": stimulus.truth,
            "answer": response.answer,
            "correct": response.correct,
            "points": response.points,
            "response_ms": response.response_ms,
            "media_time_s": response.media_time_s,
            "dropped_frames": response.dropped_frames,
            "presented_frames": response.presented_frames,
            "client_first_frame_at": response.client_first_frame_at,
            "client_clicked_at": response.client_clicked_at,
            "server_received_at": response.server_received_at.isoformat(),
            "client_answer_id": response.client_answer_id,
            "presentations": response.presentations,
        })
    return rows


EXPORT_COLUMNS = ("study", "participant_id", "prolific_pid", "prolific_study_id",
                  "prolific_session_id", "is_bot", "trial_index", "stimulus_id", "stimulus_key",
                  "planner", "complexity", "duration_s", "passing_time_s", "truth", "answer",
                  "correct", "points", "response_ms", "media_time_s", "dropped_frames",
                  "presented_frames", "client_first_frame_at", "client_clicked_at",
                  "server_received_at", "client_answer_id", "presentations")


def rewatched(row: dict[str, Any]) -> bool:
    """The response's video was presented again after a reload (``presentations > 1``): the
    participant may have re-watched it, so its response time is not comparable."""
    return (row.get("presentations") or 0) > 1


def analysis_input(rows: list[dict[str, Any]], *,
                   include_rewatched: bool = False) -> list[dict[str, Any]]:
    """The rows :mod:`studies.legibility.analysis` takes (answered and timed-out trials).

    Responses to re-watched videos (:func:`rewatched`) are left out unless ``include_rewatched``.
    """
    if not include_rewatched:
        rows = [r for r in rows if not rewatched(r)]
    return [{"participant_id": r["participant_id"], "stimulus_id": r["stimulus_id"],
             "complexity": r["complexity"], "duration_s": r["duration_s"],
             "passing_time_s": r["passing_time_s"], "correct": bool(r["correct"]),
             "response_s": r["response_ms"] / 1000.0} for r in rows]


def _json_safe(value: Any) -> Any:
    """NaN/inf → None, numpy scalars/arrays → Python (the analysis is JSON-ready, mostly)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "tolist"):
        return _json_safe(value.tolist())
    if hasattr(value, "item"):
        return _json_safe(value.item())
    return value


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str) and value[:1] in ("=", "+", "@", "\t", "\r"):
        return "'" + value  # no formula injection when opened in a spreadsheet
    return value


# ---------------------------------------------------------------------- routes


@router.get("/studies", response_model=list[StudyAdminPublic])
def list_studies(researcher: ResearcherDep, request: Request, session: ReadSessionDep,
                 settings: SettingsDep) -> list[StudyAdminPublic]:
    """Every study with its progress, and the studies being built."""
    base = settings.base_url
    studies = session.execute(select(Study).order_by(Study.created_at.desc(), Study.id.desc())).scalars().all()
    out = [_study_public(session, s, base) for s in studies]
    known = {s.slug for s in out}
    with _jobs_lock:
        jobs = list(_jobs(request).values())
    return [job.public(base) for job in jobs if job.body.slug not in known] + out


@router.post("/studies", response_model=StudyAdminPublic, status_code=status.HTTP_202_ACCEPTED)
def create_study(body: StudyCreate, researcher: ResearcherDep, request: Request,
                 session: ReadSessionDep, settings: SettingsDep) -> StudyAdminPublic:
    """Start building a study in the background: 202 with ``status: "creating"`` (poll the list)."""
    if crud.get_study(session, body.slug) is not None:
        raise HTTPException(status.HTTP_409_CONFLICT, f"a study {body.slug!r} already exists")
    job = CreationJob(body=body)
    with _jobs_lock:
        jobs = _jobs(request)
        running = jobs.get(body.slug)
        if running is not None and running.error is None:
            raise HTTPException(status.HTTP_409_CONFLICT, f"study {body.slug!r} is being created")
        jobs[body.slug] = job
    thread = threading.Thread(target=_run_build, args=(request.app, job),
                              name=f"build-study-{body.slug}", daemon=True)
    thread.start()
    log.info("researcher %s started building study %s", researcher.username, body.slug)
    return job.public(settings.base_url)


@router.get("/studies/{slug}", response_model=StudyAdminPublic)
def read_study(slug: Slug, researcher: ResearcherDep, request: Request, session: ReadSessionDep,
               settings: SettingsDep) -> StudyAdminPublic:
    """One study (or the state of its build)."""
    study = crud.get_study(session, slug)
    if study is not None:
        return _study_public(session, study, settings.base_url)
    with _jobs_lock:
        job = _jobs(request).get(slug)
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no study {slug!r}")
    return job.public(settings.base_url)


def _set_status(slug: str, new_status: str, session: Session, settings: Any) -> StudyAdminPublic:
    study = crud.set_study_status(session, slug, new_status)
    if study is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no study {slug!r}")
    return _study_public(session, study, settings.base_url)


@router.post("/studies/{slug}/open", response_model=StudyAdminPublic)
def open_study(slug: Slug, researcher: ResearcherDep, session: SessionDep,
               settings: SettingsDep) -> StudyAdminPublic:
    """Open the study to new participants."""
    return _set_status(slug, "open", session, settings)


@router.post("/studies/{slug}/close", response_model=StudyAdminPublic)
def close_study(slug: Slug, researcher: ResearcherDep, session: SessionDep,
                settings: SettingsDep) -> StudyAdminPublic:
    """Close the study to new participants (unfinished ones may still finish)."""
    return _set_status(slug, "closed", session, settings)


@router.get("/studies/{slug}/progress", response_model=ProgressPublic)
def progress(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
             include_bots: IncludeBots = False) -> ProgressPublic:
    """``{started, completed, declined, median_duration_s}`` (bots left out unless asked)."""
    return study_progress(session, _study_or_404(session, slug).id, include_bots=include_bots)


@router.get("/studies/{slug}/analysis")
def analysis(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
             include_bots: IncludeBots = False,
             include_rewatched: Annotated[bool, Query(
                 description="keep responses whose video was presented again after a reload "
                             "(presentations > 1)")] = False) -> JSONResponse:
    """The Fig 5.8 analysis (:func:`studies.legibility.analysis.analyse`) of the responses.

    Responses whose video was presented more than once (the page was reloaded during the trial,
    so it could be re-watched: ``presentations > 1``) are left out unless
    ``include_rewatched=true``; ``n_rewatched_excluded`` and a message say how many.
    """
    from studies.legibility import analysis as legibility

    study = _study_or_404(session, slug)
    all_rows = response_rows(session, study, include_bots=include_bots)
    rows = analysis_input(all_rows, include_rewatched=include_rewatched)
    excluded = len(all_rows) - len(rows)
    result = legibility.analyse(rows)
    payload = _json_safe(result)
    if isinstance(payload, dict):
        messages = list(payload.get("messages") or [])
        if not include_rewatched:
            messages.insert(0, f"{excluded} responses excluded: their video was presented again "
                               f"after a reload (presentations > 1; include_rewatched=true keeps them)")
        payload = {"study": study.slug, "include_bots": include_bots,
                   "include_rewatched": include_rewatched, "n_rewatched_excluded": excluded,
                   **payload, "messages": messages}
    return JSONResponse(payload, headers={"Cache-Control": "no-store"})


@router.get("/studies/{slug}/export.json")
def export_json(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
                include_bots: IncludeBots = True) -> JSONResponse:
    """Every response as JSON: ``{study, exported_at, columns, rows: [...]}``."""
    study = _study_or_404(session, slug)
    rows = response_rows(session, study, include_bots=include_bots)
    body = {"study": study.slug, "exported_at": utcnow().isoformat(), "include_bots": include_bots,
            "columns": list(EXPORT_COLUMNS), "rows": _json_safe(rows)}
    return JSONResponse(body, headers={
        "Cache-Control": "no-store",
        "Content-Disposition": f'attachment; filename="{study.slug}-responses.json"'})


@router.get("/studies/{slug}/export.csv")
def export_csv(slug: Slug, researcher: ResearcherDep, session: ReadSessionDep,
               include_bots: IncludeBots = True) -> StreamingResponse:
    """Every response as CSV (one row per response, a header row first)."""
    study = _study_or_404(session, slug)
    rows = response_rows(session, study, include_bots=include_bots)

    def generate() -> Iterator[str]:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(EXPORT_COLUMNS)
        for row in rows:
            writer.writerow([_csv_cell(row[c]) for c in EXPORT_COLUMNS])
            if buffer.tell() > 1 << 16:
                yield buffer.getvalue()
                buffer.seek(0)
                buffer.truncate()
        yield buffer.getvalue()

    return StreamingResponse(generate(), media_type="text/csv; charset=utf-8", headers={
        "Cache-Control": "no-store",
        "Content-Disposition": f'attachment; filename="{study.slug}-responses.csv"'})
