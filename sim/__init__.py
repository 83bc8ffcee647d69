"""tricontact.sim -- one body translating over a flexible body through three moving contacts.

The paper's model of a three-point moving contact (Sec. II-V): a rigid cart on
a flexible plate, a six-DOF hinge between plate node p and cart node q, assumed
modes for the plate, nine position constraints with four contact coordinates xi,
Lagrange multipliers and constraint stabilisation.  numpy and scipy only; no
threads, no UI, no global state.

Typical use::

    from tricontact.sim import load_scene, build_model, run
    traj = run(build_model(load_scene("paper")), t_end=20.0)
    traj["X"], traj["w_mid"]
"""

from .core.version import __version__  # noqa: E402
from .core.errors import (AssemblyError, ContactLeftPlate, InputError, Interrupted, LimitReached,  # noqa: E402
                     NonFiniteState, RunStopped, SceneError, SingularConstraints, StepSizeCollapse)
from .model import Model, build_model  # noqa: E402
from .runner import Simulation, run, sample_times  # noqa: E402
from .scenes.scene import Scene, available_scenes, load_scene  # noqa: E402

__all__ = [
    "AssemblyError", "ContactLeftPlate", "InputError", "Interrupted", "LimitReached", "NonFiniteState", "RunStopped",
    "SceneError", "SingularConstraints", "StepSizeCollapse", "Model", "build_model", "Simulation", "run",
    "sample_times", "Scene", "available_scenes", "load_scene",
]
