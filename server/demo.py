"""The demo study, and synthetic studies for tests and benchmarks.

:func:`ensure_demo_study` creates the study ``demo`` on first run: it designs 15 stimuli (thesis
§5.3.2: Complexity Index spread over the whole 1.585-4.250, 6-16 s videos; candidates from
literal SM, SF at 1 and 1.6 m/s and ORCA, the planners balanced over the range as far as the
candidates allow: :data:`DEMO_BALANCE_PLANNERS`) and one practice trial and
renders them (:func:`studies.legibility.pipeline.build_stimulus_videos`, with progress bars),
copies each video into ``Settings.stimuli_dir`` as ``<sha256>.mp4`` and inserts the rows
(:func:`server.stimulus_rows.build_rows`). It is idempotent: an existing study is left as it is.

:func:`create_synthetic_study` makes a study whose "videos" are a few random bytes (not
playable): enough for the HTTP flow, the bot, the tests and ``socnav bench server``.
"""

from __future__ import annotations

import hashlib
import sys
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from planners.errors import SocnavError
from server import crud
from server.db import Database, upgrade
from server.models import Stimulus, Study
from server.schemas import StimulusCreate
from server.settings import Settings
from server.stimulus_rows import build_rows

DEMO_TITLE = "Which way will they pass?"
DEMO_INSTRUCTIONS = (
    "You will watch short top-view videos of five agents crossing a circular room. In each "
    "video, watch the RED agent and the BLUE agent and predict, as fast as you can, on which "
    "side of the red agent the blue agent will pass: press Left or Right (or the arrow keys). "
    "Quick correct answers earn more points; wrong answers, and answers after the video "
    "ends, cost points. The first video is a practice round and does not count.")
#: Shown after the last answer of the demo study (a real study sets its own).
DEMO_COMPLETION_CODE = "DEMO-THANKS"
#: The demo's stimuli balance the planners over the complexity range (the thesis does not say
#: which planner made which video; an unbalanced set confounds planner and complexity).
DEMO_BALANCE_PLANNERS = True


def design_workers() -> int:
    """Processes for simulating stimulus candidates on this machine (its CPUs, at most 8)."""
    import os

    return max(1, min(8, os.cpu_count() or 1))


class DemoStudyError(SocnavError):
    """The demo study could not be made (the stimulus design failed)."""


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


def _demo_rows(settings: Settings, *, progress: bool) -> list[StimulusCreate]:
    """Design and render the demo stimuli (:func:`studies.legibility.pipeline.build_stimulus_videos`,
    best effort) and install them: the rows, practice first."""
    from studies.legibility.pipeline import BuildProgress, build_stimulus_videos, console_progress

    if progress:
        print(f"designing the demo stimuli ({settings.demo_stimulus_count} + 1 practice, "
              f"seed {settings.demo_stimulus_seed})...", file=sys.stderr, flush=True)
    stage = "designing"  # a failure while designing is a DemoStudyError; one while rendering is not
    with console_progress() if progress else nullcontext(None) as show:
        def follow(event: BuildProgress) -> None:
            nonlocal stage
            stage = event.stage
            if show is not None:
                show(event)

        try:
            build = build_stimulus_videos(
                count=settings.demo_stimulus_count, seed=settings.demo_stimulus_seed,
                strict=False, balance_planners=DEMO_BALANCE_PLANNERS, workers=design_workers(),
                out_dir=settings.data_dir / "renders", progress=follow)
        except SocnavError as error:
            if stage != "designing":
                raise
            raise DemoStudyError(f"designing the demo stimuli failed: {error}") from error
    if progress:
        mix = build.design.report()["planner_mix"]
        print(f"demo stimuli: complexity {min(build.design.achieved):.3f}-"
              f"{max(build.design.achieved):.3f} (max error {build.design.max_error:.3f}), "
              f"planners {mix['planners']}; designed in {build.design_seconds:.0f} s, "
              f"rendered in {build.render_seconds:.0f} s", file=sys.stderr)
    if not build.design.covered and progress:
        print("warning: the demo stimuli do not cover the thesis' complexity range "
              f"(max error {build.design.max_error:.3f})", file=sys.stderr)
    return build_rows(build, settings.stimuli_dir, with_video=False)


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
        DemoStudyError: the stimuli could not be designed (a rendering failure, e.g.
            :class:`~studies.legibility.render.RenderError`, is raised as it is).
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
        rows = _demo_rows(settings, progress=progress)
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
