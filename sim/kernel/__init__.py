"""The step of trig / trig4 / trig6, written once in the numba-compilable subset of numpy.

The physics of docs/trig-step.md (paper Eq. 15-17 and 25-28), in
four modules, each importing only those before it:

* :mod:`.common`: the constants and work arrays as NamedTuples (:class:`System`, built once per solver by
  :meth:`tricontact.sim.integrators.trig.ConstrainedTrig.advance_many`; :class:`State`, :class:`Buffers`, ...),
  :func:`_jit` and the 3-vector and rotation helpers;
* :mod:`.points`: the body's point evaluation (``_shapes_at``, one entry per body kind; ``points_at`` at any
  points, with curvatures: the trig runs' output channels) and the feet-on-surface rows (``_rows``);
* :mod:`.forces`: the applied forces (``_applied_force``: drive, moving base, load) and the work along a step
  (``_substep_work``);
* :mod:`.step`: one step's Newton iteration over its closed-form updates (``_step``), a batch of steps
  (``_advance``, the entry point) and the entry at K given states between step ends, looping the step's own
  one-state functions (``at_states``: the dense output's xi, xi_dot, the drive's power).

The phi-function weights of each substep length (``trig_core._Weights``) and the step ends come from Python.
Compiled with ``nogil``, ``error_model="numpy"`` (a zero pivot or the square root of a negative number gives inf
or nan, which Newton's finiteness check turns into a clean failure), no ``fastmath``, and cached (numba's cache,
in ``sim/kernel/__pycache__``; ``NUMBA_CACHE_DIR`` moves it) under a stamp of the whole package,
so that editing any of its modules recompiles what depends on it.  The same functions run uncompiled under
``NUMBA_DISABLE_JIT=1``, without numba, and as the web UI's plain copy while the compiled kernel loads
(:func:`tricontact.sim.kernel.loading.plain_copy`, ``PLAIN``).  Tolerances are passed in, not read as globals
(numba freezes a global at compile time); the package imports nothing of the project.
"""
from .common import (AVAILABLE, IMPORT_ERROR, KIND_NODAL, KIND_SINES, KIND_TRUSS, LAYOUT, LEFT_PLATE, NEWTON,
                     NON_FINITE, OK, REASONS, WEIGHT_NAMES, Base, BaseLaw, Body, Buffers, Carry, Control, Limits,
                     Material, Nodal, Records, Schedule, Sines, State, Surface, System, Tolerances, Truss,
                     surface_of, writable)
from .points import points_at
from .step import _advance, at_states, new_material

__all__ = ["AVAILABLE", "IMPORT_ERROR", "KIND_NODAL", "KIND_SINES", "KIND_TRUSS", "LAYOUT", "LEFT_PLATE", "NEWTON",
           "NON_FINITE", "OK", "REASONS", "WEIGHT_NAMES", "Base", "BaseLaw", "Body", "Buffers", "Carry", "Control",
           "Limits", "Material", "Nodal", "Records", "Schedule", "Sines", "State", "Surface", "System", "Tolerances",
           "Truss", "surface_of", "writable", "_advance", "at_states", "new_material", "points_at"]
