"""Exceptions raised by the simulator.

Two families:

* ``InputError`` and its subclasses are raised *before* a run, when a scene or an
  option is wrong.  Each names the offending parameter and shows its value.
* ``RunStopped`` and its subclasses describe why a run had to stop *during*
  integration (a foot leaving the plate, a singular constraint Jacobian, a
  non-finite state, a collapsing step).  The runner catches them, keeps the
  trajectory up to that time and reports the reason with the time.
"""
from __future__ import annotations


class TricontactError(Exception):
    """Base class of every error this package raises on purpose."""


class InputError(TricontactError, ValueError):
    """A parameter has a value the model cannot use.

    Parameters
    ----------
    parameter : str
        Dotted scene key or option name, e.g. ``"cart.mass"``.
    value : object
        The offending value, shown with ``repr``.
    reason : str
        What is wrong with it.
    """

    def __init__(self, parameter: str, value: object, reason: str):
        self.parameter = parameter
        self.value = value
        self.reason = reason
        super().__init__(f"{parameter} = {value!r}: {reason}")


class SceneError(InputError):
    """A scene parameter is invalid (checked once, when the scene is loaded)."""


class AssemblyError(InputError):
    """The initial configuration could not be assembled onto the constraints."""


class RunStopped(TricontactError):
    """A run had to stop at simulated time ``t`` for the reason in the message."""

    def __init__(self, t: float, reason: str):
        self.t = float(t)
        self.reason = reason
        super().__init__(f"stopped at t = {self.t:.6g} s: {reason}")


class ContactLeftPlate(RunStopped):
    """A contact point's material coordinates left the plate (0..a, 0..b)."""


class FootLiftsOff(RunStopped):
    """A unilateral contact (``rails.unilateral``): a foot's normal force would turn tensile, so it lifts off."""


class SingularConstraints(RunStopped):
    """The constraint Jacobian lost rank (the constraints no longer fix the cart)."""


class NonFiniteState(RunStopped):
    """The state or its derivative became NaN or infinite."""


class StepSizeCollapse(RunStopped):
    """The adaptive step size fell below what floating point can resolve."""


class LimitReached(RunStopped):
    """The run reached its step-count or wall-time limit before ``t_end``."""


class Interrupted(RunStopped):
    """The run was interrupted from outside (a signal, or a stop request)."""

    def __init__(self, t: float, reason: str):
        super().__init__(t, reason)
        self.args = (f"interrupted at t = {self.t:.6g} s: {reason}",)
