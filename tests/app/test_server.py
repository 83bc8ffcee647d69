"""The server: 127.0.0.1 only, a busy port refused with a hint, clean Ctrl-C stop, URL last."""
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from tricontact.app.server import PortBusyError, check_port_free, serve


ROOT = Path(__file__).resolve().parents[2]
#: The issue's stop budget, s (sim thread, render loop, server).
STOP_BUDGET = 2.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_listens_on_loopback_only(make_app):
    app = make_app()
    conns = [c for c in psutil.Process().net_connections(kind="inet")
             if c.status == psutil.CONN_LISTEN and c.laddr.port == app.port]
    assert conns and all(c.laddr.ip == "127.0.0.1" for c in conns), conns
    assert app.url == f"http://127.0.0.1:{app.port}/"


def test_share_button_is_hidden(make_app, monkeypatch):
    from viser._gui_api import GuiApi

    calls = []
    original = GuiApi.configure_theme

    def spy(self, **kwargs):
        calls.append(kwargs)
        return original(self, **kwargs)

    monkeypatch.setattr(GuiApi, "configure_theme", spy)
    make_app(grid=11)
    assert calls and all(c.get("show_share_button") is False for c in calls)


def test_a_busy_port_is_refused_with_a_hint(make_app, capsys, paper_scene):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(PortBusyError, match="--port"):
            check_port_free("127.0.0.1", port)
        with pytest.raises(PortBusyError):
            make_app(port=port)
        assert serve(paper_scene, port=port) == 2
        err = capsys.readouterr().err
        assert f"--port = {port}" in err and "already in use" in err and f"--port {port + 1}" in err


def _start_cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "tricontact", *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


@pytest.mark.timing
def test_cli_serves_prints_the_url_last_and_stops_on_ctrl_c_within_2_s():
    port = free_port()
    proc = _start_cli("--port", str(port), "--grid", "21")
    try:
        lines = []
        deadline = time.time() + 60
        while time.time() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line.rstrip())
            if "serving" in line:
                break
        assert lines and lines[-1].endswith(f"http://127.0.0.1:{port}/  (Ctrl-C to stop)"), lines
        time.sleep(1.0)
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=10)
        assert time.perf_counter() - t0 < STOP_BUDGET
        assert rc == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


def test_cli_busy_port_exits_2_with_a_hint():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        proc = _start_cli("--port", str(port))
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "--port" in err and "already in use" in err
