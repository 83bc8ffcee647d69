"""Exports of the history: the self-contained HTML replay (opened from file:// with the network blocked in a
real browser, where it animates), the CSV of the window, the app's export buttons and the headless
``--html`` option with its size cap.

Each tolerance is a named constant with its reason.
"""
from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from tricontact.app.cli import main as cli_main
from tricontact.app.export import (REPLAY_MAX_MB, ExportTooLarge, Exporter, check_replay_options, estimate_bytes,
                                   fps_within, frame_samples, replay_html, window_trajectory)
from tricontact.app.run_request import RunRequest
from tricontact.app.sim_thread import record_history
from tricontact.sim import build_model, load_scene, read_csv, run

from .browser import HIDE_TOAST, PAGE_TIMEOUT_MS, VIEWPORT, launch, require_browser
from .conftest import wait_until

#: The CSV of the history against the headless runner's CSV of the same scene and end time: the same
#: steps read on the same dense output; the channels of the history are computed from its states (the
#: runner's from the stepper's outputs) -- equal but for rounding.
SAME_RUN_TOL = 1e-10
#: Samples at the end of the window left out of that comparison: within the last step (~0.3 s here), which
#: the runner cuts short at t_end.
LAST_STEPS = 10
#: The issue's targets for the default export of 100 s of the paper scene (61 x 61, 10 frames/s).
DEFAULT_EXPORT_MB = 20.0
#: The size estimate (tricontact.app.export.BYTES_PER_VERTEX_FRAME) may not fall below the actual size
#: by more than this factor (it is used to refuse exports before drawing them).
ESTIMATE_LOW = 0.9

PLATE = """(nv) => { const m = window.__viserMutable; if (!m || !m.scene) return null; let g = null;
  m.scene.traverse(o => { if (!g && o.isMesh && o.geometry?.attributes?.position?.count === nv) g = o.geometry; });
  if (!g) return null; const p = g.attributes.position; const k = Math.floor(nv / 2);
  return {z: p.getZ(k), version: p.version}; }"""


@pytest.fixture(scope="module")
def history_100s():
    """The app's history of 100 s of the paper scene (the web UI's tol), as its window holds it."""
    timeline, stopped = record_history(RunRequest(load_scene("paper", {"solver.tol": 1e-6}), label="paper"), 100.0)
    assert stopped is None
    return timeline.samples()


@pytest.fixture(scope="module")
def default_replay(history_100s, tmp_path_factory):
    page = replay_html(history_100s, "paper: the Section V scene", "cart mass 100 kg · test parameters")
    path = tmp_path_factory.mktemp("replay") / "paper.html"
    path.write_text(page)
    return path, page


def test_the_default_export_of_100_s_is_small_and_carries_parameters_and_plot(history_100s, default_replay):
    path, page = default_replay
    size = path.stat().st_size
    frames = frame_samples(history_100s, 10.0)
    assert len(frames) == 1001                                      # 10 frames per simulated second
    print(f"default replay: {size / 1e6:.1f} MB for {len(frames)} frames")
    assert size < DEFAULT_EXPORT_MB * 1e6
    assert estimate_bytes(len(frames), 61 * 61) >= ESTIMATE_LOW * size
    assert "cart mass 100 kg · test parameters" in page and "replay of t = 0.0 to 100.0 s" in page
    png = re.search(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert png and base64.b64decode(png.group(1))[:8] == b"\x89PNG\r\n\x1a\n"
    assert "window.__VISER_EMBED_DATA__" in page                    # viser's player with the recording inside


def test_the_replay_opens_from_disk_with_the_network_blocked_and_animates(default_replay):
    require_browser()
    from playwright.sync_api import sync_playwright

    path, _ = default_replay
    with sync_playwright() as p:
        browser = launch(p)
        ctx = browser.new_context(viewport=VIEWPORT)
        asked = []

        def route(r):                    # everything but the file itself (and data: or blob: it makes) is refused
            if r.request.url.startswith(("file:", "data:", "blob:")):
                r.continue_()
            else:
                asked.append(r.request.url)
                r.abort()

        ctx.route("**/*", route)
        page = ctx.new_page()
        page.set_default_timeout(PAGE_TIMEOUT_MS)
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        try:
            page.goto(path.as_uri())
            page.add_style_tag(content=HIDE_TOAST)
            page.wait_for_function(f"() => ({PLATE})({61 * 61}) !== null")
            a = page.evaluate(PLATE, 61 * 61)
            page.wait_for_function(f"() => {{ const s = ({PLATE})({61 * 61}); "
                                   f"return s && s.version > {a['version']} && s.z !== {a['z']}; }}")
            b = page.evaluate(PLATE, 61 * 61)
            assert b["z"] != a["z"]                                 # two states read back differ: it plays
            assert page.locator("#tricontact-panel img").count() == 1
            assert not asked, asked                                  # no request left the file
            assert not errors, errors
        finally:
            ctx.close()
            browser.close()


def test_the_csv_of_the_history_is_the_headless_run(history_100s, tmp_path):
    traj = window_trajectory(history_100s)
    ref = run(build_model(load_scene("paper", {"solver.tol": 1e-6})), t_end=100.0, dt_out=0.1)   # the same steps
    assert traj.names == ref.names and len(traj.t) == len(ref.t) == 1001
    # the runner cuts its last step at t_end, the app's run is open-ended: compare before that step
    np.testing.assert_allclose(traj.data[:-LAST_STEPS], ref.data[:-LAST_STEPS], atol=SAME_RUN_TOL)
    assert "[solver]" in traj.header["scene toml"] and "history of the web UI" in traj.header["options"]


def test_a_replay_over_its_cap_is_refused_naming_what_lowers_it(history_100s):
    with pytest.raises(ExportTooLarge, match="lower --html-fps .* or --html-grid"):
        replay_html(history_100s, "t", "p", max_mb=1.0)
    long = load_scene("paper", {"output.t_end": 1000.0})
    with pytest.raises(ExportTooLarge, match="--html-max-mb"):
        check_replay_options(long, 10.0, 61, REPLAY_MAX_MB)
    assert check_replay_options(long, 1.0, 61, REPLAY_MAX_MB) == 1001
    assert fps_within(history_100s, 61, REPLAY_MAX_MB) == 10.0
    assert fps_within(history_100s, 61, 6.0) < 10.0               # the button lowers its rate to fit


def test_headless_html_writes_the_replay_and_refuses_past_the_cap(tmp_path, capsys):
    out, html = tmp_path / "run.csv", tmp_path / "run.html"
    code = cli_main(["--headless", "--quiet", "--t-end", "3", "--out", str(out), "--no-plot", "--html", str(html),
                     "--html-fps", "5", "--html-grid", "31"])
    text = capsys.readouterr().out
    assert code == 0 and f"wrote {html}" in text and "16 frames" in text
    page = html.read_text()
    assert "replay of t = 0.0 to 3.0 s (16 frames;" in page and "window.__VISER_EMBED_DATA__" in page
    code = cli_main(["--headless", "--quiet", "--t-end", "1000", "--out", str(out), "--html", str(html)])
    err = capsys.readouterr().err
    assert code == 2 and "--html-max-mb" in err and "lower --html-fps" in err
    code = cli_main(["--headless", "--quiet", "--t-end", "1", "--out", str(out), "--html", str(html),
                     "--html-fps", "20"])
    assert code == 2 and "--html-fps" in capsys.readouterr().err


def test_the_export_buttons_hand_over_the_files(make_app, tmp_path):
    app = make_app(grid=15, time_scale=20.0)
    got = []
    app.exporter.deliver = lambda name, content: got.append((name, content))
    wait_until(lambda: app.runner.latest().t > 4.0, what="t > 4 s")
    app.gui.export_csv.value = True                                # pressed (no browser: delivered here)
    wait_until(lambda: got and got[-1][0].endswith(".csv"), what="the CSV")
    name, content = got[-1]
    path = tmp_path / name
    path.write_bytes(content)
    traj = read_csv(path)
    assert len(traj.t) > 30 and traj.names[:2] == ("t", "X")
    wait_until(lambda: "exported tricontact-" in app.gui.export_info.content, what="the export's note")
    app.gui.export_html.value = True
    wait_until(lambda: got[-1][0].endswith(".html"), timeout=120, what="the replay")
    assert b"window.__VISER_EMBED_DATA__" in got[-1][1] and app.runner.alive and app.scene_writer.alive
    app.gui.export_png.value = True                                # the Fig. 4 panels of the window
    wait_until(lambda: got[-1][0].endswith(".png"), timeout=120, what="the PNG")
    assert got[-1][1][:8] == b"\x89PNG\r\n\x1a\n" and len(got[-1][1]) > 10_000


#: The exported scene, run headless, against the app's history it came from: the same method and step
#: on the same states (trig4 at auto's step, every sample a step end), equal up to rounding; the issue's
#: bound, m.
REPRODUCE_TOL = 1e-9


def test_the_exported_csv_names_what_ran_and_its_scene_reproduces_the_run(make_app, tmp_path):
    """The command line's scene runs auto's pick (trig4, a step, no stabilisation, inertial): the CSV's
    header records that method and step, and a headless run of the header's scene repeats the history's
    lengths within :data:`REPRODUCE_TOL`.  The dropdowns show auto's pick as well."""
    app = make_app(grid=15, time_scale=20.0)
    got = []
    app.exporter.deliver = lambda name, content: got.append((name, content))
    wait_until(lambda: app.runner.latest().t > 3.0, what="t > 3 s")
    app.gui.play.value = True                                      # pause: the window stops growing
    wait_until(lambda: not app.runner.latest().playing, what="paused")
    snap = app.runner.latest()
    assert snap.method != "auto"
    wait_until(lambda: app.gui.method.value.startswith(f"auto → {snap.method}, "), what="auto's pick in the dropdown")
    app.gui.export_csv.value = True
    wait_until(lambda: got and got[-1][0].endswith(".csv"), what="the CSV")
    path = tmp_path / got[-1][0]
    path.write_bytes(got[-1][1])
    traj = read_csv(path)
    assert traj.header["method"].startswith(f"{snap.method} dt=")
    toml = tmp_path / "exported.toml"
    toml.write_text(traj.header["scene toml"] + "\n")
    scene = load_scene(toml)
    assert scene.solver.method == snap.method and scene.solver.dt > 0
    ref = run(build_model(scene), t_end=float(traj.t[-1]), dt_out=0.1)
    assert ref.method == snap.method
    lengths = [k for k, n in enumerate(traj.names) if n in ("X", "Y", "Z", "w_mid") or n.startswith("xi")]
    n = min(len(traj.t), len(ref.t))
    assert n > 30
    np.testing.assert_allclose(traj.t[:n], ref.t[:n], atol=1e-9)
    np.testing.assert_allclose(traj.data[:n, lengths], ref.data[:n, lengths], atol=REPRODUCE_TOL, rtol=0)
