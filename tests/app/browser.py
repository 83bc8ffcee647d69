"""Real-browser plumbing shared by the browser tests: Debian's chromium through playwright.

Never ``playwright install``: the tests drive /usr/bin/chromium.  Without it they skip with
a printed reason, unless ``TRICONTACT_REQUIRE_BROWSER=1`` (set by .ci/run), where they fail.
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Viewport of the test pages, px.
VIEWPORT = {"width": 1100, "height": 720}
#: Longest wait on the page, ms (software rendering stalls for seconds now and then).
PAGE_TIMEOUT_MS = 60_000
HIDE_TOAST = ".mantine-Notifications-root{display:none !important}"
#: JavaScript test: the status line shows a simulated time.
STATUS_SHOWS_TIME = "() => /t = [0-9.]+ s/.test(document.body.innerText)"


def require_browser() -> None:
    """Skip (or, with TRICONTACT_REQUIRE_BROWSER=1, fail) when chromium or playwright is missing."""
    reason = None
    if not Path(CHROMIUM).exists():
        reason = f"{CHROMIUM} not found (apt-get install chromium)"
    else:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            reason = "playwright is not installed"
    if reason:
        if os.environ.get("TRICONTACT_REQUIRE_BROWSER") == "1":
            pytest.fail(f"browser required (TRICONTACT_REQUIRE_BROWSER=1) but {reason}")
        print(f"skipping browser tests: {reason}")
        pytest.skip(reason)


def launch(p):
    """A headless chromium browser from a ``sync_playwright()`` context."""
    return p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)


def open_page(browser, url: str, ready: str = STATUS_SHOWS_TIME):
    """A fresh context and page on ``url``, the toast hidden, waited until ``ready`` (JS) holds.

    Returns ``(context, page, errors)``; ``errors`` collects the page's uncaught errors.
    """
    ctx = browser.new_context(viewport=VIEWPORT)
    page = ctx.new_page()
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_selector("canvas")
    page.add_style_tag(content=HIDE_TOAST)
    page.wait_for_function(ready)
    return ctx, page, errors


@contextmanager
def app_and_browser(scene, **app_options):
    """The web app on ``scene`` (:func:`tricontact.app.server.create_app`, an ephemeral port) and a
    headless chromium, both closed on leaving: ``with app_and_browser(scene, grid=41) as (app, browser)``."""
    require_browser()
    from playwright.sync_api import sync_playwright

    from tricontact.app.server import create_app

    app = create_app(scene, port=0, **app_options)
    try:
        with sync_playwright() as p:
            browser = launch(p)
            try:
                yield app, browser
            finally:
                browser.close()
    finally:
        app.close()

