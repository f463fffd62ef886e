"""Running a coroutine to completion from synchronous code."""

from __future__ import annotations

import asyncio
from typing import Any


def run_coroutine(coroutine: Any) -> Any:
    """``asyncio.run(coroutine)``, in a helper thread when this thread already runs an event
    loop (e.g. under Playwright's sync API)."""
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return asyncio.run(coroutine)
    import threading

    outcome: dict[str, Any] = {}

    def target() -> None:
        try:
            outcome["value"] = asyncio.run(coroutine)
        except BaseException as error:  # noqa: BLE001 - re-raised in the caller's thread
            outcome["error"] = error

    thread = threading.Thread(target=target, name="socnav-bot-loop")
    thread.start()
    thread.join()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]
