"""A study's attention checks (catch trials): made, rendered and stored as stimuli.

:func:`build_catch_rows` simulates and renders ``count`` catch trials
(:func:`studies.legibility.catch.catch_stimulus`: two agents on straight lanes, an
unmistakable passing side), half passing on each side (left first for an even seed), with the
size and frame rate of the study's other videos, and installs the videos in the stimulus
folder; :func:`replace_catch_trials` swaps a (closed) study's catch stimuli for new ones. They
are stored with ``is_catch`` and positions after the designed stimuli.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from server.errors import Conflict
from server.models import Participant, Stimulus, Study, TrialAssignment
from server.schemas import StimulusCreate
from server.stimulus_rows import install_video, stimulus_row

__all__ = ["CatchBuilder", "build_catch_rows", "replace_catch_trials"]

#: ``build(count, first_position, seed, size, fps, settings) -> rows``.
CatchBuilder = Callable[[int, int, int, int, int, Any], list[StimulusCreate]]


def build_catch_rows(count: int, first_position: int, seed: int, size: int, fps: int,
                     settings: Any) -> list[StimulusCreate]:
    """``count`` catch trials as stimulus rows (rendered; about 2 s of CPU each at 720 px)."""
    from studies.legibility.catch import catch_stimulus
    from studies.legibility.render import render_stimulus

    rows = []
    out_dir = Path(settings.data_dir) / "renders"
    for k in range(count):
        side = ("left", "right")[(k + seed) % 2]
        stimulus = catch_stimulus(side, seed=seed + k)
        video = render_stimulus(stimulus, out_dir=out_dir, size=size, fps=fps)
        sha, name = install_video(Path(video.path), Path(settings.stimuli_dir))
        row = stimulus_row(stimulus, first_position + k, sha, name, video=video.to_dict())
        rows.append(row.model_copy(update={"is_catch": True}))
    return rows


def _video_format(session: Session, study: Study) -> tuple[int, int]:
    """``(size, fps)`` of the study's videos (720 px, 30 fps when they do not say)."""
    for meta in session.execute(select(Stimulus.meta).where(Stimulus.study_id == study.id)).scalars():
        video = (meta or {}).get("video") or {}
        if isinstance(video.get("size"), int) and isinstance(video.get("fps"), int):
            return video["size"], video["fps"]
    return 720, 30


def _users(session: Session, old_ids: list[int]) -> list[tuple[int, bool]]:
    return [tuple(row) for row in session.execute(
        select(TrialAssignment.participant_id, Participant.is_preview)
        .join(Participant, Participant.id == TrialAssignment.participant_id)
        .where(TrialAssignment.stimulus_id.in_(old_ids)).distinct()).all()]


def _check_replaceable(session: Session, study: Study) -> list[int]:
    """The ids of the study's catch stimuli, after checking they may go.

    Raises:
        Conflict: the study is open, or participants (other than previews) were given them.
    """
    if study.status == "open":
        raise Conflict("close the study before changing its attention checks (participants "
                       "already enrolled keep theirs; the next opening makes a new version)")
    old_ids = list(session.execute(select(Stimulus.id).where(
        Stimulus.study_id == study.id, Stimulus.is_catch.is_(True))).scalars())
    if old_ids and any(not preview for _, preview in _users(session, old_ids)):
        raise Conflict("participants have been given this study's attention checks; they "
                       "stay part of their record (make a new study to change them)")
    return old_ids


def replace_catch_trials(database: Any, slug: str, count: int, *, settings: Any,
                         build: CatchBuilder = build_catch_rows) -> None:
    """Replace the study's catch stimuli with ``count`` new ones.

    The videos are rendered between two short transactions (a check, then the swap, which
    checks again), so no write lock is held while rendering. Previews that were shown the old
    ones are deleted with them.

    Raises:
        NotFound: no such study. Conflict: the study is open, or participants (other than
        previews) have been assigned the old ones.
    """
    from server.crud import get_study
    from server.errors import NotFound

    with database.read_session() as session:
        study = get_study(session, slug)
        if study is None:
            raise NotFound(f"no study {slug!r}")
        _check_replaceable(session, study)
        last = session.execute(select(Stimulus.position).where(
            Stimulus.study_id == study.id, Stimulus.is_catch.is_(False))
            .order_by(Stimulus.position.desc()).limit(1)).scalar()
        size, fps = _video_format(session, study)
        seed = int(study.stimulus_seed or 0)
    rows = build(count, (last or 0) + 1, seed, size, fps, settings)
    with database.session() as session:
        study = get_study(session, slug)
        if study is None:
            raise NotFound(f"no study {slug!r}")
        old_ids = _check_replaceable(session, study)
        if old_ids:
            previews = [pid for pid, _ in _users(session, old_ids)]
            if previews:
                session.execute(delete(Participant).where(Participant.id.in_(previews)))
            session.execute(delete(Stimulus).where(Stimulus.id.in_(old_ids)))
        session.add_all([Stimulus(study_id=study.id, **row.model_dump()) for row in rows])
        session.commit()
