"""The numerical library and the app's model-side modules never import viser."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("modules", ["sim", "sim, app.run_spec, app.sim_thread, app.plate_view, app.readouts"])
def test_importing_does_not_import_viser(modules):
    code = f"import sys, {modules}; assert 'viser' not in sys.modules, 'viser imported'"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_importing_the_server_module_does_no_work():
    code = ("import sys, threading, app.server, app.gui, app.render; "
            "assert threading.active_count() == 1, threading.enumerate()")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout == ""
