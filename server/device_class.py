"""A coarse class of a browser's User-Agent header (``"chrome/desktop"``, ``"safari/mobile"``),
the only trace of the header a participant's record keeps (no version, no OS build, no
fingerprint). Matching order matters: Edge and Opera say "Chrome", Chrome says "Safari"."""

from __future__ import annotations

__all__ = ["device_class"]

_BROWSERS = (("edg/", "edge"), ("opr/", "opera"), ("firefox/", "firefox"), ("fxios", "firefox"),
             ("crios", "chrome"), ("chrome/", "chrome"), ("chromium/", "chrome"),
             ("safari/", "safari"))


def device_class(user_agent: str | None) -> str:
    """``"<browser>/<form>"``: browser one of edge, opera, firefox, chrome, safari, other;
    form one of mobile, tablet, desktop (``"unknown/unknown"`` without a header)."""
    if not user_agent:
        return "unknown/unknown"
    ua = user_agent[:512].lower()
    browser = next((name for needle, name in _BROWSERS if needle in ua), "other")
    if "ipad" in ua or "tablet" in ua or ("android" in ua and "mobile" not in ua):
        form = "tablet"
    elif "mobi" in ua or "iphone" in ua or "android" in ua:
        form = "mobile"
    else:
        form = "desktop"
    return f"{browser}/{form}"
