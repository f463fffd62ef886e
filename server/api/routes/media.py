"""Stimulus videos, served only from ``Settings.stimuli_dir`` (with HTTP Range requests)."""

from __future__ import annotations

import re
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse

from server.api.methods import AllowAllMethodsRoute
from server.errors import NotFound

router = APIRouter(tags=["media"], route_class=AllowAllMethodsRoute)

#: Stimulus files are content-addressed: ``<sha256 hex>.mp4``. Nothing else is served.
STIMULUS_NAME = re.compile(r"^[0-9a-f]{64}\.mp4$")


def stimulus_path(stimuli_dir: Path, name: str) -> Path | None:
    """The file for ``name`` inside ``stimuli_dir``, or ``None`` if the name is not allowed or
    the file does not exist (symbolic links that lead outside the folder are refused too)."""
    if not STIMULUS_NAME.fullmatch(name):
        return None
    root = stimuli_dir.resolve()
    path = (root / name).resolve()
    if path.parent != root or not path.is_file():
        return None
    return path


@router.get("/media/stimuli/{name}", response_class=FileResponse, responses={
    200: {"description": "the video (Range requests: 206)",
          "content": {"video/mp4": {"schema": {"type": "string", "format": "binary"}}}},
    206: {"description": "the requested byte range",
          "content": {"video/mp4": {"schema": {"type": "string", "format": "binary"}}}},
    404: {"description": "no such stimulus video"},
    416: {"description": "the requested range is not satisfiable"}})
@router.head("/media/stimuli/{name}", response_class=FileResponse, include_in_schema=False)
async def stimulus_video(name: str, request: Request) -> FileResponse:
    """A stimulus video; immutable (its name is its hash), so browsers may cache it for good."""
    path = stimulus_path(request.app.state.settings.stimuli_dir, name)
    if path is None:
        raise NotFound("no such stimulus video")
    return FileResponse(path, media_type="video/mp4",
                        headers={"Cache-Control": "public, max-age=31536000, immutable"})
