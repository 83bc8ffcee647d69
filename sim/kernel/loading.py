"""Which copy of the kernel runs now: the compiled package once this process has it, else, while a background
compile is under way (the web UI: :func:`tricontact.sim.integrators.trig.load_kernel_in_background`), its plain
copy (:func:`plain_copy`), the same source run as Python, which no call waits for."""
from __future__ import annotations

import functools
import importlib
import importlib.util
import sys
from pathlib import Path

#: Whether this process has run the compiled kernel once (compiled it, or loaded it from numba's cache).
ready = False
#: The web UI's background compile: None (not asked), or what runs it (its thread).
background = None


def compiled():
    """The compiled package :mod:`tricontact.sim.kernel` (its first call compiles or loads it)."""
    return importlib.import_module(__package__)


def in_use():
    """The kernel module a call takes now: the plain copy while a background compile is under way and not done,
    else the compiled one (whose first call compiles or loads it)."""
    return plain_copy() if background is not None and not ready else compiled()


@functools.lru_cache(maxsize=1)
def plain_copy():
    """A second, uncompiled copy of the package (the same source, its ``PLAIN`` flag set before its modules run)."""
    folder = Path(__file__).parent
    name = __package__ + "_plain"
    spec = importlib.util.spec_from_file_location(name, folder / "__init__.py",
                                                  submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    module.PLAIN = True
    sys.modules[name] = module              # its modules' relative imports find the copy's own
    spec.loader.exec_module(module)
    return module
