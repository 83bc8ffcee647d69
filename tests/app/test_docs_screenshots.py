"""The documentation's screenshots of the web UI, taken in a real browser (Debian's chromium).

Each test opens the app as ``python -m tricontact`` serves it, waits for the run to be under way and takes a
screenshot of the whole page. The PNGs go to ``test-artifacts/``; with ``TRICONTACT_DOCS_SCREENSHOTS=1`` they
are written to ``docs/img/`` instead, where the web-UI page shows them (that is how the committed ones were
made). Skipped like the other browser tests where chromium or playwright is missing.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from tricontact.sim import load_scene

from .browser import app_and_browser, open_page
from .conftest import wait_until

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[2]
#: Plate grid of the screenshots (vertices per side): the web UI's default.
GRID = 61
#: Simulated time the run has reached before a screenshot, s: the plate visibly deflected, the charts drawn.
SHOT_AFTER = 4.0
#: Fewest distinct colours of a screenshot that is not blank (the coloured plate, the panel, the charts).
MIN_COLOURS = 200
T_RE = re.compile(r"t = ([0-9.]+) s")


def shot_path(name: str) -> Path:
    """Where screenshot ``name`` goes: docs/img/ when asked for, else test-artifacts/."""
    folder = ROOT / ("docs/img" if os.environ.get("TRICONTACT_DOCS_SCREENSHOTS") == "1" else "test-artifacts")
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name


def page_time(page) -> float:
    m = T_RE.search(page.evaluate("() => document.body.innerText"))
    return float(m.group(1)) if m else 0.0


def assert_not_blank(path: Path) -> None:
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB"))
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    assert colours > MIN_COLOURS, (path, colours)


@pytest.mark.parametrize("scene_name, name", [("paper", "web-ui.png"), ("mt-truss", "web-ui-truss.png")])
def test_screenshot_of_the_web_ui(scene_name, name):
    from tricontact.app.cli import web_ui_scene

    with app_and_browser(web_ui_scene(load_scene(scene_name)), grid=GRID) as (app, browser):
        ctx, page, errors = open_page(browser, app.url)
        try:
            wait_until(lambda: page_time(page) > SHOT_AFTER, timeout=90, what=f"t > {SHOT_AFTER:g} s in the page")
            path = shot_path(name)
            page.screenshot(path=str(path))
            assert_not_blank(path)
            assert not errors, errors
        finally:
            ctx.close()
