"""Number formatting shared by the study's report and claims."""

from __future__ import annotations

import math

__all__ = ["fmt", "fmt_p", "fmt_p_eq"]


def fmt(value: float | None, digits: int = 3) -> str:
    """``value`` with ``digits`` decimals, ``"-"`` where it is ``None`` or not finite."""
    return "-" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def fmt_p(p: float | None) -> str:
    """A p-value as in Table 5.1: ``"< 0.001"``, three decimals, or ``"-"`` where undefined."""
    if p is None or not math.isfinite(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def fmt_p_eq(p: float | None) -> str:
    """:func:`fmt_p` after ``p``: ``" < 0.001"`` or ``" = 0.013"``."""
    text = fmt_p(p)
    return " " + text if text.startswith("<") else " = " + text
