"""Bodies of the interaction routes and the messages of its websocket, validated and bounded
(pydantic; every size and count capped by :data:`~server.interaction.design.LIMITS`)."""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal, Optional

from pydantic import (BaseModel, BeforeValidator, ConfigDict, Field, StringConstraints,
                      ValidationError, field_validator)

from planners.errors import SocnavError
from server.interaction.design import DEFAULT_TRIAL_SECONDS, LIMITS, condition_names
from server.schemas import JsonInt, json_integral
from studies.lab_study.protocol import LIKERT_ITEMS

__all__ = ["SessionCreate", "JoinBody", "AnswersBody", "AnalysisBody", "BadMessage",
           "parse_message", "Hello", "Move", "Ping"]

ConditionName = Literal[condition_names()]  # type: ignore[valid-type]  (the registry's, at import)
Item = Annotated[str, StringConstraints(min_length=1, max_length=32)]
Code = Annotated[str, StringConstraints(min_length=1, max_length=32)]
#: A Likert rating: a strict JSON integer 1..5 (``3.0`` is 3), the bounds kept in the JSON schema
#: (a Field beside :data:`JsonInt` inside a container writes them as unknown ``ge``/``le``).
Rating = Annotated[Annotated[int, Field(strict=True, ge=1, le=5)], BeforeValidator(json_integral)]


class SessionCreate(BaseModel):
    """A new session: ``seats`` participants, one trial per condition (ordered by the next
    Latin-square row), each ``trial_seconds`` long."""

    model_config = ConfigDict(extra="forbid")
    title: Annotated[str, StringConstraints(min_length=1, max_length=200)] = "Lab study session"
    seats: JsonInt = Field(3, strict=True, ge=1, le=LIMITS.max_seats)
    trial_seconds: float = Field(DEFAULT_TRIAL_SECONDS, strict=True, ge=LIMITS.min_trial_s,
                                 le=LIMITS.max_trial_s)
    conditions: Optional[list[ConditionName]] = Field(
        None, min_length=1, max_length=LIMITS.max_conditions,
        json_schema_extra={"uniqueItems": True},
        description="the robot's planner per condition (registered planners, with their "
                    "default parameters, or teleop: the researcher drives it); default orca, "
                    "sm, teleop (labelled OR, SM, TE)")

    @field_validator("conditions")
    @classmethod
    def _once_each(cls, value: Optional[list[str]]) -> Optional[list[str]]:
        if value is not None and len(set(value)) != len(value):
            raise ValueError("each condition once")
        return value


class JoinBody(BaseModel):
    """A participant takes a seat: only after consenting."""

    model_config = ConfigDict(extra="forbid")
    consent: Literal[True]


class AnswersBody(BaseModel):
    """A participant's Likert ratings (1 negative .. 5 positive) of one trial."""

    model_config = ConfigDict(extra="forbid")
    trial: JsonInt = Field(..., strict=True, ge=1, le=LIMITS.max_conditions)
    ratings: dict[Item, Rating] = Field(
        ..., min_length=1, max_length=len(LIKERT_ITEMS))


class AnalysisBody(BaseModel):
    """Which sessions to analyse (default all) and whether stopped trials count."""

    model_config = ConfigDict(extra="forbid")
    codes: Optional[list[Code]] = Field(None, max_length=LIMITS.max_sessions)
    include_stopped: bool = Field(False, strict=True)


class BadMessage(SocnavError, ValueError):
    """A websocket message that is not one of the protocol's."""


class Hello(BaseModel):
    """The first message of a socket: a participant's resume secret, or a researcher (the
    login cookie authenticates)."""

    model_config = ConfigDict(extra="forbid")
    type: Literal["hello"]
    role: Literal["participant", "researcher"] = "participant"
    secret: Optional[Annotated[str, StringConstraints(max_length=128)]] = None


class Move(BaseModel):
    """The page's keys as a velocity (m/s, world frame, +y up); ``seq`` numbers the command
    (the frames acknowledge the last applied)."""

    model_config = ConfigDict(extra="forbid")
    type: Literal["move"]
    vx: float = Field(..., strict=True, ge=-10, le=10)
    vy: float = Field(..., strict=True, ge=-10, le=10)
    seq: JsonInt = Field(0, strict=True, ge=0, le=2 ** 53)


class Ping(BaseModel):
    """Echoed as ``pong`` with the same ``t`` (the page's round trip)."""

    model_config = ConfigDict(extra="forbid")
    type: Literal["ping"]
    t: float = Field(0.0, strict=True, allow_inf_nan=False)


_KINDS: dict[str, type[BaseModel]] = {"hello": Hello, "move": Move, "ping": Ping}


def parse_message(text: Any, max_bytes: int = LIMITS.max_message_bytes) -> BaseModel:
    """One websocket text as its message.

    Raises:
        BadMessage: not text, too long, not JSON, an unknown type or bad fields (the message
            says which).
    """
    if not isinstance(text, str):
        raise BadMessage("messages are JSON text")
    if len(text.encode()) > max_bytes:
        raise BadMessage(f"a message may be at most {max_bytes} bytes")
    try:
        data = json.loads(text)
    except ValueError:
        raise BadMessage("a message must be JSON") from None
    kind = _KINDS.get(data.get("type")) if isinstance(data, dict) else None
    if kind is None:
        raise BadMessage(f"unknown message type; expected one of {sorted(_KINDS)}")
    try:
        message = kind.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        raise BadMessage(f"{data['type']}: {'.'.join(map(str, first['loc']))}: "
                         f"{first['msg']}") from None
    if isinstance(message, Move) and not (math.isfinite(message.vx) and math.isfinite(message.vy)):
        raise BadMessage("move: vx and vy must be finite (m/s)")
    return message
