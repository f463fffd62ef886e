"""Browser tests of the participant page's study features (issue 12), in Chromium.

A study ``features`` of its own (the live server's three tiny videos, a practice video and one
REAL attention check: a rendered two-agent catch video) with the rule "no failed attention
check", a completion URL, and the consent edited through the researcher API. The flows:
the edited consent seen on the page; the window check at a small window and on a phone in
landscape; the progress bar, the video blanked when it ends, feedback worded and announced; a
failed attention check excluding the participant; the redirect with its countdown and the code
shown again on return; a preview not counted; withdrawing from the page.
"""

from __future__ import annotations

import json
from typing import Any, Iterator

import pytest

SLUG = "features"
CODE = "FEAT-CODE"
REDIRECT = "https://example.org/prolific-done?cc=FEAT-CODE"
SHOTS = "participant12"


@pytest.fixture(scope="module")
def study(live_server: Any) -> Iterator[dict[str, Any]]:
    """The ``features`` study; yields ``{video_url: (truth, is_catch)}`` of its trials."""
    from server import crud
    from server.catch_trials import build_catch_rows

    rows = [r.model_copy(update={"key": f"feat-{r.key}"}) for r in live_server.stimuli]
    catch = build_catch_rows(1, len(rows), 0, 96, 15, live_server.settings)
    with live_server.database.session() as session:
        crud.create_study(session, slug=SLUG, title="Feature study", completion_code=CODE,
                          redirect_url=REDIRECT, stimuli=rows + catch, catch_max_failures=0)
    with live_server.admin_client() as client:
        stimuli = client.get(f"/api/admin/studies/{SLUG}/stimuli").json()["stimuli"]
    yield {s["video_url"]: (s["truth"], s["catch"]) for s in stimuli if not s["practice"]}


def _shot(page: Any, screenshots_dir: Any, name: str) -> None:
    page.screenshot(path=str(screenshots_dir / f"{SHOTS}-{name}.png"))


def _consent(page: Any, url: str) -> None:
    page.goto(url)
    page.locator("#screen-consent").wait_for(state="visible")
    page.click("#consent-yes")


def _play(page: Any) -> str:
    """From the ready screen: start the video; returns its URL once the answers are open."""
    page.locator("#screen-ready").wait_for(state="visible")
    page.keyboard.press("Space")
    page.locator("#answer-left:not([disabled])").wait_for()
    return page.locator("#screen-trial video").get_attribute("src")


def _answer(page: Any, study: dict[str, Any], *, wrong_catch: bool = False,
            wrong: bool = False) -> bool:
    """Play the next trial and answer it (rightly unless asked); returns whether it was a catch."""
    truth, is_catch = study[_play(page)]
    flip = wrong or (wrong_catch and is_catch)
    side = ("left" if truth == "right" else "right") if flip else truth
    page.wait_for_timeout(150)
    page.keyboard.press("ArrowLeft" if side == "left" else "ArrowRight")
    page.locator("#save-status", has_text="Saved").wait_for()
    return is_catch


def _to_trials(page: Any) -> None:
    """From the instructions: the practice (answered at once), then to the first trial."""
    page.locator("#screen-instructions").wait_for(state="visible")
    page.keyboard.press("Enter")
    _play(page)
    page.keyboard.press("ArrowLeft")
    page.locator("#feedback-title", has_text="Practice done").wait_for()
    page.keyboard.press("Enter")


def _participant(live_server: Any, pid: str) -> dict[str, Any]:
    with live_server.admin_client() as client:
        table = client.get(f"/api/admin/studies/{SLUG}/participants").json()
    return next(p for p in table["participants"] if p["prolific_pid"] == pid)


def test_consent_edited_through_the_api_is_what_the_participant_reads(
        page: Any, live_server: Any, study: Any, screenshots_dir: Any) -> None:
    text = ("## Consent for the feature study\n\nWe study how people read **motion**. "
            "Contact: [[FILL IN: the researcher's e-mail]].\n\n<script>window.bad = 1</script>")
    with live_server.admin_client() as client:
        reply = client.put(f"/api/admin/studies/{SLUG}/texts", json={"consent_md": text})
        assert reply.status_code == 200 and reply.json()["new_version"] == 2
    page.goto(f"{live_server.url}/study/{SLUG}?PROLIFIC_PID=PCONSENT")
    page.locator("#screen-consent").wait_for(state="visible")
    assert page.inner_text("#consent-text h2") == "Consent for the feature study"
    assert page.inner_text("#consent-text strong") == "motion"
    assert page.inner_text("#consent-text mark.placeholder") == "[FILL IN: the researcher's e-mail]"
    assert page.evaluate("window.bad") is None and page.locator("#consent-text script").count() == 0
    assert page.locator("#withdraw-open").is_hidden()  # nothing to withdraw before consenting
    _shot(page, screenshots_dir, "consent")
    assert not page.js_errors, page.js_errors


def test_window_check_asks_to_enlarge_or_rotate(browser: Any, live_server: Any, study: Any,
                                                screenshots_dir: Any) -> None:
    context = browser.new_context(viewport={"width": 900, "height": 420})
    page = context.new_page()
    try:
        _consent(page, f"{live_server.url}/study/{SLUG}?PROLIFIC_PID=PSMALL&SESSION_ID=S1")
        page.locator("#screen-check").wait_for(state="visible")
        assert page.locator("#check-continue").is_disabled()
        assert "make the browser window larger" in page.inner_text("#check-advice")
        assert "900 × 420" in page.inner_text("#check-size")
        _shot(page, screenshots_dir, "window-check-small")
        page.set_viewport_size({"width": 1280, "height": 650})  # the walk-through's window
        page.locator("#check-continue:not([disabled])").wait_for()
        page.click("#check-continue")
        page.locator("#screen-instructions").wait_for(state="visible")
        page.keyboard.press("Enter")
        _play(page)
        # At 1280 x 650 the video and both buttons are on screen together, no scrolling.
        video = page.locator("#video-box").bounding_box()
        right = page.locator("#answer-right").bounding_box()
        assert video["width"] >= 280 and right["y"] + right["height"] <= 650
        _shot(page, screenshots_dir, "trial-1280x650")
        row = _participant(live_server, "PSMALL")
        assert (row["window_w"], row["window_h"]) == (1280, 650)
        assert row["device_class"] == "chrome/desktop"
    finally:
        context.close()
    phone = browser.new_context(viewport={"width": 844, "height": 390}, is_mobile=True,
                                has_touch=True, device_scale_factor=3)
    page = phone.new_page()
    try:
        _consent(page, f"{live_server.url}/study/{SLUG}?PROLIFIC_PID=PPHONE&SESSION_ID=S2")
        page.locator("#screen-check").wait_for(state="visible")
        assert "turn your phone or tablet upright" in page.inner_text("#check-advice")
        _shot(page, screenshots_dir, "window-check-phone-landscape")
        page.set_viewport_size({"width": 390, "height": 844})
        page.locator("#check-continue:not([disabled])").wait_for()
        page.click("#check-continue")
        page.locator("#screen-instructions").wait_for(state="visible")
        _shot(page, screenshots_dir, "instructions-phone")
        page.click("#start-practice")
        _play(page)
        right = page.locator("#answer-right").bounding_box()
        assert page.locator("#video-box").bounding_box()["width"] >= 280
        assert right["y"] + right["height"] <= 844
        _shot(page, screenshots_dir, "trial-phone-portrait")
        assert _participant(live_server, "PPHONE")["device_pixel_ratio"] == 3
    finally:
        phone.close()


def test_progress_blanking_feedback_catch_exclusion_and_redirect(
        page: Any, live_server: Any, study: Any, screenshots_dir: Any) -> None:
    page.route("https://example.org/**", lambda route: route.fulfill(
        status=200, content_type="text/html", body="<h1>Prolific: submission complete</h1>"))
    url = f"{live_server.url}/study/{SLUG}?PROLIFIC_PID=PCARELESS&STUDY_ID=ST&SESSION_ID=SC"
    _consent(page, url)
    page.locator("#screen-instructions").wait_for(state="visible")
    _shot(page, screenshots_dir, "instructions")
    text = page.inner_text("#screen-instructions")
    assert text.count("Points:") == 1 and "never goes below 0" in text
    page.keyboard.press("Enter")
    # The practice video is run to its end: it is blanked while the answers are still open.
    _play(page)
    page.evaluate("() => { const v = document.querySelector('#screen-trial video'); v.currentTime = Math.max(0, v.duration - 0.05); }")
    page.locator("#video-box.ended .ended-note").wait_for()
    assert page.evaluate("getComputedStyle(document.querySelector('#screen-trial video')).visibility") == "hidden"
    assert page.locator("#answer-left").is_enabled()
    _shot(page, screenshots_dir, "video-ended-blank")
    page.keyboard.press("ArrowRight")
    page.locator("#feedback-title", has_text="Practice done").wait_for()
    page.keyboard.press("Enter")

    total = len(study)
    bar = page.locator("#progress")
    assert bar.get_attribute("aria-valuemax") == str(total) and bar.get_attribute("aria-valuenow") == "0"
    assert page.inner_text("#progress-text") == f"Video 1 of {total}"
    # Trial 1: a correct answer after the video ended is worded so, and announced. (The answer
    # is made late on its way to the server: waiting out a real video would take 10 s.)
    def late(route: Any) -> None:
        body = route.request.post_data_json
        route.continue_(post_data=json.dumps({**body, "response_ms": 60_000.0}))

    page.route("**/api/session/answers", late)
    truth, _ = study[_play(page)]
    page.keyboard.press("ArrowLeft" if truth == "left" else "ArrowRight")
    page.locator("#save-status", has_text="Saved").wait_for()
    page.unroute("**/api/session/answers")
    title = page.inner_text("#feedback-title")
    assert title == "Correct, but after the video ended: \u221220 points", title
    page.locator("#sr-announce", has_text="Correct, but after the video ended").wait_for(state="attached")
    assert "Your score: 0" in page.inner_text("#feedback-text")  # never below 0
    _shot(page, screenshots_dir, "feedback-late")
    assert bar.get_attribute("aria-valuenow") == "1"
    page.keyboard.press("Enter")
    assert page.inner_text("#progress-text") == f"Video 2 of {total}"
    _shot(page, screenshots_dir, "ready-progress")
    catches = 0
    for _ in range(total - 1):
        catches += _answer(page, study, wrong_catch=True)
        page.keyboard.press("Enter")
    assert catches == 1
    # After the last answer: the code, a visible countdown, then the completion URL.
    # the completion URL is example.org's, not Prolific's: the words name where it goes
    page.locator("#redirect-countdown", has_text="Taking you to example.org in").wait_for()
    assert "Prolific" not in page.inner_text("#screen-debrief")
    assert page.inner_text("#completion-link") == "Continue to example.org"
    assert page.inner_text("#completion-code") == CODE
    _shot(page, screenshots_dir, "debrief-countdown")
    page.wait_for_url(REDIRECT, timeout=15_000)
    assert "submission complete" in page.inner_text("h1")
    # The participant comes back: the code again, no second countdown.
    page.goto(url)
    page.locator("#screen-debrief").wait_for(state="visible")
    assert page.inner_text("#completion-code") == CODE
    assert page.locator("#redirect-countdown").is_hidden()
    _shot(page, screenshots_dir, "debrief-returning")
    assert not page.js_errors, page.js_errors
    # The failed attention check excludes the participant, with the rule as the reason.
    row = _participant(live_server, "PCARELESS")
    assert (row["catch_correct"], row["catch_total"]) == (0, 1)
    assert row["excluded"] and row["exclusion"]["rule"] == "catch_max_failures"
    with live_server.admin_client() as client:
        rows = client.get(f"/api/admin/studies/{SLUG}/export.json").json()["rows"]
    mine = [r for r in rows if r["prolific_pid"] == "PCARELESS"]
    assert len(mine) == total and not any(r["analysed"] for r in mine)
    assert {r["study_version"] for r in mine} == {2}


def test_preview_is_not_counted(page: Any, live_server: Any, study: Any,
                                screenshots_dir: Any) -> None:
    with live_server.admin_client() as client:
        before = client.get(f"/api/admin/studies/{SLUG}/progress").json()["started"]
        link = client.post(f"/api/admin/studies/{SLUG}/preview").json()
    _consent(page, link["url"])
    page.locator("#preview-banner").wait_for(state="visible")
    _to_trials(page)
    _shot(page, screenshots_dir, "preview")
    for _ in range(len(study)):
        _answer(page, study)
        page.keyboard.press("Enter")
    page.locator("#screen-debrief").wait_for(state="visible")
    page.wait_for_timeout(300)
    assert page.locator("#redirect-countdown").is_hidden()  # a preview never leaves for Prolific
    with live_server.admin_client() as client:
        assert client.get(f"/api/admin/studies/{SLUG}/progress").json()["started"] == before
        table = client.get(f"/api/admin/studies/{SLUG}/participants").json()
        rows = client.get(f"/api/admin/studies/{SLUG}/export.json").json()["rows"]
    previews = [p for p in table["participants"] if p["is_preview"]]
    assert len(previews) == 1 and previews[0]["answered"] == len(study)
    assert previews[0]["participant_id"] not in {r["participant_id"] for r in rows}


def test_withdrawal_from_the_page(page: Any, live_server: Any, study: Any,
                                  screenshots_dir: Any) -> None:
    url = f"{live_server.url}/study/{SLUG}?PROLIFIC_PID=PLEAVE&SESSION_ID=SL"
    _consent(page, url)
    _to_trials(page)
    _answer(page, study)
    page.click("#withdraw-open")
    page.locator("#withdraw-dialog[open]").wait_for()
    assert "All your answers will be deleted" in page.inner_text("#withdraw-policy")
    _shot(page, screenshots_dir, "withdraw-dialog")
    page.click("#withdraw-cancel")  # changing one's mind keeps everything
    assert page.locator("#withdraw-dialog[open]").count() == 0
    page.click("#withdraw-open")
    page.click("#withdraw-confirm")
    page.locator("#message-title", has_text="You have withdrawn").wait_for()
    assert "Your answers have been deleted" in page.inner_text("#message-text")
    _shot(page, screenshots_dir, "withdrawn")
    row = _participant(live_server, "PLEAVE")
    assert row["status"] == "withdrawn" and row["answered"] == 0
    # Coming back with the same Prolific ID: told so, not enrolled again.
    _consent(page, url)
    page.locator("#message-title", has_text="withdrawn").wait_for()
    assert not page.js_errors, page.js_errors


def _focused_id(page: Any) -> str:
    return page.evaluate("document.activeElement && document.activeElement.id")


def test_withdrawal_by_keyboard_alone(page: Any, live_server: Any, study: Any,
                                      screenshots_dir: Any) -> None:
    """Tab reaches the withdraw link; its keys open the dialog, not the next step of the study."""
    url = f"{live_server.url}/study/{SLUG}?PROLIFIC_PID=PKEYS&SESSION_ID=SK"
    _consent(page, url)
    page.locator("#screen-instructions").wait_for(state="visible")
    page.keyboard.press("Tab")
    assert _focused_id(page) == "withdraw-open"
    page.keyboard.press("Enter")
    page.locator("#withdraw-dialog[open]").wait_for()
    assert page.locator("#screen-instructions").is_visible()  # the practice did not start
    assert _focused_id(page) == "withdraw-cancel"
    _shot(page, screenshots_dir, "withdraw-dialog-keyboard")
    page.keyboard.press("Enter")  # "No, go back to the study"
    assert page.locator("#withdraw-dialog[open]").count() == 0
    assert page.locator("#screen-instructions").is_visible()
    page.keyboard.press("Enter")  # focus is back on the link: the dialog again, then Escape
    page.locator("#withdraw-dialog[open]").wait_for()
    page.keyboard.press("Escape")
    assert page.locator("#withdraw-dialog[open]").count() == 0
    page.click("#start-practice")
    page.locator("#screen-ready").wait_for(state="visible")
    page.keyboard.press("Tab")
    assert _focused_id(page) == "withdraw-open"
    page.keyboard.press("Space")
    page.locator("#withdraw-dialog[open]").wait_for()
    assert page.locator("#screen-ready").is_visible()  # the video did not start
    page.keyboard.press("Shift+Tab")
    assert _focused_id(page) == "withdraw-confirm"
    page.keyboard.press("Space")  # "Yes, withdraw"
    page.locator("#message-title", has_text="You have withdrawn").wait_for()
    _shot(page, screenshots_dir, "withdrawn-keyboard")
    assert _participant(live_server, "PKEYS")["status"] == "withdrawn"
    assert not page.js_errors, page.js_errors
