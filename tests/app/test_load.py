"""The server under load.

* ``python -m tricontact`` binds 127.0.0.1 only by default, survives 200 protocol-level
  connections and stops within 2 s of Ctrl-C afterwards;
* values outside a control's range (or not among a dropdown's options) sent by a
  client are rejected on the server: the simulation does not take them;
* 200 protocol-level connect/disconnect cycles plus one real browser page while the
  simulation runs: no server exception, no leaked thread, the simulation keeps pace.

The protocol-level client speaks viser 1.1.1's wire format (msgpack + zstd frames,
``viser-v1.1.1`` subprotocol; see the project's notes on viser), all on 127.0.0.1.
"""
from __future__ import annotations

import logging
import math
import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import msgspec
import psutil
import pytest
import viser
import zstandard
from websockets.sync.client import connect

from tricontact.app.gui import (ETA1_LABEL, EXAGGERATION_LABEL, MASS_LABEL, MODES_LABEL, STIFFNESS_LABEL,
                                TIME_SCALE_LABEL, canonical)

from .browser import launch, open_page, require_browser
from .cli_process import free_port, interrupt, kill, read_to_url, start_cli
from .conftest import wait_until

#: Connect/disconnect cycles of the churn (the issue's figure).
CHURN_CONNECTIONS = 200
#: Clients churning at once (a few at a time: 2 cores, one of them busy with the browser).
CHURN_PARALLEL = 4
#: Longest any one websocket operation may take, s (bounds every loop below).
WS_TIMEOUT = 10.0
#: Share of wall clock x time scale the simulation must achieve over the churn (the issue: "keeps its pace").
PACE_FRACTION = 0.8
#: The issue's stop budget after Ctrl-C, s.
STOP_BUDGET = 2.0
#: Largest size viser's GUI-callback pool can reach, threads (ThreadPoolExecutor(max_workers=32) in viser).
VISER_POOL_MAX = 32
#: Plate grid of the in-process apps, vertices per side (small: the page load, not the mesh, is tested).
GRID = 21

CAMERA = {"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [-10.0, -30.0, 20.0],
          "fov": 1.0, "near": 0.01, "far": 1000.0, "image_height": 480, "image_width": 640,
          "look_at": [12.5, 12.5, 0.0], "up_direction": [0.0, 0.0, 1.0]}


def decode_frame(buf: bytes) -> list[dict]:
    """The messages of one viser frame (binary buffers left out; only GUI messages are read here).
    A decompressor per call: they are not safe to share between the churning threads."""
    raw, comp = int.from_bytes(buf[0:8], "little"), int.from_bytes(buf[8:16], "little")
    data = msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(buf[16:16 + comp], max_output_size=raw))
    return data["messages"]


class ProtocolClient:
    """A viser client without a browser: registers with a camera message, reads GUI messages."""

    def __init__(self, port: int, register: bool = True):
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                          max_size=None, open_timeout=WS_TIMEOUT, close_timeout=1.0)
        self.controls: dict[str, dict] = {}
        if register:
            self.ws.send(msgspec.msgpack.encode(CAMERA))

    def read(self, timeout: float = WS_TIMEOUT) -> list[dict]:
        """The messages of the next frame (empty on a text frame)."""
        frame = self.ws.recv(timeout=timeout)
        msgs = decode_frame(frame) if isinstance(frame, bytes) else []
        for m in msgs:
            if m.get("type") in ("GuiSliderMessage", "GuiDropdownMessage"):
                self.controls[m["props"]["label"]] = m
        return msgs

    def read_controls(self, labels, timeout: float = WS_TIMEOUT) -> dict[str, dict]:
        deadline = time.perf_counter() + timeout
        while not set(labels) <= set(self.controls):
            if time.perf_counter() > deadline:
                raise AssertionError(f"controls {set(labels) - set(self.controls)} not received")
            self.read(timeout=max(0.1, deadline - time.perf_counter()))
        return self.controls

    def send_value(self, label: str, value) -> None:
        self.ws.send(msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": self.controls[label]["uuid"],
                                             "updates": {"value": value}}))

    def close(self, abrupt: bool = False) -> None:
        if abrupt:                      # drop the TCP connection without a closing handshake
            self.ws.socket.shutdown(socket.SHUT_RDWR)
        self.ws.close()


def churn_once(port: int, k: int) -> None:
    """One connect/disconnect cycle; every fourth only connects, every fourth drops the socket."""
    c = ProtocolClient(port, register=k % 4 != 1)
    try:
        if k % 4 != 1:
            c.read()                    # the state replay has started
    finally:
        c.close(abrupt=k % 4 == 3)


def churn(port: int, n: int = CHURN_CONNECTIONS, parallel: int = CHURN_PARALLEL) -> int:
    """``n`` connect/disconnect cycles, ``parallel`` at a time; returns how many completed."""
    with ThreadPoolExecutor(parallel, thread_name_prefix="churn") as pool:
        return sum(1 for f in [pool.submit(churn_once, port, k) for k in range(n)] if f.result() is None)


#: Loggers of this test's own clients (an abruptly dropped socket makes them complain), not the server's.
CLIENT_LOGGERS = ("websockets.client",)


class ErrorLog(logging.Handler):
    """Collects log records at WARNING and above from every logger but the test clients'
    (the server's: viser, websockets.server, asyncio)."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.records: list[str] = []

    def emit(self, record):
        if not record.name.startswith(CLIENT_LOGGERS):
            self.records.append(f"{record.name}: {record.getMessage()}")


@pytest.fixture
def error_log():
    handler = ErrorLog()
    root = logging.getLogger()
    old_level = root.level
    root.addHandler(handler)
    root.setLevel(min(old_level, logging.WARNING) or logging.WARNING)
    yield handler
    root.removeHandler(handler)
    root.setLevel(old_level)


def _server_errors(text: str) -> list[str]:
    """Lines of captured stderr that show an exception (viser prints pool-thread tracebacks there)."""
    return [ln for ln in text.splitlines() if "Traceback" in ln or "Task failed" in ln or "Error" in ln]


# ---- out-of-range values from a client -----------------------------------------------------------------
def test_out_of_range_values_from_a_client_are_rejected(make_app, capfd, error_log):
    app = make_app(grid=GRID)
    wait_until(lambda: app.runner.latest().run_id >= 1 and app.runner.latest().t > 0.5, what="first run")
    g, first = app.gui, app.runner.latest()
    before = [(h, h.value) for h in (g.time_scale, g.eta1, g.mass, g.stiffness, g.modes, g.exaggeration,
                                     g.preset, g.method, g.other_mode)]
    c = ProtocolClient(app.port)
    try:
        c.read_controls([MASS_LABEL, ETA1_LABEL, STIFFNESS_LABEL, MODES_LABEL, TIME_SCALE_LABEL,
                         EXAGGERATION_LABEL, "Preset", "Integrator", "Other mode"])
        bad = [(MASS_LABEL, 1e6), (MASS_LABEL, -5.0), (MASS_LABEL, math.nan), (MASS_LABEL, math.inf),
               (ETA1_LABEL, 1e4), (STIFFNESS_LABEL, 50.0), (MODES_LABEL, 10**6), (MODES_LABEL, 0),
               (TIME_SCALE_LABEL, 9.0), (TIME_SCALE_LABEL, math.nan), (EXAGGERATION_LABEL, 1e9),
               (EXAGGERATION_LABEL, -math.inf), ("Preset", "no such preset"), ("Integrator", "euler"),
               ("Other mode", "eta99 (9,9)")]
        for label, value in bad:
            c.send_value(label, value)
        time.sleep(1.0)                                   # every callback has run (they take ms)
        snap = app.runner.latest()
        assert snap.run_id == first.run_id, "a rejected value restarted the run"
        assert snap.model is first.model and snap.error is None
        assert snap.time_scale == pytest.approx(first.time_scale)
        # Put back on the server (and sent to the clients).  A Method dropdown may meanwhile have been
        # relabelled with what ran ("auto" -> "auto → trig4, dt 0.1 s"): the same value, so compare values.
        for h, v in before:
            assert canonical(h.value) == canonical(v), (h.label, h.value, v)
        # A valid value sent after them is taken, and only that one.
        c.send_value(MASS_LABEL, 55.0)
        snap = wait_until(lambda: (s := app.runner.latest()).run_id > first.run_id and s, what="mass 55 run")
        time.sleep(0.5)
        snap = app.runner.latest()
        assert snap.run_id == first.run_id + 1 and snap.model.mass == 55.0
        sc, sc0 = snap.model.scene, first.model.scene
        assert (sc.plate.youngs_modulus, sc.plate.modes, sc.initial.eta, sc.solver.method) == \
               (sc0.plate.youngs_modulus, sc0.plate.modes, sc0.initial.eta, sc0.solver.method)
    finally:
        c.close()
    assert not _server_errors(capfd.readouterr().err)
    assert not error_log.records, error_log.records


# ---- churn with a real browser while the simulation runs -------------------------------------------------
def test_churn_of_200_connections_and_a_browser_while_the_simulation_runs(make_app, capfd, error_log):
    require_browser()
    from playwright.sync_api import sync_playwright

    threads_before = set(threading.enumerate())
    app = make_app(grid=GRID)
    wait_until(lambda: app.runner.latest().run_id >= 1 and app.runner.latest().t > 0.5, what="first run")
    with sync_playwright() as p:
        browser = launch(p)
        try:
            ctx, page, page_errors = open_page(browser, app.url)
            wait_until(lambda: len(app.server.get_clients()) == 1, what="the page to register")
            threads_loaded = set(threading.enumerate())

            s0, w0 = app.runner.latest().t, time.perf_counter()
            run0 = app.runner.latest().run_id
            done = churn(app.port)
            s1, w1 = app.runner.latest().t, time.perf_counter()
            snap = app.runner.latest()

            assert done == CHURN_CONNECTIONS
            assert snap.run_id == run0 and snap.error is None and app.runner.alive and app.scene_writer.alive
            assert app.scene_writer._error is None
            pace = (s1 - s0) / ((w1 - w0) * snap.time_scale)
            with capfd.disabled():
                print(f"\nchurn: {done} connections in {w1 - w0:.1f} s with a browser page; simulated "
                      f"{s1 - s0:.1f} s = {pace:.2f} of wall x time scale {snap.time_scale:g}")
            assert pace >= PACE_FRACTION, pace
            # The page is still live: its status line moves on after the churn.
            t_page = page.evaluate("() => document.body.innerText.match(/t = ([0-9.]+) s/)[1]")
            page.wait_for_function(f"() => {{ const m = document.body.innerText.match(/t = ([0-9.]+) s/); "
                                   f"return m && parseFloat(m[1]) > {float(t_page)}; }}")
            wait_until(lambda: len(app.server.get_clients()) == 1, what="churned clients to be gone")
            new = set(threading.enumerate()) - threads_loaded
            pool = [t for t in threading.enumerate() if t.name.startswith("ThreadPoolExecutor")]
            assert all(t.name.startswith("ThreadPoolExecutor") for t in new), new   # only viser's pool grows
            assert len(pool) <= VISER_POOL_MAX
            assert not page_errors, page_errors
            ctx.close()
        finally:
            browser.close()
    app.close()
    wait_until(lambda: not (set(threading.enumerate()) - threads_before), timeout=5.0,
               what=f"threads to end: {set(threading.enumerate()) - threads_before}")
    assert not _server_errors(capfd.readouterr().err)
    assert not error_log.records, error_log.records


# ---- python -m tricontact: loopback by default, churn, Ctrl-C ---------------------------------------------------
@pytest.mark.timing
def test_cli_binds_loopback_by_default_survives_churn_and_stops_on_ctrl_c_within_2_s():
    port = free_port()
    proc = start_cli("--port", str(port), "--grid", str(GRID))
    try:
        lines = read_to_url(proc)
        assert lines and f"http://127.0.0.1:{port}/" in lines[-1], lines
        listening = [c for c in psutil.Process(proc.pid).net_connections(kind="inet")
                     if c.status == psutil.CONN_LISTEN]
        assert listening and all(c.laddr.ip == "127.0.0.1" for c in listening), listening   # no --host given
        assert churn(port) == CHURN_CONNECTIONS
        c = ProtocolClient(port)                            # still serving: a new client gets the controls
        c.read_controls([MASS_LABEL])
        c.close()
        stop, rc, out, err = interrupt(proc)
        print(f"python -m tricontact stopped {stop:.2f} s after SIGINT (after {CHURN_CONNECTIONS} connections)")
        assert stop < STOP_BUDGET and rc == 0, (stop, rc, err)
        assert "stopped in" in out and not _server_errors(err), err
    finally:
        kill(proc)
