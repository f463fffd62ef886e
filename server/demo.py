"""The demo study, and synthetic studies for tests and benchmarks.

:func:`ensure_demo_study` creates the study ``demo`` on first run: it designs 15 stimuli (thesis
§5.3.2: Complexity Index spread over 1.585-4.250, 6-16 s videos) and one practice trial with
:mod:`studies.legibility.stimuli`, renders them with :mod:`studies.legibility.render` (with a
progress bar), copies each video into ``Settings.stimuli_dir`` as ``<sha256>.mp4`` and inserts the
rows. It is idempotent: an existing study is left as it is.

:func:`create_synthetic_study` makes a study whose "videos" are a few random bytes (not
playable): enough for the HTTP flow, the bot, the tests and ``socnav bench server``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from planners.errors import SocnavError
from server import crud
from server.db import Database, upgrade
from server.models import Stimulus, Study
from server.schemas import StimulusCreate
from server.settings import Settings

DEMO_TITLE = "Which way will they pass?"
DEMO_INSTRUCTIONS = (
    "You will watch short top-view videos of five agents crossing a circular room. In each "
    "video, watch the RED agent and the BLUE agent and predict, as fast as you can, on which "
    "side of the red agent the blue agent will pass: press Left or Right (or the arrow keys). "
    "Quick correct answers earn more points; wrong answers, and answers after the video "
    "ends, cost points. The first video is a practice round and does not count.")
#: Shown after the last answer of the demo study (a real study sets its own).
DEMO_COMPLETION_CODE = "DEMO-THANKS"


class DemoStudyError(SocnavError):
    """The demo study could not be made (stimulus design or rendering failed)."""


@dataclass(frozen=True)
class StudyInfo:
    """What :func:`ensure_demo_study` / :func:`create_synthetic_study` made or found."""

    slug: str
    created: bool
    trial_count: int
    practice: bool
    missing_files: tuple[str, ...] = ()


def _study_info(database: Database, settings_or_dir: Any, slug: str, created: bool) -> Optional[StudyInfo]:
    stimuli_dir = Path(getattr(settings_or_dir, "stimuli_dir", settings_or_dir))
    with database.read_session() as session:
        study = session.execute(select(Study).where(Study.slug == slug)).scalar_one_or_none()
        if study is None:
            return None
        rows = session.execute(select(Stimulus.file_name, Stimulus.is_practice)
                               .where(Stimulus.study_id == study.id)).all()
    missing = tuple(name for name, _ in rows if not (stimuli_dir / name).is_file())
    return StudyInfo(slug=slug, created=created, trial_count=sum(1 for _, p in rows if not p),
                     practice=any(p for _, p in rows), missing_files=missing)


def file_sha256(path: Path) -> str:
    """The SHA-256 hex digest of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def install_video(source: Path, stimuli_dir: Path) -> tuple[str, str]:
    """Copy (hard-link when possible) a video into ``stimuli_dir`` as ``<sha256>.mp4``.

    Returns ``(sha256, file_name)``; an identical file already there is kept.
    """
    sha = file_sha256(source)
    name = f"{sha}.mp4"
    target = stimuli_dir / name
    stimuli_dir.mkdir(parents=True, exist_ok=True)
    if not target.is_file():
        partial = target.with_suffix(".part")
        try:
            os.link(source, partial)
        except OSError:
            shutil.copyfile(source, partial)
        os.replace(partial, target)
    return sha, name


def _attr(obj: Any, *names: str, default: Any = None) -> Any:
    for name in names:
        if isinstance(obj, Mapping) and name in obj:
            return obj[name]
        if hasattr(obj, name):
            return getattr(obj, name)
    return default


def _video_for(rendered: Any, stimulus: Any, index: int) -> Path:
    """Find the rendered file of ``stimulus`` in whatever ``render_stimulus_set`` returned."""
    key = _attr(stimulus, "id", "key")
    item = None
    if isinstance(rendered, Mapping):
        item = rendered.get(key)
    elif isinstance(rendered, Sequence):
        for candidate in rendered:
            if _attr(candidate, "id", "key", "stimulus_id") == key or \
                    _attr(_attr(candidate, "stimulus"), "id", "key") == key:
                item = candidate
                break
        if item is None and index < len(rendered):
            item = rendered[index]
    if item is None:
        raise DemoStudyError(f"the renderer returned no video for stimulus {key!r}")
    path = item if isinstance(item, (str, Path)) else _attr(item, "path", "file", "video_path")
    if path is None or not Path(path).is_file():
        raise DemoStudyError(f"the rendered video of {key!r} is missing ({path})")
    return Path(path)


def _stimulus_row(stimulus: Any, position: int, sha: str, name: str, *, practice: bool) -> StimulusCreate:
    known = {"id", "key", "seed", "planner", "complexity", "red", "blue", "truth",
             "passing_time_s", "duration_s", "practice", "episode"}
    meta: dict[str, Any] = {}
    to_dict = getattr(stimulus, "to_dict", None)
    if callable(to_dict):
        meta = {k: v for k, v in to_dict().items() if k not in known}
    return StimulusCreate(
        key=str(_attr(stimulus, "id", "key")), position=position, seed=_attr(stimulus, "seed"),
        planner=str(_attr(stimulus, "planner", default="")),
        complexity=float(_attr(stimulus, "complexity")), red=int(_attr(stimulus, "red")),
        blue=int(_attr(stimulus, "blue")), truth=str(_attr(stimulus, "truth")),
        passing_time_s=float(_attr(stimulus, "passing_time_s")),
        duration_s=float(_attr(stimulus, "duration_s")), file_sha256=sha, file_name=name,
        is_practice=practice, meta=meta or None)


def ensure_demo_study(settings: Settings, *, progress: bool = True,
                      database: Optional[Database] = None, slug: Optional[str] = None) -> StudyInfo:
    """Create the demo study if it does not exist yet (design, render, insert); idempotent.

    Args:
        settings: where the database and ``stimuli_dir`` are; ``demo_stimulus_count`` and
            ``demo_stimulus_seed`` choose the stimulus set.
        progress: show progress while designing and rendering (on stderr).
        database: an open :class:`Database` (default: one made from ``settings``, upgraded).
        slug: the study's slug (default ``settings.demo_slug``).

    Raises:
        DemoStudyError: the stimuli could not be designed or rendered.
    """
    slug = slug or settings.demo_slug
    own = database is None
    if database is None:
        settings.ensure_dirs()
        database = Database.from_settings(settings)
        upgrade(database)
    try:
        existing = _study_info(database, settings, slug, created=False)
        if existing is not None:
            return existing
        try:
            from studies.legibility.render import render_stimulus_set
            from studies.legibility.stimuli import design_stimulus_set, practice_stimulus
        except ImportError as error:  # pragma: no cover - depends on the studies package
            raise DemoStudyError(f"the legibility study modules are not available: {error}") from error
        if progress:
            print(f"designing the demo stimuli ({settings.demo_stimulus_count} + 1 practice, "
                  f"seed {settings.demo_stimulus_seed})...", file=sys.stderr, flush=True)
        try:
            designed = design_stimulus_set(count=settings.demo_stimulus_count,
                                           seed=settings.demo_stimulus_seed, strict=False)
            practice = practice_stimulus(seed=settings.demo_stimulus_seed)
        except SocnavError as error:
            raise DemoStudyError(f"designing the demo stimuli failed: {error}") from error
        stimuli = list(getattr(designed, "stimuli", designed))
        if getattr(designed, "covered", True) is False and progress:
            print("warning: the demo stimuli do not cover the thesis' complexity range "
                  f"(max error {getattr(designed, 'max_error', float('nan')):.3f})",
                  file=sys.stderr)
        everything = [practice] + stimuli
        render_dir = settings.data_dir / "renders"
        rendered = render_stimulus_set(everything, render_dir, progress=progress)
        rows = []
        for index, stimulus in enumerate(everything):
            sha, name = install_video(_video_for(rendered, stimulus, index), settings.stimuli_dir)
            rows.append(_stimulus_row(stimulus, index, sha, name, practice=index == 0))
        with database.session() as session:
            try:
                crud.create_study(session, slug=slug, title=DEMO_TITLE,
                                  completion_code=DEMO_COMPLETION_CODE,
                                  instructions=DEMO_INSTRUCTIONS,
                                  stimulus_seed=settings.demo_stimulus_seed, stimuli=rows)
            except IntegrityError:  # another process made it meanwhile
                session.rollback()
                return _study_info(database, settings, slug, created=False)  # type: ignore[return-value]
        return _study_info(database, settings, slug, created=True)  # type: ignore[return-value]
    finally:
        if own:
            database.dispose()


def synthetic_stimuli(stimuli_dir: Path, *, count: int = 15, seed: int = 0,
                      practice: bool = True, duration_range: tuple[float, float] = (6.3, 15.7),
                      complexity_range: tuple[float, float] = (1.585, 4.25)) -> list[StimulusCreate]:
    """``count`` (+1 practice) fake stimuli whose files are 64 random bytes in ``stimuli_dir``.

    Complexities are evenly spaced over ``complexity_range``; durations, passing times and
    truths are drawn from ``np.random.default_rng(seed)``.
    """
    rng = np.random.default_rng(seed)
    stimuli_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    total = count + (1 if practice else 0)
    complexities = np.linspace(*complexity_range, count) if count > 1 else np.array([complexity_range[0]])
    for position in range(total):
        is_practice = practice and position == 0
        data = rng.bytes(64)
        sha = hashlib.sha256(data).hexdigest()
        (stimuli_dir / f"{sha}.mp4").write_bytes(data)
        duration = float(rng.uniform(*duration_range))
        complexity = 1.0 if is_practice else float(complexities[position - (1 if practice else 0)])
        rows.append(StimulusCreate(
            key=f"synthetic-{seed}-{position}" + ("-practice" if is_practice else ""),
            position=position, seed=int(rng.integers(0, 2**31)), planner="synthetic",
            complexity=complexity, red=0, blue=1, truth=str(rng.choice(["left", "right"])),
            passing_time_s=round(duration * float(rng.uniform(0.3, 0.8)), 3),
            duration_s=round(duration, 3), file_sha256=sha, file_name=f"{sha}.mp4",
            is_practice=is_practice))
    return rows


def create_synthetic_study(database: Database, stimuli_dir: Path, *, slug: str = "synthetic",
                           count: int = 15, seed: int = 0, practice: bool = True,
                           title: str = "Synthetic study", completion_code: str = "SYNTH-CODE",
                           redirect_url: Optional[str] = None, status: str = "open") -> StudyInfo:
    """Insert a study of :func:`synthetic_stimuli` (an existing slug is left as is)."""
    existing = _study_info(database, stimuli_dir, slug, created=False)
    if existing is not None:
        return existing
    rows = synthetic_stimuli(Path(stimuli_dir), count=count, seed=seed, practice=practice)
    with database.session() as session:
        crud.create_study(session, slug=slug, title=title, completion_code=completion_code,
                          redirect_url=redirect_url, instructions="Synthetic stimuli.",
                          stimulus_seed=seed, stimuli=rows, status=status)
    return _study_info(database, stimuli_dir, slug, created=True)  # type: ignore[return-value]


def stimulus_table(database: Database, slug: str) -> dict[str, dict[str, Any]]:
    """``file_name -> {truth, passing_time_s, duration_s, complexity, key}`` of a study's stimuli.

    What a synthetic participant needs to play the observer (the HTTP API never reveals truth).
    """
    with database.read_session() as session:
        rows = session.execute(
            select(Stimulus.file_name, Stimulus.truth, Stimulus.passing_time_s, Stimulus.duration_s,
                   Stimulus.complexity, Stimulus.key)
            .join(Study, Study.id == Stimulus.study_id).where(Study.slug == slug)).all()
    return {row.file_name: {"truth": row.truth, "passing_time_s": row.passing_time_s,
                            "duration_s": row.duration_s, "complexity": row.complexity,
                            "key": row.key, "id": row.key} for row in rows}

