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


@dataclass(frozen=True)
class PlateParams:
    length_x: float = 25.0
    length_y: float = 25.0
    thickness: float = 0.01
    density: float = 2770.0
    youngs_modulus: float = 6.9e10
    poisson_ratio: float = 0.3
    modes: int = 4
    frozen: bool = False  # hold the modal amplitudes at their initial values (a rigid, deformed plate)
    basis: str = "analytic"  # "analytic" (Eq. 27-28) or "fe" (BFS finite elements, tricontact.sim.bodies.fe_plate)
    fe_elements: int = 16  # elements per side of the FE mesh (plate.basis = "fe")
    edges: str = "simply_supported"  # "simply_supported", "clamped" or "free" (plate.basis = "fe" only)
    mode_file: str = ""    # plate.basis = "file": an .npz of nodal modes (tricontact.sim.bodies.fe_plate; path from the cwd)


@dataclass(frozen=True)
class CartParams:
    mass: float = 100.0
    inertia: tuple[float, float, float] = (100.0, 100.0, 100.0)
    leg_a: tuple[float, float, float] = (-2.0, -2.0, -1.0)
    leg_b: tuple[float, float, float] = (2.0, -2.0, -1.0)
    leg_c: tuple[float, float, float] = (0.0, 2.0, -1.0)
    # A flexible cart (tricontact.sim.bodies.flexible_cart): cart.modes > 0 keeps that many leg modes of a rigid deck
    # on three cantilever legs; 0 is the paper's rigid cart and the keys below are unused.
    modes: int = 0
    leg_length: float = 1.0            # hip (on the deck) to foot, along b23, m
    leg_mass: float = 2.0              # per leg, kg (part of cart.mass)
    leg_bending_stiffness: float = 2.5   # EI of each leg in both bending planes, N m^2
    leg_axial_stiffness: float = math.inf  # EA of each leg, N (inf: rigid along the leg, no axial modes)
    leg_elements: int = 8              # beam elements per leg (lumped masses at their nodes)
    start_deflected: bool = True       # legs start at their quasi-static deflection (else undeformed)
    # "deck": b2 is the deck's frame and the legs' modes are clamped to it (the exact lumped model, the hinge
    # chain's formulations); "mean": b2 is the mean axes and the modes free-free (the linear floating-frame model,
    # the inertial formulation and the trigonometric methods; tricontact.sim.bodies.flexible_cart.mean_axes)
    frame: str = "deck"


@dataclass(frozen=True)
class HingeParams:
    p_node: tuple[float, float, float] = (8.0, 8.0, 0.0)
    q_node: tuple[float, float, float] = (-2.0, 0.0, 0.0)
    p_frame: str = "euler123"


@dataclass(frozen=True)
class RailParams:
    rail1_y: float = 15.0
    rail2_y: float = 19.0
    mode: str = "rails"  # "rails" (the paper) or "planar" (A, B, C free over the plate; tricontact.sim.contact.planar)
    # true: the contacts push but cannot pull; a foot whose normal force would turn tensile lifts
    # off and the run stops there (tricontact.sim.integrators.stepper); false: bilateral (the paper)
    unilateral: bool = False


@dataclass(frozen=True)
class InitialParams:
    """Initial conditions: ``eta`` and ``eta_dot`` map mode number (1-based) to value."""

    eta: Mapping[int, float] = field(default_factory=lambda: {1: -20.0})
    eta_dot: Mapping[int, float] = field(default_factory=dict)
    a1_x: float = 10.0
    cart_speed: float = 0.0
    # planar mode only: mass-centre velocity (x, y in b1), m/s, and yaw rate (about b1's z), rad/s
    cart_vx: float = 0.0
    cart_vy: float = 0.0
    yaw_rate: float = 0.0
    # true: the plate (and a flexible cart's legs) start at rest in their static deflection under the
    # loads at t = 0, the cart held at its station (tricontact.sim.dynamics.assembly.settle_static); the
    # etaN above are then only the Newton iteration's first guess
    static: bool = False


@dataclass(frozen=True)
class SolverParams:
    method: str = "auto"
    tol: float = 1e-9
    accuracy: float = 0.0           # auto's global error target on X, Y, Z, w_mid, m (0: none; scipy at tol)
    stabilization: str = "projection"
    formulation: str = "eliminated"
    dt: float = 0.0                 # step of fixed-step methods, s (0: not set)
    baumgarte_alpha: float = 1.0    # 1/s
    baumgarte_beta: float = 1.0     # 1/s
    small_angle: bool = False
    max_steps: int = 2_000_000
    max_wall_time: float = 3600.0
    kernel: str = "auto"            # the step of trig/trig4/trig6: auto | numba (tricontact.sim.integrators.trig_kernel)
    trig_filter: str = "none"       # trig/trig4/trig6: none | average (modes of dt Omega >= pi seen by their step mean)


@dataclass(frozen=True)
class TrussParams:
    """The Mobile Transporter's truss (``plate.basis = "truss"``, :mod:`tricontact.sim.bodies.truss`).

    The truss's extent comes from [plate]: ``length_x`` its length L (clamped at x = 0),
    ``length_y`` the width of its rail face; [plate]'s material keys are unused then.
    """

    boundary: str = "cantilever"            # clamped at x = 0, free at x = L (the only one so far)
    mass_per_length: float = 1000.0         # mu, kg/m
    polar_inertia_per_length: float = 4000.0   # J_p about the beam axis, kg m
    bending_stiffness_z: float = 3.0e9      # EI, deflection normal to the rail face, N m^2
    bending_stiffness_y: float = 4.0e9      # EI, deflection across the face in its plane, N m^2
    torsional_stiffness: float = 1.5e8      # GJ, N m^2
    axis_depth: float = 2.25                # depth of the beam axis below the rail face, m
    damping_ratio: float = 0.0              # modal damping ratio zeta of every truss mode


@dataclass(frozen=True)
class DriveParams:
    """The MT's translation controller acting through the LDU at contact A (:mod:`tricontact.sim.bodies.drive`)."""

    enabled: bool = False
    target: float = 10.0                    # final station: material x of A1 (s), m
    t_start: float = 0.0                    # start of the move, s
    top_speed: float = 0.025                # m/s
    acceleration: float = 0.0025            # of the trapezoidal profile, m/s^2
    kp: float = 0.0                         # N/m
    kd: float = 0.0                         # N s/m
    feedforward_mass: float = 0.0           # kg (multiplies the reference acceleration)
    max_force: float = 100.0                # actuator saturation, N
    settle_tolerance: float = 0.00254       # |s - target| bound of "settled", m (0.1 in)
    settle_speed: float = 0.001             # |s_dot| bound of "settled", m/s
    settle_hold: float = 10.0               # settled must hold this long before the run ends, s
    # "controlled": the PD law above drives A along the rail; "prescribed": s = xi1 follows the
    # profile exactly, a rheonomic constraint whose multiplier is the drive force
    mode: str = "controlled"
    # the reference: "trapezoid" (target, t_start, top_speed, acceleration above) or "constant"
    # (s = initial.a1_x + speed t from t = 0, no end: output.t_end bounds the travel)
    profile: str = "trapezoid"
    speed: float = 0.0                      # of the "constant" profile, m/s (signed: < 0 travels toward x = 0)


@dataclass(frozen=True)
class LoadParams:
    """Applied loads (:mod:`tricontact.sim.bodies.load`); zero in the paper's scenes.

    ``force`` (N, components in b1) acts on the cart at its mass centre, constant;
    ``gravity`` (m/s^2, b1) acts on the cart (m g at its mass centre; on a flexible cart on
    each of its lumped masses) and on the plate's own mass (its modal self-weight).
    """

    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class OutputParams:
    t_end: float = 100.0
    dt_out: float = 0.1


@dataclass(frozen=True)
class BaseParams:
    """A prescribed rigid motion of the plate's base frame b1 (:mod:`tricontact.sim.bodies.base_motion`).

    ``motion``: none (the paper: plate fixed to ground) | rotation | translation |
    rotation+translation.  Rotation about the fixed axis ``rotation_axis`` through
    ``rotation_centre`` (b1 at t = 0, m) at ``rotation_rate`` + ``rotation_acceleration`` t
    (rad/s, rad/s^2); translation along the inertial ``translation_direction`` by
    ``translation_law``: constant_acceleration (``translation_velocity`` m/s at t = 0,
    ``translation_acceleration`` m/s^2) or sinusoid (``translation_amplitude`` m,
    ``translation_frequency`` Hz, s = A sin(2 pi f t)).
    """

    motion: str = "none"
    rotation_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    rotation_centre: tuple[float, float, float] = (12.5, 12.5, 0.0)
    rotation_rate: float = 0.0
    rotation_acceleration: float = 0.0
    translation_law: str = "constant_acceleration"
    translation_direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    translation_velocity: float = 0.0
    translation_acceleration: float = 0.0
    translation_amplitude: float = 0.0
    translation_frequency: float = 0.0


@dataclass(frozen=True)
class Scene:
    name: str = "paper"
    description: str = ""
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
        """A new scene with dotted keys replaced, e.g. ``replace(**{"cart.mass": 50})``."""
        data = scene_to_dict(self)
        for key, value in overrides.items():
            _set_dotted(data, key, value)
        return scene_from_dict(data)

    def to_toml(self) -> str:
        """The scene as TOML text (round-trips through :func:`scene_from_dict`)."""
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
    """Names of the scenes shipped inside the package."""
    return sorted(p.name[:-5] for p in resources.files("tricontact.sim.scenes").iterdir() if p.name.endswith(".toml"))


def load_scene(name_or_path: str | Path = "paper", overrides: Mapping[str, Any] | None = None) -> Scene:
    """Load a shipped scene by name, or a TOML file by path, then apply overrides.

    ``overrides`` maps dotted keys (``"cart.mass"``, ``"initial.eta1"``) to values;
    string values are parsed as TOML values (``"1e-9"``, ``"[1, 2, 3]"``, ``"true"``).
    """
    text = _scene_text(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError("scene", str(name_or_path), f"is not valid TOML ({exc})") from None
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, parse_value(value) if isinstance(value, str) else value)
    return scene_from_dict(data)


def parse_value(text: str) -> Any:
    """Parse a command-line value as a TOML value; fall back to the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_override(item: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE`` into a dotted key and a parsed value."""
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
    """Plain nested dict of a scene, in the TOML file's key layout."""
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
    """Build and validate a :class:`Scene` from the TOML key layout."""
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
