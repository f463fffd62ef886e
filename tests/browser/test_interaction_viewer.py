"""The interaction sessions' page (``/dashboard/interaction``) for a viewer account, in
Chromium: the session list and a session's page show no control that changes something (the
server refuses them anyway), where an owner sees each of them. Screenshot:
var/screenshots/interaction-viewer-session.png."""

from __future__ import annotations

from typing import Any

VIEWER = ("viewer-ix", "viewer password 4747")

# What a viewer must not see, by view; an owner sees every one.
CONTROLS = {"list": ["#create-form", "#analyse-all"],
            "session": ["#s-delete", "button[data-start]", "#analyse-session"]}


def _log_in(page: Any, url: str, username: str, password: str) -> None:
    page.goto(url)
    page.locator("#view-login").wait_for(state="visible")
    page.fill("#login-username", username)
    page.fill("#login-password", password)
    page.click("#login-form button[type=submit]")


def _visible(page: Any, live_server: Any, code: str) -> dict[str, int]:
    seen = {}
    for view, selectors in CONTROLS.items():
        page.goto(f"{live_server.url}/dashboard/interaction" + ("#/" if view == "list" else
                                                                 f"#/s/{code}"))
        page.locator(f"#view-{view}").wait_for(state="visible")
        if view == "session":
            page.locator("#trials-body tr").first.wait_for()
        for selector in selectors:
            seen[f"{view} {selector}"] = sum(1 for e in page.locator(selector).all()
                                             if e.is_visible())
    return seen


def test_a_viewer_sees_no_interaction_controls(browser: Any, live_server: Any,
                                               screenshots_dir: Any) -> None:
    with live_server.admin_client() as client:
        made = client.post("/api/admin/accounts",
                           json={"username": VIEWER[0], "password": VIEWER[1], "role": "viewer"})
        assert made.status_code in (201, 409), made.text
        session = client.post("/api/admin/interaction/sessions",
                              json={"title": "Viewer check", "seats": 1, "trial_seconds": 5})
        assert session.status_code == 201, session.text
        code = session.json()["code"]
    pages = {}
    for who, (username, password) in (("owner", live_server.researcher), ("viewer", VIEWER)):
        context = browser.new_context(viewport={"width": 1200, "height": 900})
        page = context.new_page()
        page.set_default_timeout(30_000)
        errors: list[str] = []
        page.on("pageerror", lambda error, errors=errors: errors.append(str(error)))
        _log_in(page, f"{live_server.url}/dashboard/interaction#/", username, password)
        page.locator("#view-list").wait_for(state="visible")
        pages[who] = (context, page, errors, _visible(page, live_server, code))
    owner, viewer = pages["owner"][3], pages["viewer"][3]
    assert all(owner.values()), owner
    assert not any(viewer.values()), {k: v for k, v in viewer.items() if v}
    page = pages["viewer"][1]
    assert page.inner_text("#who-role") == "viewer (read-only)"
    assert pages["owner"][1].inner_text("#who-role") == ""
    page.screenshot(path=str(screenshots_dir / "interaction-viewer-session.png"), full_page=True)
    for context, _, errors, _ in pages.values():
        assert not errors, errors
        context.close()
