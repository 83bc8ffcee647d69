"""The web UI's command as a child process (``python -m tricontact ...``): start it, read to its URL,
interrupt it as Ctrl-C does, and say where it hung when it does not stop (its threads' stacks)."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: Seconds to wait for the command's "serving" line (a cold process imports numpy, scipy, viser).
SERVE_WAIT = 60.0
#: Seconds to wait after SIGINT before taking the stacks of a process that has not stopped (the stop budget
#: is 2 s: this only bounds how long a hang is waited for).
HANG_WAIT = 10.0


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_cli(*args: str) -> subprocess.Popen:
    """``python -m tricontact *args`` from the checkout, unbuffered, with faulthandler on (SIGABRT prints
    every thread's stack to its stderr)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1", PYTHONFAULTHANDLER="1")
    return subprocess.Popen([sys.executable, "-m", "tricontact", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def read_to_url(proc: subprocess.Popen) -> list[str]:
    """The command's stdout lines up to and with its "serving" line (or all it wrote before it ended)."""
    lines = []
    deadline = time.time() + SERVE_WAIT
    while time.time() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip())
        if "serving" in line:
            break
    return lines


def interrupt(proc: subprocess.Popen) -> tuple[float, int, str, str]:
    """Send SIGINT (Ctrl-C) and wait for the process: (seconds it took, exit status, rest of stdout, stderr).
    A process still running after :data:`HANG_WAIT` is aborted and an AssertionError shows its stacks."""
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=HANG_WAIT)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        out, err = proc.communicate(timeout=HANG_WAIT)
        raise AssertionError(f"python -m tricontact still ran {HANG_WAIT:g} s after SIGINT; its stacks:\n{err}"
                             f"\nits stdout:\n{out}") from None
    return time.perf_counter() - t0, proc.returncode, out, err


def kill(proc: subprocess.Popen) -> None:
    """End the process if it still runs (a test's cleanup)."""
    if proc.poll() is None:
        proc.kill()
        proc.wait(5)
