"""Scenes as data: a scene file fully defines a run.

A scene is a TOML file (``sim/scenes/<name>.toml`` ships with the package) loaded
into the frozen :class:`Scene` dataclass tree.  ``load_scene(name_or_path,
overrides)`` applies ``KEY=VALUE`` overrides (dotted keys, TOML values) and
checks every parameter once; a bad value raises :class:`~tricontact.sim.core.errors.SceneError`
naming the key and showing the value.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping


from ..core.errors import SceneError
from .validate import validate


def key(default: Any, unit: str, doc: str, **kw: Any) -> Any:
    """A scene key: a dataclass field with its default, unit and one-line description.

    Parameters
    ----------
    default : object
        The key's default value; a dict or list is copied for every instance (``default_factory``).
    unit : str
        SI unit of the value, ``"-"`` for a dimensionless number, a flag or a name.
    doc : str
        What the key sets, in one or two sentences (the scene-file reference prints it).
    **kw
        Passed on to :func:`dataclasses.field`.

    Returns
    -------
    dataclasses.Field
        The field, with ``metadata = {"unit": unit, "doc": doc}``.
    """
    metadata = {"unit": unit, "doc": doc}
    if isinstance(default, (dict, list)):
        return field(default_factory=lambda: type(default)(default), metadata=metadata, **kw)
    return field(default=default, metadata=metadata, **kw)


@dataclass(frozen=True)
class PlateParams:
    """The flexible body: the paper's plate (Sec. V), an FE plate, a mode file or the MT's truss."""

    length_x: float = key(25.0, "m", "Side a of the plate along b1's x (the truss: its length L, clamped at x = 0).")
    length_y: float = key(25.0, "m", "Side b of the plate along b1's y (the truss: the width of its rail face).")
    thickness: float = key(0.01, "m", "Plate thickness h.")
    density: float = key(2770.0, "kg/m^3", "Mass density mu of the plate material.")
    youngs_modulus: float = key(6.9e10, "Pa", "Young's modulus E of the plate material.")
    poisson_ratio: float = key(0.3, "-", "Poisson's ratio nu of the plate material.")
    modes: int = key(4, "-", "Number of modes kept: the N lowest, ordered by (i^2 + k^2, -i) on the analytic plate "
                     "(4: (1,1), (2,1), (1,2), (2,2)).")
    frozen: bool = key(False, "-", "true holds the modal amplitudes at their initial values (a rigid, deformed plate).")
    basis: str = key("analytic", "-", "Modal basis: analytic (simply supported sine modes, Eq. 27-28), fe "
                     "(Bogner-Fox-Schmit finite elements), file (plate.mode_file) or truss (the MT's truss, [truss]).")
    fe_elements: int = key(16, "-", "Elements per side of the FE mesh (plate.basis = \"fe\").")
    edges: str = key("simply_supported", "-", "Edge condition of the FE plate: simply_supported, clamped or free "
                     "(plate.basis = \"fe\" only).")
    mode_file: str = key("", "-", "Path (from the working directory, else from the scene file's folder) of "
                         "the modes that plate.basis = \"file\" reads: an .npz of nodal modes, or a .frd, .vtu "
                         "or .xdmf shell mesh (docs/fe-import.md).")
    mode_file_youngs_modulus: float = key(0.0, "Pa", "Young's modulus the modes of plate.mode_file belong to: their "
                                          "frequencies are scaled by sqrt(plate.youngs_modulus / it) (shapes and mass "
                                          "normalisation unchanged); 0 takes plate.youngs_modulus (the file's "
                                          "frequencies as they are); unused by the other bases.")


@dataclass(frozen=True)
class CartParams:
    """The body that translates: the paper's rigid cart, or a rigid deck on three flexible legs (cart.modes > 0)."""

    mass: float = key(100.0, "kg", "Cart mass (a flexible cart: deck and legs together).")
    inertia: tuple[float, float, float] = key((100.0, 100.0, 100.0), "kg m^2",
                                              "Principal inertias Ixx, Iyy, Izz about the mass centre, in b2.")
    leg_a: tuple[float, float, float] = key((-2.0, -2.0, -1.0), "m", "Contact point A2 (on rail 1) in the cart frame b2.")
    leg_b: tuple[float, float, float] = key((2.0, -2.0, -1.0), "m",
                                            "Contact point B2 (on rail 1) in b2; shares y and z with A2.")
    leg_c: tuple[float, float, float] = key((0.0, 2.0, -1.0), "m", "Contact point C2 (free over the plate) in b2.")
    modes: int = key(0, "-", "Leg modes kept of a flexible cart (tricontact.sim.bodies.flexible_cart); 0 is the "
                     "paper's rigid cart and the leg keys below are unused.")
    leg_length: float = key(1.0, "m", "Leg length, hip (on the deck) to foot, along b23.")
    leg_mass: float = key(2.0, "kg", "Mass of each leg, lumped at its element nodes (part of cart.mass).")
    leg_bending_stiffness: float = key(2.5, "N m^2", "Bending stiffness EI of each leg, in both bending planes.")
    leg_axial_stiffness: float = key(math.inf, "N", "Axial stiffness EA of each leg (inf: rigid along the leg, "
                                     "no axial modes).")
    leg_elements: int = key(8, "-", "Euler-Bernoulli beam elements per leg.")
    start_deflected: bool = key(True, "-", "true starts the legs at rest at their quasi-static deflection under the "
                                "initial loads; false starts them undeformed.")
    frame: str = key("deck", "-", "Reference frame b2 of a flexible cart: deck (the legs' modes clamped to the deck, "
                     "the exact lumped model) or mean (the mean axes and free-free modes, the linear floating-frame "
                     "model of the inertial formulation and the trigonometric methods).")


@dataclass(frozen=True)
class HingeParams:
    """The six-DOF hinge between node p on the plate and node q on the cart (Eq. 1-10)."""

    p_node: tuple[float, float, float] = key((8.0, 8.0, 0.0), "m", "Node p on the plate, material coordinates in b1.")
    q_node: tuple[float, float, float] = key((-2.0, 0.0, 0.0), "m", "Node q on the cart, in b2.")
    p_frame: str = key("euler123", "-", "Parametrisation of the p frame's elastic rotation: euler123 or exp "
                       "(the exponential map).")


@dataclass(frozen=True)
class RailParams:
    """The rails: material lines of the plate the contacts run on (Eq. 15-17)."""

    rail1_y: float = key(15.0, "m", "Material line y of rail 1, carrying A and B (direction n1 = b11); in planar mode "
                         "the initial y of A1 and B1.")
    rail2_y: float = key(19.0, "m", "Material line y of rail 2, drawn under C (C is free in the plane).")
    mode: str = key("rails", "-", "Contact model: rails (the paper: A and B on rail 1, one rigid DOF along it) or "
                    "planar (A, B, C free over the plate: the cart in x, y and yaw; tricontact.sim.contact.planar).")
    unilateral: bool = key(False, "-", "true: the contacts push but cannot pull, and a foot whose normal force would "
                           "turn tensile lifts off and stops the run; false: bilateral (the paper).")


@dataclass(frozen=True)
class InitialParams:
    """Initial conditions: ``eta`` and ``eta_dot`` map mode number (1-based) to value.

    In the file they are the keys ``etaN`` and ``eta_dotN`` (``eta1 = -20.0``); modes not given start at 0.
    """

    eta: Mapping[int, float] = key({1: -20.0}, "sqrt(kg) m", "Initial modal amplitudes, keys etaN (N = 1..plate.modes; "
                                   "a truss's torsion modes in sqrt(kg m^2) rad); others 0. With initial.static, the "
                                   "first guess of the static deflection.")
    eta_dot: Mapping[int, float] = key({}, "sqrt(kg) m/s", "Initial modal rates, keys eta_dotN; others 0.")
    a1_x: float = key(10.0, "m", "Material x of contact A1 on rail 1 at t = 0.")
    cart_speed: float = key(0.0, "m/s", "Initial speed of A along rail 1 (rails mode).")
    cart_vx: float = key(0.0, "m/s", "Planar mode: initial mass-centre velocity along b1's x.")
    cart_vy: float = key(0.0, "m/s", "Planar mode: initial mass-centre velocity along b1's y.")
    yaw_rate: float = key(0.0, "rad/s", "Planar mode: initial angular velocity about b1's z.")
    static: bool = key(False, "-", "true starts the plate (and a flexible cart's legs) at rest in their static "
                       "deflection under the loads, the cart held at its station "
                       "(tricontact.sim.dynamics.assembly.settle_static).")


@dataclass(frozen=True)
class SolverParams:
    """The integrator, its stabilisation and formulation (tricontact.sim.scenes.methods)."""

    method: str = key("auto", "-", "Integrator: auto (the cheapest method and step for solver.accuracy, else DOP853), "
                      "a scipy method, rk4, midpoint, nullspace, trig, trig4 or trig6.")
    tol: float = key(1e-9, "-", "Local relative error tolerance of the adaptive (scipy) methods; the absolute "
                     "tolerance scales with it.")
    accuracy: float = key(0.0, "m", "Global error target on X, Y, Z and w_mid over the run, from which auto picks "
                          "method and step (0: no target; auto then runs DOP853 at solver.tol).")
    stabilization: str = key("projection", "-", "Constraint stabilisation: none, baumgarte, projection (geometric "
                             "constraint control after every step) or energy (projection plus energy control).")
    formulation: str = key("eliminated", "-", "Equations of motion: eliminated (the paper's approach 1), augmented "
                           "(approach 2) or inertial (the cart a free rigid body).")
    dt: float = key(0.0, "s", "Step of the fixed-step methods (0: not set; the trigonometric methods then plan it).")
    baumgarte_alpha: float = key(1.0, "1/s", "Baumgarte's velocity gain alpha (solver.stabilization = \"baumgarte\").")
    baumgarte_beta: float = key(1.0, "1/s", "Baumgarte's position gain beta (solver.stabilization = \"baumgarte\").")
    small_angle: bool = key(False, "-", "true runs the paper's small-angle kinematics (Sec. V) instead of the exact.")
    max_steps: int = key(2_000_000, "-", "Most integrator steps of a run; beyond, it stops (LimitReached).")
    max_wall_time: float = key(3600.0, "s", "Most wall-clock time of a run; beyond, it stops (LimitReached).")
    kernel: str = key("auto", "-", "The step of trig, trig4 and trig6: auto or numba, both compiled "
                      "(tricontact.sim.kernel; auto's web-UI steps run its plain source until "
                      "the compiled one is loaded).")
    trig_filter: str = key("none", "-", "Contact filter of the trigonometric methods: none, or average (a mode with "
                           "dt Omega >= pi seen by its step mean).")


@dataclass(frozen=True)
class TrussParams:
    """The Mobile Transporter's truss (``plate.basis = "truss"``, :mod:`tricontact.sim.bodies.truss`).

    The truss's extent comes from [plate]: ``length_x`` its length L (clamped at x = 0),
    ``length_y`` the width of its rail face; [plate]'s material keys are unused then.
    """

    boundary: str = key("cantilever", "-", "Boundary conditions: cantilever (clamped at x = 0, free at x = L).")
    mass_per_length: float = key(1000.0, "kg/m", "Mass per length mu of the truss.")
    polar_inertia_per_length: float = key(4000.0, "kg m", "Polar inertia per length J_p about the beam axis.")
    bending_stiffness_z: float = key(3.0e9, "N m^2", "Bending stiffness EI for deflection normal to the rail face.")
    bending_stiffness_y: float = key(4.0e9, "N m^2", "Bending stiffness EI for deflection across the face, in its plane.")
    torsional_stiffness: float = key(1.5e8, "N m^2", "Torsional stiffness GJ.")
    axis_depth: float = key(2.25, "m", "Depth of the beam axis below the rail face.")
    damping_ratio: float = key(0.0, "-", "Modal damping ratio zeta of every truss mode.")


@dataclass(frozen=True)
class DriveParams:
    """The MT's translation controller acting through the LDU at contact A (:mod:`tricontact.sim.bodies.drive`)."""

    enabled: bool = key(False, "-", "true drives contact A along rail 1 (the keys below apply).")
    target: float = key(10.0, "m", "Final station of the trapezoidal profile: material x of A1 (s).")
    t_start: float = key(0.0, "s", "Start of the move.")
    top_speed: float = key(0.025, "m/s", "Top speed of the trapezoidal profile.")
    acceleration: float = key(0.0025, "m/s^2", "Acceleration of the trapezoidal profile.")
    kp: float = key(0.0, "N/m", "Proportional gain of the PD law.")
    kd: float = key(0.0, "N s/m", "Derivative gain of the PD law.")
    feedforward_mass: float = key(0.0, "kg", "Mass multiplying the reference acceleration (the feed-forward).")
    max_force: float = key(100.0, "N", "Actuator saturation: |F| <= max_force.")
    settle_tolerance: float = key(0.00254, "m", "|s - target| bound of \"settled\" (0.1 in).")
    settle_speed: float = key(0.001, "m/s", "|s_dot| bound of \"settled\".")
    settle_hold: float = key(10.0, "s", "How long \"settled\" must hold before the run ends.")
    mode: str = key("controlled", "-", "controlled (the PD law drives A along the rail) or prescribed (s = xi1 "
                    "follows the profile exactly: a rheonomic constraint whose multiplier is the drive force).")
    profile: str = key("trapezoid", "-", "Reference: trapezoid (target, t_start, top_speed, acceleration) or constant "
                       "(s = initial.a1_x + speed t from t = 0; output.t_end bounds the travel).")
    speed: float = key(0.0, "m/s", "Speed of the constant profile (signed: < 0 travels toward x = 0).")
    end_station: float = key(0.0, "m", "Where a constant travel ends: A1's material x at which the cart stops "
                             "(0: no end).")


@dataclass(frozen=True)
class LoadParams:
    """Applied loads (:mod:`tricontact.sim.bodies.load`); zero in the paper's scenes.

    ``force`` (N, components in b1) acts on the cart at its mass centre, constant;
    ``gravity`` (m/s^2, b1) acts on the cart (m g at its mass centre; on a flexible cart on
    each of its lumped masses) and on the plate's own mass (its modal self-weight).
    """

    force: tuple[float, float, float] = key((0.0, 0.0, 0.0), "N", "Constant force on the cart at its mass centre, "
                                            "components in b1.")
    gravity: tuple[float, float, float] = key((0.0, 0.0, 0.0), "m/s^2", "Gravitational acceleration in b1, on the cart "
                                              "and on the plate's own mass (its modal self-weight).")


@dataclass(frozen=True)
class OutputParams:
    """What a run samples."""

    t_end: float = key(100.0, "s", "Simulated time of the run.")
    dt_out: float = key(0.1, "s", "Output sample interval.")
    end: str = key("t_end", "-", "What ends a run: t_end (at output.t_end) or arrival (the drive's travel done, "
                   "plus output.after_arrival; tricontact.sim.runner.planned_end).")
    after_arrival: float = key(0.0, "s", "Free vibration after the arrival before an output.end = arrival run ends.")


@dataclass(frozen=True)
class BaseParams:
    """A prescribed rigid motion of the plate's base frame b1 (:mod:`tricontact.sim.bodies.base_motion`, Eq. 18).

    Rotation about the fixed axis ``rotation_axis`` through ``rotation_centre`` at
    ``rotation_rate`` + ``rotation_acceleration`` t; translation along the inertial
    ``translation_direction`` by ``translation_law``.
    """

    motion: str = key("none", "-", "none (the paper: plate fixed to ground), rotation, translation or "
                      "rotation+translation.")
    rotation_axis: tuple[float, float, float] = key((0.0, 0.0, 1.0), "-", "Axis of the rotation (b1 at t = 0; "
                                                    "normalised).")
    rotation_centre: tuple[float, float, float] = key((12.5, 12.5, 0.0), "m", "A point of the rotation axis "
                                                      "(b1 at t = 0).")
    rotation_rate: float = key(0.0, "rad/s", "Rotation rate at t = 0.")
    rotation_acceleration: float = key(0.0, "rad/s^2", "Constant angular acceleration about the axis.")
    translation_law: str = key("constant_acceleration", "-", "constant_acceleration (translation_velocity, "
                               "translation_acceleration) or sinusoid (s = A sin(2 pi f t)).")
    translation_direction: tuple[float, float, float] = key((1.0, 0.0, 0.0), "-", "Inertial direction of the "
                                                            "translation (normalised).")
    translation_velocity: float = key(0.0, "m/s", "Translation speed at t = 0 (constant_acceleration).")
    translation_acceleration: float = key(0.0, "m/s^2", "Translation acceleration (constant_acceleration).")
    translation_amplitude: float = key(0.0, "m", "Amplitude A of the sinusoid.")
    translation_frequency: float = key(0.0, "Hz", "Frequency f of the sinusoid.")


@dataclass(frozen=True)
class Scene:
    """A whole run's configuration: the top-level keys and one section per dataclass (``scene.cart.mass``).

    Frozen: a changed parameter is a new scene (:meth:`replace`).  Built by :func:`load_scene` or
    :func:`scene_from_dict`, which validate it once.  Every key, with its unit, default and bounds, is listed on
    the documentation's scene-file page, generated from these dataclasses' field metadata (:func:`key`).

    Attributes
    ----------
    plate, cart, hinge, rails, initial, solver, output, truss, drive, base, load
        The sections (:class:`PlateParams`, :class:`CartParams`, ...), each a frozen dataclass of its keys.
    """

    name: str = key("paper", "-", "Name of the scene (written into every CSV header).")
    description: str = key("", "-", "One line saying what the scene shows.")
    plate: PlateParams = PlateParams()
    cart: CartParams = CartParams()
    hinge: HingeParams = HingeParams()
    rails: RailParams = RailParams()
    initial: InitialParams = InitialParams()
    solver: SolverParams = SolverParams()
    output: OutputParams = OutputParams()
    truss: TrussParams = TrussParams()
    drive: DriveParams = DriveParams()
    base: BaseParams = BaseParams()
    load: LoadParams = LoadParams()

    def replace(self, **overrides: Any) -> "Scene":
        """A new scene with dotted keys replaced, validated again.

        Parameters
        ----------
        **overrides
            Dotted keys (``"cart.mass"``, ``"initial.eta1"``) to values, e.g.
            ``scene.replace(**{"cart.mass": 50.0})``.

        Returns
        -------
        Scene
            The new scene; this one is unchanged (frozen).

        Raises
        ------
        SceneError
            An unknown key or a bad value, named.
        """
        data = scene_to_dict(self)
        for key, value in overrides.items():
            _set_dotted(data, key, value)
        return scene_from_dict(data)

    def to_toml(self) -> str:
        """The scene as TOML text, every key written (round-trips through :func:`load_scene`).

        Returns
        -------
        str
            The text a scene file holds; a CSV's header keeps it as the run's configuration.
        """
        return _dict_to_toml(scene_to_dict(self))


_SECTIONS = {
    "plate": PlateParams,
    "cart": CartParams,
    "hinge": HingeParams,
    "rails": RailParams,
    "initial": InitialParams,
    "solver": SolverParams,
    "output": OutputParams,
    "truss": TrussParams,
    "drive": DriveParams,
    "base": BaseParams,
    "load": LoadParams,
}


def available_scenes() -> list[str]:
    """Names of the scenes shipped inside the package (``sim/scenes/*.toml``), sorted.

    Returns
    -------
    list of str
        E.g. ``["moving-load", "mt-truss", "paper", ...]``; each loads with :func:`load_scene`.
    """
    return sorted(p.name[:-5] for p in resources.files("tricontact.sim.scenes").iterdir() if p.name.endswith(".toml"))


def load_scene(name_or_path: str | Path = "paper", overrides: Mapping[str, Any] | None = None) -> Scene:
    """Load a shipped scene by name, or a TOML file by path, then apply overrides and validate it once.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped scene's name (:func:`available_scenes`) or the path of a TOML file (a name ending in
        ``.toml``, or any existing path). Keys left out take their defaults (the paper's numbers).
    overrides : mapping of str to object, optional
        Dotted keys (``"cart.mass"``, ``"initial.eta1"``) to values, SI units; string values are parsed as
        TOML values (``"1e-9"``, ``"[1, 2, 3]"``, ``"true"``), as ``--set`` takes them.

    Returns
    -------
    Scene
        The frozen, validated scene.

    Raises
    ------
    SceneError
        An unknown scene or key, a file that is not TOML, a value of the wrong type or out of its bounds, or a
        combination the model does not implement; the message names the key and shows the value.
    """
    text = _scene_text(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError("scene", str(name_or_path), f"is not valid TOML ({exc})") from None
    _mode_file_beside(data, name_or_path)
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, parse_value(value) if isinstance(value, str) else value)
    return scene_from_dict(data)


def _mode_file_beside(data: dict, name_or_path: str | Path) -> None:
    """A scene file's relative ``plate.mode_file`` that is not found from the working directory but lies
    beside the scene file is taken from there (``--scene examples/fe_plate_calculix/scene.toml`` runs from
    anywhere); a shipped scene's, from the package's scenes (``paper-fe-mesh.frd``)."""
    mode_file = data.get("plate", {}).get("mode_file") if isinstance(data.get("plate"), dict) else None
    path = Path(name_or_path)
    if not (isinstance(mode_file, str) and mode_file):
        return
    if not (path.suffix == ".toml" or path.exists()):       # a shipped scene: its mode file ships beside it
        path = Path(str(resources.files("tricontact.sim.scenes") / f"{name_or_path}.toml"))
    if not path.is_file():
        return
    if not Path(mode_file).is_absolute() and not Path(mode_file).exists() and (path.parent / mode_file).is_file():
        data["plate"]["mode_file"] = str(path.parent / mode_file)


def parse_value(text: str) -> Any:
    """Parse a command-line value as a TOML value.

    Parameters
    ----------
    text : str
        E.g. ``"50"``, ``"1e-9"``, ``"[1, 2, 3]"``, ``"true"``, ``'"fe"'``.

    Returns
    -------
    object
        The TOML value (int, float, bool, list, str); the bare string when ``text`` is not a TOML value
        (``fe`` without quotes).
    """
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_override(item: str) -> tuple[str, Any]:
    """Split one ``--set`` item, ``KEY=VALUE``, into a dotted key and a parsed value (:func:`parse_value`).

    Parameters
    ----------
    item : str
        E.g. ``"cart.mass=50"``.

    Returns
    -------
    tuple of (str, object)
        ``("cart.mass", 50)``.

    Raises
    ------
    SceneError
        ``item`` has no ``=`` or no key.
    """
    key, sep, value = item.partition("=")
    if not sep or not key.strip():
        raise SceneError("--set", item, "must have the form KEY=VALUE, e.g. cart.mass=50")
    return key.strip(), parse_value(value.strip())


def _scene_text(name_or_path: str | Path) -> str:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise SceneError("scene", str(name_or_path), "no such scene file")
        return path.read_text()
    name = str(name_or_path)
    res = resources.files("tricontact.sim.scenes") / f"{name}.toml"
    if not res.is_file():
        raise SceneError("scene", name, f"unknown scene; shipped scenes: {', '.join(available_scenes())}")
    return res.read_text()


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    if len(parts) == 1 and key in ("name", "description"):
        data[key] = value
        return
    if len(parts) != 2 or parts[0] not in _SECTIONS:
        raise SceneError(key, value, f"unknown key; keys are SECTION.NAME with SECTION one of {', '.join(_SECTIONS)}")
    data.setdefault(parts[0], {})[parts[1]] = value


def scene_to_dict(scene: Scene) -> dict:
    """A scene as a plain nested dict in the TOML file's key layout (``{"cart": {"mass": 100.0}, ...}``).

    ``initial.eta``/``eta_dot`` become ``etaN``/``eta_dotN`` keys, vectors lists; the ``[base]`` and ``[load]``
    sections are left out when they hold their defaults (a fixed base, no load).
    """
    out: dict[str, Any] = {"name": scene.name, "description": scene.description}
    for sec in _SECTIONS:
        obj = getattr(scene, sec)
        if sec == "base" and obj == BaseParams():     # a fixed base: the scene's text as before
            continue
        if sec == "load" and obj == LoadParams():     # no load: likewise
            continue
        d = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if sec == "initial" and f.name in ("eta", "eta_dot"):
                for k in sorted(v):
                    d[f"{f.name}{k}"] = float(v[k])
            elif isinstance(v, tuple):
                d[f.name] = list(v)
            else:
                d[f.name] = v
        out[sec] = d
    return out


def scene_from_dict(data: Mapping[str, Any]) -> Scene:
    """Build and validate a :class:`Scene` from the TOML key layout (:func:`scene_to_dict`'s inverse).

    Raises
    ------
    SceneError
        An unknown section or key, a value of the wrong type, or what the validation pass
        (:func:`tricontact.sim.scenes.validate.validate`) refuses.
    """
    unknown = set(data) - set(_SECTIONS) - {"name", "description"}
    if unknown:
        key = sorted(unknown)[0]
        raise SceneError(key, data[key], "unknown scene section")
    sections = {}
    for sec, cls in _SECTIONS.items():
        raw = dict(data.get(sec, {}))
        if not isinstance(raw, dict):
            raise SceneError(sec, raw, "must be a table")
        sections[sec] = _build_initial(raw) if sec == "initial" else _build(sec, cls, raw)
    scene = Scene(name=str(data.get("name", "custom")), description=str(data.get("description", "")), **sections)
    validate(scene)
    return scene


def _build(sec: str, cls, raw: dict):
    names = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in raw.items():
        if key not in names:
            raise SceneError(f"{sec}.{key}", value, f"unknown key; {sec} keys are {', '.join(names)}")
        default = names[key].default
        kwargs[key] = _coerce(f"{sec}.{key}", value, default)
    return cls(**kwargs)


def _coerce(key: str, value: Any, default: Any) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise SceneError(key, value, "must be true or false")
        return value
    if isinstance(default, int):
        if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                or value != int(value)):
            raise SceneError(key, value, "must be an integer")
        return int(value)
    if isinstance(default, float):
        return _number(key, value)
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(default):
            raise SceneError(key, value, f"must be a list of {len(default)} numbers")
        return tuple(_number(key, v) for v in value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise SceneError(key, value, "must be a string")
        return value
    return value


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(key, value, "must be a number")
    return float(value)


def _build_initial(raw: dict) -> InitialParams:
    eta: dict[int, float] = {}
    eta_dot: dict[int, float] = {}
    kwargs: dict[str, float] = {}
    for key, value in raw.items():
        for prefix, target in (("eta_dot", eta_dot), ("eta", eta)):
            rest = key[len(prefix):]
            if key.startswith(prefix) and rest.isdigit():
                if int(rest) < 1:
                    raise SceneError(f"initial.{key}", value, "mode numbers start at 1")
                target[int(rest)] = _number(f"initial.{key}", value)
                break
        else:
            if key == "static":
                kwargs[key] = _coerce(f"initial.{key}", value, False)
                continue
            if key not in ("a1_x", "cart_speed", "cart_vx", "cart_vy", "yaw_rate"):
                raise SceneError(f"initial.{key}", value, "unknown key; initial keys are etaN, eta_dotN, a1_x, "
                                 "cart_speed, cart_vx, cart_vy, yaw_rate, static")
            kwargs[key] = _number(f"initial.{key}", value)
    if "eta1" not in raw and not eta:
        eta = {1: -20.0}
    return InitialParams(eta=eta, eta_dot=eta_dot, **kwargs)


def _dict_to_toml(data: dict) -> str:
    def fmt(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        if isinstance(v, float):
            return repr(v)
        return str(v)

    lines = [f"{k} = {fmt(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for sec, d in data.items():
        if isinstance(d, dict):
            lines.append(f"\n[{sec}]")
            lines += [f"{k} = {fmt(v)}" for k, v in d.items()]
    return "\n".join(lines) + "\n"
