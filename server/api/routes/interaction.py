"""The online interaction session (thesis chapter 6 in browsers): pages, participant routes,
the websocket and the researcher's routes.

Participants (the session's code in the link is their capability; a seat's resume secret,
``X-Seat-Secret``, is the seat's):

- ``GET /interaction/{code}`` — the participant page (``static/interaction/index.html``);
- ``GET /api/interaction/{code}`` — title, seats taken, trials, trial length, the Likert items;
- ``POST /api/interaction/{code}/join`` — ``{"consent": true}`` takes the lowest free seat:
  ``{seat, helmet, secret}`` (409 when full or closed);
- ``POST /api/interaction/{code}/answers`` — a trial's Likert ratings, stored once;
- ``WS /api/interaction/{code}/ws`` — first ``{"type": "hello", "secret"}`` (or ``"role":
  "researcher"`` with the login cookie), then ``move`` (the keys as a velocity) and ``ping``;
  the server sends ``welcome``, ``lobby``, ``trial_start``, ``frame`` (10 per second),
  ``trial_end``, ``pong`` and ``error``.

Researchers (login cookie; CSRF header on POST):

- ``GET /dashboard/interaction`` — the researcher page (``static/interaction/admin.html``);
- ``GET|POST /api/admin/interaction/sessions`` — list, create (conditions in the next
  Latin-square row's order);
- ``GET|DELETE /api/admin/interaction/sessions/{code}`` — seats, trials, recording
  completeness, timing, who is connected; delete it with everything recorded (409 while a trial
  runs);
- ``POST /api/admin/interaction/sessions/{code}/trials/{number}/start[?free_seats=true]``,
  ``.../stop``;
- ``GET /api/admin/interaction/sessions/{code}/trials/{number}/tracks.csv`` — the recording as
  ``time,id,x,y,held`` (the form ``socnav bench lab-study --tracks`` reads);
- ``POST /api/admin/interaction/analysis`` — the analysis of §6.3 over recorded trials, in a
  worker process: ``{"job"}``; ``GET /api/admin/interaction/analysis/{job}`` its state and
  result.
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Annotated, Any, Optional

from fastapi import APIRouter, Depends, Header, HTTPException, Request, WebSocket, status
from fastapi.responses import FileResponse, HTMLResponse, Response

from server.api.deps import DatabaseDep, ReadDbDep, ResearcherDep, DbDep
from server.api.methods import AllowAllMethodsRoute
from server.interaction import records, store
from server.interaction.design import LIMITS, ConditionError, resolve_conditions
from server.interaction.admission import admit, refuse_full
from server.interaction.conversation import converse
from server.interaction.manager import InteractionManager, TrialRefused
from server.interaction.schemas import AnalysisBody, AnswersBody, JoinBody, SessionCreate
from server.interaction.services import analysis_jobs_of, lifespan, manager_of
from server.ratelimit import same_origin

router = APIRouter(tags=["interaction"], lifespan=lifespan, route_class=AllowAllMethodsRoute)

SECRET_HEADER = "X-Seat-Secret"
_MISSING = """<!doctype html><html lang="en"><meta charset="utf-8"><title>Not found</title>
<body><h1>Not found</h1><p>The interaction page is not available on this server.</p></body></html>"""


def get_manager(request: Request) -> InteractionManager:
    return manager_of(request.app)


ManagerDep = Annotated[InteractionManager, Depends(get_manager)]


def _page(request: Request, name: str) -> Any:
    path = Path(request.app.state.settings.static_dir) / "interaction" / name
    if path.is_file():
        return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})
    return HTMLResponse(_MISSING, status_code=404)


@router.get("/interaction/{code}", include_in_schema=False)
def participant_page(code: str, request: Request) -> Any:
    return _page(request, "index.html")


@router.get("/dashboard/interaction", include_in_schema=False)
def researcher_page(request: Request) -> Any:
    return _page(request, "admin.html")


# ------------------------------------------------------------------------------ participants

_CODE_ANSWERS: dict[int | str, dict[str, Any]] = {
    404: {"description": "no interaction session has this code"}}


@router.get("/api/interaction/{code}", responses=_CODE_ANSWERS)
def session_info(code: str, db: ReadDbDep) -> dict[str, Any]:
    """What the participant page shows before joining (no condition names)."""
    return store.public_info(db, code)


_BAD_JSON: dict[int | str, dict[str, Any]] = {400: {"description": "the body is not parsable JSON"}}


@router.post("/api/interaction/{code}/join", responses={
    **_CODE_ANSWERS, **_BAD_JSON, 409: {"description": "the session is closed or every seat is taken"}})
async def join_session(code: str, body: JoinBody, request: Request,
                       manager: ManagerDep) -> dict[str, Any]:
    """Take the lowest free seat (after consenting): the seat, its helmet and the resume
    secret that opens it again from any browser (the rejoin link)."""
    db = request.app.state.database

    def take() -> store.SeatGrant:
        with db.session() as session:
            return store.join(session, code)

    grant = await asyncio.get_running_loop().run_in_executor(None, take)
    manager.note_joined(code, grant.seat)
    return {"seat": grant.seat, "helmet": grant.helmet, "secret": grant.secret}


@router.post("/api/interaction/{code}/answers", responses={
    **_CODE_ANSWERS, **_BAD_JSON, 401: {"description": "no seat has this X-Seat-Secret in this session"},
    409: {"description": "the trial has not ended"},
    422: {"description": "an unknown item or a rating outside 1-5"}})
def post_answers(code: str, body: AnswersBody, db: DbDep,
                 x_seat_secret: Annotated[Optional[str], Header(max_length=128)] = None
                 ) -> dict[str, Any]:
    """The seat's ratings of one trial, stored once: items stored before are kept as they were
    (``already``), so a retry or a reload never duplicates an answer."""
    seat = store.seat_by_secret(db, code, x_seat_secret)
    if seat is None:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                            "this page's seat secret does not open a seat of this session")
    return store.store_answers(db, seat, body.trial, body.ratings)


# ------------------------------------------------------------------------------ websocket


@router.websocket("/api/interaction/{code}/ws")
async def interaction_socket(websocket: WebSocket, code: str) -> None:
    """A participant's seat or a researcher's view of one session (see the module docstring)."""
    if not same_origin(websocket):
        await websocket.close(code=1008, reason="cross-origin connections are refused")
        return
    manager = manager_of(websocket.app)
    admitted = await admit(websocket, code, manager)
    if admitted is None:
        return
    live, role, seat = admitted
    if role != "participant" and len(live.researchers) >= LIMITS.max_researcher_sockets:
        await refuse_full(websocket, "too many researcher pages watch this session")
        return
    await converse(websocket, manager, live, role, seat)


# ------------------------------------------------------------------------------ researchers

_RESEARCHER_ANSWERS: dict[int | str, dict[str, Any]] = {
    401: {"description": "login required (the socnav_session cookie)"},
    403: {"description": "a state-changing request without the session's X-CSRF-Token"}}


@router.get("/api/admin/interaction/sessions", responses=_RESEARCHER_ANSWERS)
def list_interaction_sessions(researcher: ResearcherDep, db: ReadDbDep,
                              manager: ManagerDep) -> dict[str, Any]:
    """Every interaction session, newest first; how many trials run on the server now."""
    return {"sessions": store.list_sessions(db), "live": manager.live_count(),
            "max_live": LIMITS.max_live}


@router.post("/api/admin/interaction/sessions", status_code=201, responses={
    **_RESEARCHER_ANSWERS, **_BAD_JSON, 409: {"description": "the server keeps no more sessions"},
    422: {"description": "a bad field (the message names it)"}})
def create_interaction_session(body: SessionCreate, researcher: ResearcherDep,
                               db: DbDep) -> dict[str, Any]:
    """A new session; its conditions in the next Latin-square row's order."""
    try:
        conditions = resolve_conditions(body.conditions)
    except ConditionError as error:
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, str(error)) from None
    row = store.create_session(db, title=body.title, seats=body.seats,
                               trial_seconds=body.trial_seconds, conditions=conditions,
                               created_by=researcher.username)
    return store.session_detail(db, row.code)


@router.get("/api/admin/interaction/sessions/{code}",
            responses={**_RESEARCHER_ANSWERS, **_CODE_ANSWERS})
def interaction_session_detail(code: str, researcher: ResearcherDep, db: ReadDbDep,
                               manager: ManagerDep) -> dict[str, Any]:
    """Seats, trials (condition, state, recording completeness, step timing, questionnaires
    answered) and who is connected now."""
    detail = store.session_detail(db, code)
    live = manager.sessions.get(code)
    detail["connected"] = sorted(live.sockets) if live else []
    detail["running"] = live.running.number if live and live.running else None
    return detail


@router.delete("/api/admin/interaction/sessions/{code}", responses={
    **_RESEARCHER_ANSWERS, **_CODE_ANSWERS, 409: {"description": "a trial of it is running"}})
async def delete_interaction_session(code: str, request: Request, researcher: ResearcherDep,
                                     manager: ManagerDep) -> dict[str, Any]:
    """Delete a session: its seats, trials, recordings and answers (its pages are closed)."""
    try:
        await manager.forget(code)
    except TrialRefused as error:
        raise HTTPException(error.status, str(error)) from None
    db = request.app.state.database

    def remove() -> int:
        with db.session() as session:
            return store.delete_session(session, code)

    states = await asyncio.get_running_loop().run_in_executor(None, remove)
    return {"deleted": code, "states": states}


@router.post("/api/admin/interaction/sessions/{code}/trials/{number}/start", responses={
    **_RESEARCHER_ANSWERS, **_CODE_ANSWERS,
    409: {"description": "a trial runs, seats are free, or the trial ran to its end"},
    503: {"description": "the server runs as many interaction trials as it may"}})
async def start_interaction_trial(code: str, number: int, researcher: ResearcherDep,
                                  manager: ManagerDep, free_seats: bool = False
                                  ) -> dict[str, Any]:
    """Start a trial (a stopped one runs again from the start, its recording replaced);
    ``free_seats=true`` starts it with seats nobody took, their discs held still (marked)."""
    if not 1 <= number <= LIMITS.max_conditions:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"this session has no trial {number}")
    try:
        return await manager.start_trial(code, number, free_seats=free_seats)
    except TrialRefused as error:
        raise HTTPException(error.status, str(error)) from None


@router.post("/api/admin/interaction/sessions/{code}/stop", responses={
    **_RESEARCHER_ANSWERS, 409: {"description": "no trial of this session runs"}})
async def stop_interaction_trial(code: str, researcher: ResearcherDep,
                                 manager: ManagerDep) -> dict[str, Any]:
    """Stop the running trial; its recording so far is kept (status ``stopped``)."""
    try:
        return await manager.stop_trial(code)
    except TrialRefused as error:
        raise HTTPException(error.status, str(error)) from None


@router.get("/api/admin/interaction/sessions/{code}/trials/{number}/tracks.csv",
            response_class=Response,
            responses={200: {"description": "the recording", "content": {"text/csv": {}}},
                       **_RESEARCHER_ANSWERS, **_CODE_ANSWERS})
def trial_tracks_csv(code: str, number: int, researcher: ResearcherDep,
                     db: ReadDbDep) -> Response:
    """The trial's recording as ``time,id,x,y,held`` (id 0 the robot, k seat k)."""
    row = store.get_session(db, code)
    trial = store.get_trial(db, row.id, number)
    return Response(records.tracks_csv(db, row, trial), media_type="text/csv", headers={
        "Content-Disposition": f'attachment; filename="interaction-{code}-trial{number}.csv"',
        "Cache-Control": "no-store"})


# ------------------------------------------------------------------------------ analysis

@router.post("/api/admin/interaction/analysis", status_code=202,
             responses={**_RESEARCHER_ANSWERS, **_BAD_JSON})
def start_analysis(body: AnalysisBody, request: Request, researcher: ResearcherDep,
                   database: DatabaseDep) -> dict[str, Any]:
    """Run the analysis of §6.3 (Tables 6.1-6.4, expected means with 95 % CIs) over the
    recorded trials of ``codes`` (default every session) in a worker process."""
    url = database.url.render_as_string(hide_password=False)
    return analysis_jobs_of(request.app).submit(url, body.codes, body.include_stopped)


@router.get("/api/admin/interaction/analysis/{job}", responses={
    **_RESEARCHER_ANSWERS, 404: {"description": "no such analysis job (jobs are kept a while)"}})
def analysis_job(job: int, request: Request, researcher: ResearcherDep) -> dict[str, Any]:
    """An analysis job: ``running``, ``failed`` (with the error) or ``done`` (with the
    result)."""
    view = analysis_jobs_of(request.app).view(job)
    if view is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "no such analysis job")
    return view
