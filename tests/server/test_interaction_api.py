"""The interaction session's routes and websocket (server.api.routes.interaction): researcher
auth, the Latin square across sessions, seats, the live trial over websockets with a dropped
seat, the recording's completeness, answers stored once, bounded input."""

from __future__ import annotations

import json
import time
from typing import Any

import pytest

from server import auth
from tests.server.researcher_helpers import PASSWORD, USER

pytestmark = pytest.mark.usefixtures("fast_hasher")  # researchers log in throughout


def _create(admin: Any, **body: Any) -> dict[str, Any]:
    response = admin.post("/api/admin/interaction/sessions", json={"trial_seconds": 2.0, **body})
    assert response.status_code == 201, response.text
    return response.json()


def _join(client: Any, code: str) -> dict[str, Any]:
    response = client.post(f"/api/interaction/{code}/join", json={"consent": True})
    assert response.status_code == 200, response.text
    return response.json()


def _until(ws: Any, kind: str, limit: int = 400) -> dict[str, Any]:
    for _ in range(limit):
        message = json.loads(ws.receive_text())
        if message["type"] == kind:
            return message
    raise AssertionError(f"no {kind} message in {limit}")


def test_researcher_routes_need_login_and_csrf(client: Any, admin: Any) -> None:
    token = admin.headers.pop(auth.CSRF_HEADER)
    assert admin.post("/api/admin/interaction/sessions", json={}).status_code == 403
    admin.headers[auth.CSRF_HEADER] = token
    admin.cookies.clear()
    assert admin.get("/api/admin/interaction/sessions").status_code == 401


@pytest.mark.slow
def test_sessions_follow_the_latin_square_and_inputs_are_bounded(admin: Any) -> None:
    orders = [_create(admin)["order"] for _ in range(3)]
    assert orders == [["OR", "SM", "TE"], ["SM", "TE", "OR"], ["TE", "OR", "SM"]]
    assert admin.post("/api/admin/interaction/sessions", json={"seats": 6}).status_code == 422
    assert admin.post("/api/admin/interaction/sessions",
                      json={"trial_seconds": 0.5}).status_code == 422
    bad = admin.post("/api/admin/interaction/sessions", json={"conditions": ["nosuch"]})
    assert bad.status_code == 422 and "nosuch" in str(bad.json()["detail"])
    assert admin.post("/api/admin/interaction/sessions",
                      json={"conditions": ["sm", "sm"]}).status_code == 422
    custom = _create(admin, conditions=["sf", "sm"], seats=2)
    assert sorted(custom["order"]) == ["SF", "SM"] and custom["seats"] == 2


def test_seats_fill_and_refuse_beyond(client: Any, admin: Any) -> None:
    code = _create(admin, seats=2)["code"]
    assert client.post(f"/api/interaction/{code}/join", json={"consent": False}).status_code == 422
    seats = [_join(client, code)["seat"] for _ in range(2)]
    assert seats == [1, 2]
    full = client.post(f"/api/interaction/{code}/join", json={"consent": True})
    assert full.status_code == 409 and "taken" in full.json()["detail"]
    assert client.get(f"/api/interaction/{code}").json()["filled"] == 2
    assert client.get("/api/interaction/nosuchcode").status_code == 404


@pytest.mark.slow
def test_a_trial_over_websockets_records_every_step_with_a_dropped_seat_held(
        client: Any, admin: Any, database: Any) -> None:
    code = _create(admin, seats=3, trial_seconds=2.0)["code"]
    grants = [_join(client, code) for _ in range(3)]
    url = f"/api/interaction/{code}/ws"
    with client.websocket_connect(url) as a, client.websocket_connect(url) as b:
        a.send_text(json.dumps({"type": "hello", "secret": grants[0]["secret"]}))
        assert _until(a, "welcome")["seat"] == 1
        b.send_text(json.dumps({"type": "hello", "secret": grants[1]["secret"]}))
        assert _until(b, "welcome")["seat"] == 2
        # seat 3 never connects: its disc is held for the whole trial
        start = admin.post(f"/api/admin/interaction/sessions/{code}/trials/1/start")
        assert start.status_code == 200, start.text
        assert admin.post(f"/api/admin/interaction/sessions/{code}/trials/1/start").status_code == 409
        _until(a, "trial_start")
        a.send_text(json.dumps({"type": "move", "vx": 0.5, "vy": 0.0, "seq": 7}))
        a.send_text("{not json")
        assert "JSON" in _until(a, "error")["message"]
        a.send_bytes(b"\x00\x01")
        assert "JSON text" in _until(a, "error")["message"]
        a.send_text(json.dumps({"type": "move", "vx": 0.5, "vy": 0.0, "seq": 7, "pad": "x" * 600}))
        assert "512 bytes" in _until(a, "error")["message"]
        acked = False
        for _ in range(60):
            frame = _until(a, "frame")
            if frame["acks"][1] == 7:
                acked = True
                break
        assert acked, "the seat's command was never applied"
        assert frame["held"] == [False, False, False, True]
        b.close()  # seat 2 drops mid-trial
        end = _until(a, "trial_end")
        assert end["status"] == "done"
    detail = admin.get(f"/api/admin/interaction/sessions/{code}").json()
    trial = detail["trials"][0]
    rec = trial["recording"]
    assert rec["steps"] == 21 and rec["expected"] == 21 * 4 and rec["stored"] == rec["expected"]
    assert rec["complete"] and rec["missing_steps"] == []
    assert 20 <= rec["held"] < 21 * 2  # seat 3 every step after the first; seat 2 after dropping
    assert trial["timing"]["steps"] == 20 and trial["timing"]["rows_unwritten"] == 0
    csv = admin.get(f"/api/admin/interaction/sessions/{code}/trials/1/tracks.csv")
    lines = csv.text.strip().splitlines()
    assert lines[0] == "time,id,x,y,held" and len(lines) == 1 + 21 * 4
    # Likert answers: stored once, whatever the retries
    head = {"X-Seat-Secret": grants[0]["secret"]}
    body = {"trial": 1, "ratings": {"Safe": 4, "Calm": 2}}
    assert client.post(f"/api/interaction/{code}/answers", json=body, headers=head).json() == \
        {"stored": 2, "already": 0}
    again = client.post(f"/api/interaction/{code}/answers",
                        json={"trial": 1, "ratings": {"Safe": 1, "Calm": 2, "Polite": 5}},
                        headers=head).json()
    assert again == {"stored": 1, "already": 2}
    assert client.post(f"/api/interaction/{code}/answers", json=body,
                       headers={"X-Seat-Secret": "wrong"}).status_code == 401
    early = client.post(f"/api/interaction/{code}/answers", json={**body, "trial": 2}, headers=head)
    assert early.status_code == 409
    unknown = client.post(f"/api/interaction/{code}/answers",
                          json={"trial": 1, "ratings": {"Nice": 3}}, headers=head)
    assert unknown.status_code == 422
    detail = admin.get(f"/api/admin/interaction/sessions/{code}").json()
    assert detail["trials"][0]["questionnaires"] == 1
    gone = admin.delete(f"/api/admin/interaction/sessions/{code}")
    assert gone.json() == {"deleted": code, "states": 21 * 4}
    assert admin.get(f"/api/admin/interaction/sessions/{code}").status_code == 404
    assert client.post(f"/api/interaction/{code}/answers", json=body, headers=head).status_code == 401
    from sqlalchemy import func, select

    from server.interaction.models import InteractionAnswer, InteractionState
    with database.read_session() as db:  # the cascades removed the recording and answers
        assert db.scalar(select(func.count()).select_from(InteractionState)) == 0
        assert db.scalar(select(func.count()).select_from(InteractionAnswer)) == 0


def test_a_wrong_secret_is_refused_and_a_second_page_replaces_the_first(client: Any,
                                                                       admin: Any) -> None:
    code = _create(admin, seats=1)["code"]
    grant = _join(client, code)
    url = f"/api/interaction/{code}/ws"
    with client.websocket_connect(url) as ws:
        ws.send_text(json.dumps({"type": "hello", "secret": "not the secret"}))
        assert _until(ws, "error")["code"] == "refused"
    with client.websocket_connect("/api/interaction/nosuchcode/ws") as ws:
        ws.send_text(json.dumps({"type": "hello", "secret": grant["secret"]}))
        assert "no interaction session has this link" in _until(ws, "error")["message"]
    with client.websocket_connect(url) as first:
        first.send_text(json.dumps({"type": "hello", "secret": grant["secret"]}))
        _until(first, "welcome")
        with client.websocket_connect(url) as second:
            second.send_text(json.dumps({"type": "hello", "secret": grant["secret"]}))
            assert _until(second, "welcome")["seat"] == 1
            assert _until(first, "error")["code"] == "replaced"


@pytest.mark.slow
def test_the_analysis_runs_in_a_worker_over_recorded_trials(admin: Any, database: Any) -> None:
    from tests.server.interaction_records import record_sessions

    codes = record_sessions(database, sessions=4, seconds=5.0)
    job = admin.post("/api/admin/interaction/analysis", json={"codes": codes}).json()
    deadline = time.monotonic() + 60
    while job["state"] == "running" and time.monotonic() < deadline:
        time.sleep(0.3)
        job = admin.get(f"/api/admin/interaction/analysis/{job['job']}").json()
    assert job["state"] == "done", job
    result = job["result"]
    assert result["trials"] == 12 and result["sessions"] == 4 and result["levels"] == ["OR", "SM", "TE"]
    assert {(m["dataset"], m["measure"]) for m in result["models"]} >= {("robot", "a"), ("group", "TC")}
    tc = next(m for m in result["models"] if m["measure"] == "TC")
    assert [m["condition"] for m in tc["means"]] == ["OR", "SM", "TE"]
    assert all(m["low"] <= m["mean"] <= m["high"] for m in tc["means"] if m["mean"] is not None)
    assert result["answers"] > 0 and result["likert"]


@pytest.mark.slow
def test_the_server_stopping_keeps_a_running_trials_recording(app: Any, database: Any) -> None:
    from fastapi.testclient import TestClient

    from server.interaction import store

    with database.transaction() as session:
        auth.create_user(session, USER, PASSWORD)
    with TestClient(app) as client:
        login = client.post("/api/auth/login", json={"username": USER, "password": PASSWORD})
        client.headers[auth.CSRF_HEADER] = login.json()["csrf_token"]
        code = _create(client, seats=1, trial_seconds=60.0)["code"]
        _join(client, code)
        assert client.post(f"/api/admin/interaction/sessions/{code}/trials/1/start").status_code == 200
        live = app.state.interaction.sessions[code]
        deadline = time.monotonic() + 20
        while (live.running is None or live.running.live.step_index < 3) and time.monotonic() < deadline:
            time.sleep(0.01)  # polling a condition: the trial has stepped a few times
        assert live.running is not None and live.running.live.step_index >= 3
    with database.read_session() as db:  # the app's end stopped the trial and stored it
        row = store.get_session(db, code)
        trial = store.trials_of(db, row.id)[0]
        recording = store.completeness(db, trial, agents=2)
    assert trial.status == "stopped" and trial.last_step >= 3
    assert recording["complete"] and recording["stored"] == (trial.last_step + 1) * 2
    assert recording["held"] == trial.last_step  # the seat never connected


@pytest.mark.slow
def test_floods_are_closed_and_live_trials_are_bounded(app: Any, database: Any) -> None:
    from fastapi.testclient import TestClient
    from starlette.websockets import WebSocketDisconnect

    from server.interaction.design import Limits
    from server.interaction.manager import InteractionManager

    app.state.interaction = InteractionManager(database, Limits(max_live=1))
    with database.transaction() as session:
        auth.create_user(session, USER, PASSWORD)
    with TestClient(app) as client:
        login = client.post("/api/auth/login", json={"username": USER, "password": PASSWORD})
        client.headers[auth.CSRF_HEADER] = login.json()["csrf_token"]
        first, second = (_create(client, seats=1, trial_seconds=60.0)["code"] for _ in range(2))
        grant = _join(client, first)
        assert client.post(f"/api/admin/interaction/sessions/{first}/trials/1/start").status_code == 200
        busy = client.post(f"/api/admin/interaction/sessions/{second}/trials/1/start")
        assert busy.status_code == 503 and "running on this server" in busy.json()["detail"]
        with client.websocket_connect(f"/api/interaction/{first}/ws") as ws:
            ws.send_text(json.dumps({"type": "hello", "secret": grant["secret"]}))
            move = json.dumps({"type": "move", "vx": 0.1, "vy": 0.0, "seq": 1})
            for _ in range(400):  # far past the burst of 80
                ws.send_text(move)
            with pytest.raises(WebSocketDisconnect):
                _until(ws, "never", limit=2000)
        stopped = client.post(f"/api/admin/interaction/sessions/{first}/stop").json()
        assert stopped["status"] == "stopped"
        start = f"/api/admin/interaction/sessions/{second}/trials/1/start"
        empty = client.post(start)  # nobody took its seat
        assert empty.status_code == 409 and "seats are taken" in empty.json()["detail"]
        assert client.post(start + "?free_seats=true").status_code == 200


def test_sockets_that_never_say_hello_are_bounded_per_client(client: Any, admin: Any) -> None:
    """Sockets waiting for their hello count toward the server's socket cap, and one client
    may hold only MAX_HELLO_PENDING_PER_CLIENT of them; a hello frees the place."""
    from contextlib import ExitStack

    from server.interaction.admission import MAX_HELLO_PENDING_PER_CLIENT, hello_gate

    code = _create(admin, seats=1)["code"]
    grant = _join(client, code)
    url = f"/api/interaction/{code}/ws"
    gate = hello_gate(client.app)
    with ExitStack() as stack:
        for _ in range(MAX_HELLO_PENDING_PER_CLIENT):
            stack.enter_context(client.websocket_connect(url))  # silent: no hello
        deadline = time.monotonic() + 10
        while gate.pending("testclient") < MAX_HELLO_PENDING_PER_CLIENT and time.monotonic() < deadline:
            time.sleep(0.01)
        assert gate.pending("testclient") == gate.pending() == MAX_HELLO_PENDING_PER_CLIENT
        with client.websocket_connect(url) as refused:
            message = _until(refused, "error")
            assert message["code"] == "full" and "your address" in message["message"]
    deadline = time.monotonic() + 10
    while gate.pending() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert gate.pending() == 0
    with client.websocket_connect(url) as ws:
        ws.send_text(json.dumps({"type": "hello", "secret": grant["secret"]}))
        assert _until(ws, "welcome")["seat"] == 1
        assert gate.pending() == 0


def test_a_trial_left_running_by_a_crash_is_interrupted_at_the_next_start(
        client: Any, admin: Any, database: Any, settings: Any) -> None:
    """A server killed mid-trial leaves it ``running`` in the database. The next start closes
    it as ``interrupted`` with its rows kept; the researcher sees so and can run it again."""
    from fastapi.testclient import TestClient
    from sqlalchemy import select

    from server.app import create_app
    from server.interaction import store
    from server.interaction.models import InteractionState, InteractionTrial

    code = _create(admin, seats=1)["code"]
    with database.session() as session:  # what a kill -9 nine steps into trial 1 leaves
        trial = session.scalars(select(InteractionTrial).where(InteractionTrial.number == 1)).one()
        store.begin_trial(session, trial.id)
        store.insert_states(session, [dict(trial_id=trial.id, step=k, disc=d, x=0.0, y=0.0, vx=0.0,
                                           vy=0.0, station=-1, held=False)
                                      for k in range(10) for d in (0, 1)])
    restarted = create_app(settings)
    try:
        with TestClient(restarted) as again:
            login_again = again.post("/api/auth/login", json={"username": USER, "password": PASSWORD})
            again.headers[auth.CSRF_HEADER] = login_again.json()["csrf_token"]
            state = again.get(f"/api/admin/interaction/sessions/{code}").json()
            first = state["trials"][0]
            assert first["status"] == "interrupted"
            assert first["recording"]["stored"] == 20 and first["recording"]["steps"] == 10
            assert first["recording"]["complete"]
            started = again.post(f"/api/admin/interaction/sessions/{code}/trials/1/start?free_seats=true")
            assert started.status_code == 200, started.text
            again.post(f"/api/admin/interaction/sessions/{code}/stop")
    finally:
        restarted.state.database.dispose()


def _as(client: Any, token: str) -> None:
    """Make ``client`` send the researcher session cookie ``token`` (one cookie jar)."""
    client.cookies.clear()
    client.cookies.set(auth.SESSION_COOKIE, token)


def test_a_viewer_watches_a_teleoperated_trial_but_cannot_drive_the_robot(
        client: Any, admin: Any, app: Any) -> None:
    """A viewer account opens the researcher's socket read-only: it gets the frames, its keys
    are ignored and the TE robot stays held (no driver); the owner's keys drive it. (One
    TestClient for every socket: each TestClient runs the app on its own event loop.)"""
    from fastapi.testclient import TestClient

    made = admin.post("/api/admin/accounts",
                      json={"username": "vera", "password": "viewer password 34", "role": "viewer"})
    assert made.status_code == 201, made.text
    with TestClient(app) as other:
        assert other.post("/api/auth/login", json={"username": "vera", "password":
                                                   "viewer password 34"}).status_code == 200
        viewer_token = other.cookies.get(auth.SESSION_COOKIE)
    owner_token = admin.cookies.get(auth.SESSION_COOKIE)
    code = _create(admin, seats=1, trial_seconds=3.0, conditions=["teleop"])["code"]
    grant = _join(client, code)
    url = f"/api/interaction/{code}/ws"
    with client.websocket_connect(url) as seat:
        seat.send_text(json.dumps({"type": "hello", "secret": grant["secret"]}))
        _until(seat, "welcome")
        _as(client, viewer_token)
        with client.websocket_connect(url) as watch:
            watch.send_text(json.dumps({"type": "hello", "role": "researcher"}))
            assert _until(watch, "welcome")["role"] == "viewer"
            _as(client, owner_token)
            start = admin.post(f"/api/admin/interaction/sessions/{code}/trials/1/start")
            assert start.status_code == 200, start.text
            _until(watch, "trial_start")
            watch.send_text(json.dumps({"type": "move", "vx": 0.5, "vy": 0.0, "seq": 9}))
            frames = [_until(watch, "frame") for _ in range(8)]
            assert all(f["held"][0] for f in frames), "a viewer's page counted as the robot's driver"
            assert all(f["acks"][0] != 9 for f in frames), "a viewer's keys drove the robot"
            with client.websocket_connect(url) as drive:
                drive.send_text(json.dumps({"type": "hello", "role": "researcher"}))
                assert _until(drive, "welcome")["role"] == "researcher"
                for _ in range(20):
                    drive.send_text(json.dumps({"type": "move", "vx": 0.5, "vy": 0.0, "seq": 11}))
                    frame = _until(drive, "frame")
                    if frame["acks"][0] == 11:
                        break
                assert frame["acks"][0] == 11 and not frame["held"][0]
