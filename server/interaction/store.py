"""Persistence of interaction sessions: sessions and their trials, seats (join, resume),
recorded states, Likert answers, and the recording's completeness.

Functions take a :class:`~sqlalchemy.orm.Session` (a write session from
:meth:`server.db.Database.session` when they write; they commit) and return plain values;
what may not be done raises a :class:`server.errors.Refused` subclass (the app answers its
status). Resume secrets are stored only as SHA-256 hex digests.
"""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from sqlalchemy import delete, func, insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server.errors import Conflict, NotFound, Unprocessable
from server.interaction.design import LIMITS, TELEOP, session_conditions
from server.interaction.models import (InteractionAnswer, InteractionSeat, InteractionSession,
                                       InteractionState, InteractionTrial)
from server.models import utcnow
from studies.lab_study.protocol import LIKERT_ITEMS, LIKERT_LABELS, Condition

__all__ = ["SeatGrant", "create_session", "delete_session", "get_session", "list_sessions", "public_info",
           "join", "seat_by_secret", "seats_of", "trials_of", "get_trial", "begin_trial",
           "finish_trial", "insert_states", "completeness", "store_answers", "answered_trials",
           "session_detail", "hash_secret", "states_of"]


def hash_secret(secret: str) -> str:
    """The SHA-256 hex digest a resume secret is stored as."""
    return hashlib.sha256(secret.encode()).hexdigest()


@dataclass(frozen=True)
class SeatGrant:
    """A seat given to a participant: its number (= the agent), helmet and the resume secret
    (shown to the participant once; the database keeps its hash)."""

    seat: int
    helmet: str
    secret: str


# ------------------------------------------------------------------------------ sessions


def create_session(db: Session, *, title: str, seats: int, trial_seconds: float,
                   conditions: Sequence[Condition], created_by: str | None = None
                   ) -> InteractionSession:
    """A new session: its code, its conditions in the order of the next Latin-square row (the
    number of sessions made before it), one pending trial per condition."""
    count = db.scalar(select(func.count()).select_from(InteractionSession)) or 0
    if count >= LIMITS.max_sessions:
        raise Conflict(f"this server keeps at most {LIMITS.max_sessions} interaction sessions")
    ordered = session_conditions(conditions, count)
    row = InteractionSession(code=secrets.token_urlsafe(12), title=title, seats=seats,
                             trial_seconds=float(trial_seconds), dt=LIMITS.dt, order_index=count,
                             conditions=ordered, seed=secrets.randbits(48), status="open",
                             created_by=created_by)
    db.add(row)
    db.flush()
    for number, condition in enumerate(ordered, start=1):
        db.add(InteractionTrial(session_id=row.id, number=number, condition=condition["label"],
                                planner=condition["planner"], params=condition["params"],
                                seed=(row.seed * 31 + number) % (2 ** 62), status="pending"))
    db.commit()
    return row


def delete_session(db: Session, code: str) -> int:
    """Delete a session with its seats, trials, recordings and answers (the database's
    cascades); the number of recorded states deleted.

    Raises:
        NotFound: no session has this code.
    """
    row = get_session(db, code)
    trial_ids = [t.id for t in trials_of(db, row.id)]
    states = (db.scalar(select(func.count()).select_from(InteractionState)
                        .where(InteractionState.trial_id.in_(trial_ids))) or 0) if trial_ids else 0
    db.execute(delete(InteractionSession).where(InteractionSession.id == row.id))
    db.commit()
    return int(states)


def get_session(db: Session, code: str) -> InteractionSession:
    """The session of a join code.

    Raises:
        NotFound: no session has this code.
    """
    row = db.scalar(select(InteractionSession).where(InteractionSession.code == code))
    if row is None:
        raise NotFound("no interaction session has this link; check it with the researcher")
    return row


def list_sessions(db: Session) -> list[dict[str, Any]]:
    """Every session, newest first, with its seats filled and trials run."""
    rows = db.scalars(select(InteractionSession).order_by(InteractionSession.id.desc())).all()
    filled = dict(db.execute(select(InteractionSeat.session_id, func.count())
                             .group_by(InteractionSeat.session_id)).all())
    done = dict(db.execute(select(InteractionTrial.session_id, func.count())
                           .where(InteractionTrial.status == "done")
                           .group_by(InteractionTrial.session_id)).all())
    return [{"code": r.code, "title": r.title, "seats": r.seats, "filled": filled.get(r.id, 0),
             "trials": len(r.conditions), "done": done.get(r.id, 0),
             "order": [c["label"] for c in r.conditions], "order_index": r.order_index,
             "trial_seconds": r.trial_seconds, "status": r.status,
             "created_at": r.created_at.isoformat()} for r in rows]


def public_info(db: Session, code: str) -> dict[str, Any]:
    """What a participant's page may know before joining (no condition names)."""
    row = get_session(db, code)
    filled = db.scalar(select(func.count()).select_from(InteractionSeat)
                       .where(InteractionSeat.session_id == row.id)) or 0
    return {"title": row.title, "seats": row.seats, "filled": filled, "status": row.status,
            "trials": len(row.conditions), "trial_seconds": row.trial_seconds,
            "likert_items": list(LIKERT_ITEMS), "likert_labels": dict(LIKERT_LABELS)}


# ------------------------------------------------------------------------------ seats


def join(db: Session, code: str) -> SeatGrant:
    """The lowest free seat of the session, for a participant who consented.

    Raises:
        NotFound: unknown code. Conflict: the session is closed or every seat is taken.
    """
    row = get_session(db, code)
    if row.status != "open":
        raise Conflict("this session is closed")
    taken = set(db.scalars(select(InteractionSeat.seat)
                           .where(InteractionSeat.session_id == row.id)).all())
    free = [s for s in range(1, row.seats + 1) if s not in taken]
    if not free:
        raise Conflict("every seat of this session is taken; if you had one, open your rejoin "
                       "link")
    secret = secrets.token_urlsafe(24)
    seat = InteractionSeat(session_id=row.id, seat=free[0], helmet=f"H{free[0]}",
                           resume_secret_hash=hash_secret(secret))
    db.add(seat)
    try:
        db.commit()
    except IntegrityError:  # PostgreSQL: someone took the seat at the same time
        db.rollback()
        raise Conflict("that seat was just taken; try again") from None
    return SeatGrant(seat=seat.seat, helmet=seat.helmet, secret=secret)


def seat_by_secret(db: Session, code: str, secret: str | None) -> InteractionSeat | None:
    """The seat a resume secret opens in this session, or ``None``."""
    if not secret or len(secret) > 128:
        return None
    return db.scalar(select(InteractionSeat).join(
        InteractionSession, InteractionSession.id == InteractionSeat.session_id).where(
        InteractionSession.code == code,
        InteractionSeat.resume_secret_hash == hash_secret(secret)))


def seats_of(db: Session, session_id: int) -> list[InteractionSeat]:
    return list(db.scalars(select(InteractionSeat).where(InteractionSeat.session_id == session_id)
                           .order_by(InteractionSeat.seat)).all())


# ------------------------------------------------------------------------------ trials


def trials_of(db: Session, session_id: int) -> list[InteractionTrial]:
    return list(db.scalars(select(InteractionTrial)
                           .where(InteractionTrial.session_id == session_id)
                           .order_by(InteractionTrial.number)).all())


def get_trial(db: Session, session_id: int, number: int) -> InteractionTrial:
    row = db.scalar(select(InteractionTrial).where(InteractionTrial.session_id == session_id,
                                                   InteractionTrial.number == number))
    if row is None:
        raise NotFound(f"this session has no trial {number}")
    return row


def begin_trial(db: Session, trial_id: int) -> None:
    """Mark a trial running; a stopped trial run again loses its earlier recording and
    answers (the researcher restarts it).

    Raises:
        Conflict: the trial ran to its end already, or is running.
    """
    trial = db.get(InteractionTrial, trial_id)
    if trial.status in ("done", "running"):
        raise Conflict(f"trial {trial.number} is {trial.status}")
    db.execute(delete(InteractionState).where(InteractionState.trial_id == trial_id))
    db.execute(delete(InteractionAnswer).where(InteractionAnswer.trial_id == trial_id))
    trial.status, trial.started_at, trial.ended_at, trial.last_step = "running", utcnow(), None, None
    db.commit()


def interrupt_running_trials(db: Session) -> list[dict[str, Any]]:
    """Close every trial left ``running`` by a server that stopped without ending it (a crash,
    a kill -9) as ``interrupted``: its recorded rows are kept, ``last_step`` is the last step
    stored, and it can be run again (which replaces the recording, as for a stopped trial).
    Call at start-up, before any trial runs. Returns ``[{session, trial, last_step}]``."""
    closed = []
    for trial in db.scalars(select(InteractionTrial).where(InteractionTrial.status == "running")):
        last = db.scalar(select(func.max(InteractionState.step))
                         .where(InteractionState.trial_id == trial.id))
        trial.status, trial.ended_at, trial.last_step = "interrupted", utcnow(), last
        code = db.scalar(select(InteractionSession.code)
                         .where(InteractionSession.id == trial.session_id))
        closed.append({"session": code, "trial": trial.number, "last_step": last})
    db.commit()
    return closed


def finish_trial(db: Session, trial_id: int, *, status: str, last_step: int,
                 events: Mapping[str, Any], timing: Mapping[str, Any]) -> None:
    trial = db.get(InteractionTrial, trial_id)
    trial.status, trial.last_step, trial.ended_at = status, last_step, utcnow()
    trial.events, trial.timing = dict(events), dict(timing)
    db.commit()


def insert_states(db: Session, rows: list[dict[str, Any]]) -> int:
    """Insert recorded states (``interaction_state`` parameter dicts) in one transaction."""
    if rows:
        db.execute(insert(InteractionState), rows)
    db.commit()
    return len(rows)


def completeness(db: Session, trial: InteractionTrial, agents: int) -> dict[str, Any]:
    """The recording of one trial against what it should hold: every step ``0..last_step``
    times every agent (``agents`` = seats + the robot); rows stored, held rows, the steps that
    lack an agent (the first ten)."""
    steps = (trial.last_step + 1) if trial.last_step is not None else 0
    stored = db.scalar(select(func.count()).select_from(InteractionState)
                       .where(InteractionState.trial_id == trial.id)) or 0
    held = db.scalar(select(func.count()).select_from(InteractionState)
                     .where(InteractionState.trial_id == trial.id,
                            InteractionState.held.is_(True))) or 0
    short = db.scalars(select(InteractionState.step).where(InteractionState.trial_id == trial.id)
                       .group_by(InteractionState.step)
                       .having(func.count() < agents).order_by(InteractionState.step)
                       .limit(10)).all()
    present = db.scalar(select(func.count(func.distinct(InteractionState.step)))
                        .where(InteractionState.trial_id == trial.id)) or 0
    expected = steps * agents
    return {"steps": steps, "expected": expected, "stored": stored, "held": held,
            "missing_steps": list(short) + ([] if present >= steps else ["(whole steps)"]),
            "complete": steps > 0 and stored == expected and not short}


# ------------------------------------------------------------------------------ answers


def answered_trials(db: Session, seat_id: int) -> set[int]:
    """The trial ids this seat has rated."""
    return set(db.scalars(select(InteractionAnswer.trial_id).distinct()
                          .where(InteractionAnswer.seat_id == seat_id)).all())


def store_answers(db: Session, seat: InteractionSeat, number: int,
                  ratings: Mapping[str, int]) -> dict[str, int]:
    """Store a seat's Likert ratings of trial ``number`` once: items already stored are kept
    as they were (a retry or a reload sends them again).

    Raises:
        NotFound: no such trial. Conflict: the trial has not ended. Unprocessable: an unknown
            item or a rating outside 1-5.
    """
    trial = get_trial(db, seat.session_id, number)
    if trial.status not in ("done", "stopped", "interrupted"):
        raise Conflict(f"trial {number} has not ended yet")
    unknown = sorted(set(ratings) - set(LIKERT_ITEMS))
    if unknown:
        raise Unprocessable(f"unknown questionnaire item(s) {unknown}")
    bad = {k: v for k, v in ratings.items() if not 1 <= int(v) <= 5}
    if bad:
        raise Unprocessable(f"ratings must be 1 to 5, got {bad}")
    have = set(db.scalars(select(InteractionAnswer.item).where(
        InteractionAnswer.seat_id == seat.id, InteractionAnswer.trial_id == trial.id)).all())
    new = [{"seat_id": seat.id, "trial_id": trial.id, "item": item, "rating": int(rating),
            "answered_at": utcnow()} for item, rating in ratings.items() if item not in have]
    try:
        if new:
            db.execute(insert(InteractionAnswer), new)
        db.commit()
    except IntegrityError:  # the same answers arrived twice at once (PostgreSQL)
        db.rollback()
        return {"stored": 0, "already": len(ratings)}
    return {"stored": len(new), "already": len(ratings) - len(new)}


# ------------------------------------------------------------------------------ the researcher


def session_detail(db: Session, code: str) -> dict[str, Any]:
    """A session as the researcher's page shows it: seats, trials with their conditions,
    state, recording completeness, timing and answers."""
    row = get_session(db, code)
    seats = seats_of(db, row.id)
    agents = row.seats + 1
    answers = dict(db.execute(select(InteractionAnswer.trial_id,
                                     func.count(func.distinct(InteractionAnswer.seat_id)))
                              .join(InteractionSeat, InteractionSeat.id == InteractionAnswer.seat_id)
                              .where(InteractionSeat.session_id == row.id)
                              .group_by(InteractionAnswer.trial_id)).all())
    trials = []
    for t in trials_of(db, row.id):
        trials.append({"number": t.number, "condition": t.condition, "planner": t.planner,
                       "teleoperated": t.planner == TELEOP, "status": t.status,
                       "started_at": t.started_at.isoformat() if t.started_at else None,
                       "ended_at": t.ended_at.isoformat() if t.ended_at else None,
                       "recording": completeness(db, t, agents), "timing": t.timing,
                       "gongs": len((t.events or {}).get("gongs", [])),
                       "rule_breaks": sum(v["rule_break"]
                                          for v in (t.events or {}).get("visits", [])),
                       "questionnaires": answers.get(t.id, 0)})
    return {"code": row.code, "title": row.title, "seats": row.seats,
            "trial_seconds": row.trial_seconds, "dt": row.dt, "status": row.status,
            "order_index": row.order_index, "order": [c["label"] for c in row.conditions],
            "filled": [{"seat": s.seat, "helmet": s.helmet,
                        "consented_at": s.consented_at.isoformat()} for s in seats],
            "trials": trials}


def states_of(db: Session, trial_id: int) -> Iterable[tuple]:
    """``(step, disc, x, y, vx, vy, station, held)`` rows of a trial, by step then agent."""
    return db.execute(select(InteractionState.step, InteractionState.disc, InteractionState.x,
                             InteractionState.y, InteractionState.vx, InteractionState.vy,
                             InteractionState.station, InteractionState.held)
                      .where(InteractionState.trial_id == trial_id)
                      .order_by(InteractionState.step, InteractionState.disc)).all()
