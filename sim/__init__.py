"""tricontact.sim -- one body translating over a flexible body through three moving contacts.

The paper's model of a three-point moving contact (Sec. II-V): a rigid cart on
a flexible plate, a six-DOF hinge between plate node p and cart node q, assumed
modes for the plate, nine position constraints with four contact coordinates xi,
Lagrange multipliers and constraint stabilisation.  numpy, scipy and numba; no
threads, no UI, no global state.

Typical use::

    from tricontact.sim import load_scene, build_model, run
    traj = run(build_model(load_scene("paper")), t_end=20.0)
    traj["X"], traj["w_mid"]

The names below are the public API: what the web UI, the command line, the benchmarks and
users import.  The layers behind them (each a sub-package; they import downward only) are

======================  =====================================================================
``core``                exceptions, rotations, state layouts, saddle-point solve, tolerances
``kernel``              the trigonometric step compiled with numba, its body-kind point evaluations (a leaf)
``scenes``              scenes as data, the one validation pass, the method catalogue
``bodies``              the flexible and moving bodies and their registry
``model``               the constant model of a scene
``contact``             hinge kinematics (Eq. 1-10) and the three moving contacts (Eq. 15-24)
``dynamics``            the equations of motion of each formulation (Eq. 25), assembly
``observables``         output channels, energies, the work of non-conservative sources
``integrators``         the stepper, fixed-step and trigonometric methods
``io``                  trajectory files and plots
``runner``, ``sweep``   a run sampled into a trajectory; parameter sweeps
======================  =====================================================================
"""

from .core.version import __version__
from .core.errors import (AssemblyError, ContactLeftPlate, InputError, Interrupted, LimitReached, NonFiniteState,
                          RunStopped, SceneError, SingularConstraints, StepSizeCollapse, TricontactError)
from .core.rotations import euler123_angles
from .core.state import MODAL, RIGID, ROTATION, TRANSLATION
from .scenes.scene import CartParams, Scene, available_scenes, load_scene, parse_override, parse_value
from .scenes.methods import (FIXED_STEP, FORMULATIONS, HEADLESS_ACCURACY, KERNELS, METHODS, STABILIZATIONS, TRIG_METHODS,
                             AutoPlan, implied_settings, plan_auto)
from .bodies.registry import BODIES, FlexibleBody, body_of
from .bodies.basis import unsplit_mode_count
from .bodies.drive import arrival_time, summary_lines as drive_summary_lines
from .model import Model, build_model
from .contact.constraints import material_points
from .contact.kinematics import cart_points_exact, cart_rotation, mass_centre
from .observables.channels import channel_names, channels, normal_force_events, row
from .observables.base_energy import summary_lines as base_summary_lines
from .observables.energy_balance import external_power, gauss_legendre, net_of_terms, power_terms, work_sources
from .observables.energy_parts import ENERGY_PARTS, energy_parts, mode_energies
from .integrators.trig import load_kernel_in_background, resonance_note
from .io.trajectory import Trajectory, column_selection, read_csv, select_columns, write_csv
from .io.plots import plot_fig4
from .runner import (DEFAULT_ACCURACY, PlannedEnd, Simulation, default_accuracy, estimate_error, planned_end, run,
                     sample_times)

__all__ = [
    "HEADLESS_ACCURACY",
    # errors
    "AssemblyError", "ContactLeftPlate", "InputError", "Interrupted", "LimitReached", "NonFiniteState", "RunStopped",
    "SceneError", "SingularConstraints", "StepSizeCollapse", "TricontactError",
    # scenes and methods
    "CartParams", "Scene", "available_scenes", "load_scene", "parse_override", "parse_value",
    "FIXED_STEP", "FORMULATIONS", "KERNELS", "METHODS", "STABILIZATIONS", "TRIG_METHODS", "AutoPlan",
    "implied_settings", "plan_auto",
    # bodies and the model
    "BODIES", "FlexibleBody", "body_of", "unsplit_mode_count", "Model", "build_model",
    # kinematics and observables of a state
    "MODAL", "RIGID", "ROTATION", "TRANSLATION", "euler123_angles", "material_points", "cart_points_exact", "cart_rotation", "mass_centre",
    "channel_names", "channels", "normal_force_events", "row", "external_power", "gauss_legendre", "net_of_terms", "power_terms",
    "work_sources", "ENERGY_PARTS", "energy_parts", "mode_energies",
    "drive_summary_lines", "base_summary_lines", "resonance_note", "load_kernel_in_background",
    # runs and their files
    "Simulation", "estimate_error", "run", "sample_times", "PlannedEnd", "planned_end", "arrival_time",
    "DEFAULT_ACCURACY", "default_accuracy", "Trajectory", "column_selection", "read_csv", "select_columns",
    "write_csv", "plot_fig4", "__version__",
]
