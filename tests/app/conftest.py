"""Fixtures of the app tests: apps on free ports, bounded waits, thread-leak checks."""
from __future__ import annotations

import re
import threading
import time

import pytest

#: Longest any app test waits for a condition, s.
WAIT_TIMEOUT = 20.0
#: Threads the app starts (names), for the leak checks.
APP_THREAD_NAMES = ("tricontact-sim", "tricontact-render")

_T_RE = re.compile(r"t = ([0-9.eE+-]+) s")


def wait_until(predicate, timeout: float = WAIT_TIMEOUT, interval: float = 0.02, what: str = "condition"):
    """Poll ``predicate`` until it returns a truthy value (returned) or fail after ``timeout`` s."""
    t0 = time.perf_counter()
    while True:
        value = predicate()
        if value:
            return value
        if time.perf_counter() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(interval)


def scrub(gui, t: float) -> None:
    """Move the timeline slider to ``t`` (s, an instant the run is past) as a user does: from where its
    thumb is to another place.  Writing the value the slider holds is no move (viser calls no callback
    for it), and the live readout parks the thumb on the history's newest instant, the kind of time a
    test asks for (it wrote 2.0 s, the test read "history 0.0-2.0 s" and asked for 2.0 s: the run
    played on).  So first the thumb is waited off ``t``: it follows the live run at the status rate,
    past ``t`` for good."""
    wait_until(lambda: gui.view_t.value != t, what=f"the timeline's thumb off {t:g} s")
    gui.view_t.value = t


def status_time(text: str) -> float | None:
    """The simulated time in a status text (``t = <s> s``), or None."""
    m = _T_RE.search(text.replace("*", ""))
    return float(m.group(1)) if m else None


def app_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name in APP_THREAD_NAMES]


@pytest.fixture
def make_app(paper_scene):
    """Factory of apps on free ports (127.0.0.1, port 0), by default on the paper scene as ``python -m
    tricontact`` serves it (:func:`tricontact.app.run_request.web_ui_scene`: auto at the UI's accuracy, the fast
    core); every app is closed after the test, and the test fails if an app thread outlives it."""
    from tricontact.app.cli import web_ui_scene
    from tricontact.app.server import create_app

    apps = []

    def make(scene=None, **kwargs):
        kwargs.setdefault("port", 0)
        app = create_app(scene or web_ui_scene(paper_scene), **kwargs)
        apps.append(app)
        return app

    yield make
    for app in apps:
        app.close()
    wait_until(lambda: not app_threads(), timeout=3.0, what="app threads to end")
