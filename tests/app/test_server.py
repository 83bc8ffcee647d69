"""The server: 127.0.0.1 only, a busy port refused with a hint, clean Ctrl-C stop, URL last."""
import socket
import time

import psutil
import pytest

from tricontact.app.server import PortBusyError, check_port_free, serve

from .cli_process import free_port, interrupt, kill, read_to_url, start_cli


#: The issue's stop budget, s (sim thread, render loop, server).
STOP_BUDGET = 2.0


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


@pytest.mark.timing
def test_cli_serves_prints_the_url_last_and_stops_on_ctrl_c_within_2_s():
    port = free_port()
    proc = start_cli("--port", str(port), "--grid", "21")
    try:
        lines = read_to_url(proc)
        assert lines and lines[-1].endswith(f"http://127.0.0.1:{port}/  (Ctrl-C to stop)"), lines
        time.sleep(1.0)
        took, rc, out, err = interrupt(proc)
        assert took < STOP_BUDGET and rc == 0, (took, rc, err)
        assert "stopped in" in out, out
    finally:
        kill(proc)


def test_cli_busy_port_exits_2_with_a_hint():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        proc = start_cli("--port", str(port))
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "--port" in err and "already in use" in err
