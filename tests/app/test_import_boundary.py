"""The numerical library and the app's model-side modules never import viser."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("modules", ["tricontact.sim", "tricontact.sim, tricontact.app.run_request, tricontact.app.sim_thread, tricontact.app.plate_view, tricontact.app.readouts"])
def test_importing_does_not_import_viser(modules):
    code = f"import sys, {modules}; assert 'viser' not in sys.modules, 'viser imported'"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_importing_the_server_module_does_no_work():
    code = ("import sys, threading, tricontact.app.server, tricontact.app.gui, tricontact.app.scene_writer; "
            "assert threading.active_count() == 1, threading.enumerate()")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout == ""
