"""Domain refusals: what a request may not do in the current state, and the HTTP status it gets.

The persistence functions (:mod:`server.crud`) and services (:mod:`server.study_build`) raise
these; the routes let them through, and the one exception handler of the app
(:func:`refusal_response`, registered by :func:`server.app.create_app`) answers
``{"detail": message}`` with the class's :attr:`~Refused.status_code` — the same body FastAPI
gives an ``HTTPException``.

The general kinds carry the status (:class:`NotFound` 404, :class:`Forbidden` 403,
:class:`Conflict` 409, :class:`Unprocessable` 422); the participant side names its cases
(:class:`StudyClosed`, :class:`AlreadyCompleted`, :class:`AnswerConflict`,
:class:`NotNextTrial`, :class:`InvalidTrial`) so that callers outside HTTP (tests, the
bot's checks) can tell them apart.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Refused", "NotFound", "Forbidden", "Conflict", "Unprocessable", "StudyClosed",
           "AlreadyCompleted", "AnswerConflict", "NotNextTrial", "InvalidTrial",
           "refusal_response"]


class Refused(Exception):
    """The request is well-formed but not allowed in the current state.

    ``str(error)`` is the message the client sees (``{"detail": message}``).
    """

    #: The HTTP status of the answer.
    status_code: int = 400


class NotFound(Refused):
    """No such study (or stimulus, or trial)."""

    status_code = 404


class Forbidden(Refused):
    """The current state forbids it (e.g. a closed study)."""

    status_code = 403


class Conflict(Refused):
    """It contradicts what is stored (a slug taken, a trial already answered...)."""

    status_code = 409


class Unprocessable(Refused):
    """The values are valid on their own but not for this resource (e.g. a trial out of range)."""

    status_code = 422


class StudyClosed(Forbidden):
    """The study is closed to new participants (or has no stimuli)."""


class AlreadyCompleted(Conflict):
    """This PROLIFIC_PID has already completed the study."""


class AnswerConflict(Conflict):
    """The answer contradicts what is stored (trial already answered, id reused, out of order)."""


class NotNextTrial(Conflict):
    """The trial is not the participant's next unanswered one (presentations are taken for it only)."""


class InvalidTrial(Unprocessable):
    """The trial index is not one of the participant's trials."""


async def refusal_response(request: Any, error: Exception) -> Any:
    """The app's exception handler for :class:`Refused`: ``{"detail": str(error)}``, its status."""
    from fastapi.responses import JSONResponse

    status_code = getattr(error, "status_code", Refused.status_code)
    return JSONResponse({"detail": str(error)}, status_code=status_code)
