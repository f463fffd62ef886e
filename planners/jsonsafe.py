"""Numbers and arrays made JSON-ready: the one place that turns NaN and infinities into ``None``.

JSON has no NaN or infinity; every result, message and export of the project goes through
:func:`finite_or_none` or :func:`json_ready` so that they all say "no value" the same way.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def finite_or_none(value: Any) -> float | None:
    """``float(value)``, or ``None`` for ``None``, NaN and infinities."""
    if value is None:
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def json_ready(value: Any) -> Any:
    """A copy of ``value`` made of JSON types: numpy scalars and arrays become numbers and
    lists, tuples become lists, non-finite floats become ``None``; dict keys become strings."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return finite_or_none(value)
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    return value


def array_json(array: np.ndarray) -> list:
    """``array.tolist()`` with non-finite floats as ``None`` (vectorised; any shape)."""
    array = np.asarray(array)
    if array.dtype.kind == "f":
        return np.where(np.isfinite(array), array, None).tolist()
    return array.tolist()
