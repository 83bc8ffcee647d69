"""CalculiX (``ccx``) in the tests: where it is missing a test skips, or fails where ``TRICONTACT_REQUIRE_CCX`` is
set (CI sets it and installs ``calculix-ccx``); a module's models made in a folder of its own, with the import's
cache there too (none outside the test's folder)."""
from __future__ import annotations

import contextlib
import os
import shutil

import pytest

#: Set where a missing external program is a failure, not a skip (CI installs them).
REQUIRE_ENV = "TRICONTACT_REQUIRE_CCX"
#: Whether ccx is on PATH.
HAVE_CCX = shutil.which("ccx") is not None
#: A mark for a test that needs ccx: skipped where it is missing, unless :data:`REQUIRE_ENV` is set (then the test
#: runs, and :func:`require_ccx` in it fails).
requires_ccx = pytest.mark.skipif(not HAVE_CCX and not os.environ.get(REQUIRE_ENV),
                                  reason="CalculiX (ccx) is not installed (CI installs it: apt-get install calculix-ccx)")


def require_ccx() -> None:
    """Skip the calling test where ccx is missing, or fail it where :data:`REQUIRE_ENV` is set."""
    if not HAVE_CCX:
        if os.environ.get(REQUIRE_ENV):
            pytest.fail(f"{REQUIRE_ENV} is set but ccx is not on PATH")
        pytest.skip("CalculiX (ccx) is not installed (CI installs it: apt-get install calculix-ccx)")


@contextlib.contextmanager
def ccx_folder(tmp_path_factory, name: str):
    """A module's folder for its CalculiX models (:func:`require_ccx` first), ``TRICONTACT_CACHE_DIR`` in it while
    the block runs."""
    require_ccx()
    folder = tmp_path_factory.mktemp(name)
    env = pytest.MonkeyPatch()
    env.setenv("TRICONTACT_CACHE_DIR", str(folder / "cache"))
    try:
        yield folder
    finally:
        env.undo()
