"""The one validation pass over a scene: every parameter checked once, when the scene is built.

:func:`validate` raises :class:`~tricontact.sim.core.errors.SceneError` on the first bad value, naming
its dotted key and showing the value.  The limits it applies are module constants, each with the
reason for its value.  It reads a :class:`~tricontact.sim.scenes.scene.Scene` (passed in; this module
imports nothing of the scene's own module, which calls it).
"""
from __future__ import annotations

import importlib.util
import math
from typing import Any

import numpy as np

from ..core.errors import InputError, SceneError
from ..core.rotations import ROTATION_MAPS
from .methods import (KERNELS, TRANSVERSE_BASES, TRIG_BASES, TRIG_FILTERS, TRIG_METHODS, check_combination, has_load,
                      trig_blocker)

#: Largest initial rail speed accepted, m/s: a cart on a 25 m plate leaves it in 25 ms at
#: this speed; beyond it the kinetic energy of a run overflows long before anything is learnt.
MAX_CART_SPEED = 1e3
#: Largest initial modal rate accepted, sqrt(kg) m/s (the paper's eta1 = -20 at Omega = 0.48
#: rad/s swings at 9.5): the same reason.
MAX_ETA_DOT = 1e4


#: Largest initial yaw rate accepted in planar mode, rad/s: the feet of a metre-size cart
#: then move at MAX_CART_SPEED (the same reason as that bound).
MAX_YAW_RATE = 1e3
#: Contact models (``rails.mode``): the paper's rails (A, B on rail 1; one rigid DOF along
#: it) or planar (A, B, C free over the plate: x, y and yaw; the end of Sec. VI, tricontact.sim.contact.planar).
CONTACT_MODES = ("rails", "planar")


#: Most plate modes a scene may ask for: ten times the largest the speed benchmark runs (1024);
#: far beyond, the mode tables alone fill memory (the fuzzer found plate.modes = 2.5e16 did).
MAX_PLATE_MODES = 10_000
#: Largest number of beam elements per leg of a flexible cart.
MAX_LEG_ELEMENTS = 64
#: Formulations that carry the flexible cart's modes (the inertial one has its own cart kinematics).
FLEXIBLE_CART_FORMULATIONS = ("eliminated", "augmented")
#: The flexible cart's reference frames (``cart.frame``, :func:`tricontact.sim.bodies.flexible_cart.build_flexible_cart`).
CART_FRAMES = ("deck", "mean")

#: Modal bases of the plate (``plate.basis``).
PLATE_BASES = ("analytic", "fe", "truss", "file")
#: Edge conditions of the FE plate (``plate.edges``); the analytic basis is simply supported.
PLATE_EDGES = ("simply_supported", "clamped", "free")
#: Largest FE mesh per side (the modal analysis grows as its square).
MAX_FE_ELEMENTS = 64
#: The suffixes of plate.mode_file: nodal modes, CalculiX results, meshio meshes (tricontact.sim.bodies.mesh_files).
MODE_FILE_SUFFIXES = (".npz", ".frd", ".vtu", ".xdmf")


#: Prescribed base motions (``base.motion``, :mod:`tricontact.sim.bodies.base_motion`).
MOTIONS = ("none", "rotation", "translation", "rotation+translation")
#: Translation laws of a moving base (``base.translation_law``).
TRANSLATION_LAWS = ("constant_acceleration", "sinusoid")


def _check(cond: bool, key: str, value: Any, reason: str) -> None:
    if not cond:
        raise SceneError(key, value, reason)


def _finite_positive(key: str, value: float) -> None:
    _check(math.isfinite(value) and value > 0, key, value, "must be finite and > 0")


#: log10 of the largest bending rigidity E h^3 accepted (N m): its frequencies' squares stay floats (1e308).
MAX_RIGIDITY_LOG10 = 150.0


def validate(scene) -> None:
    """Check every parameter of a scene; raise :class:`SceneError` on the first bad one.

    The generic checks of each section in the order the scene lists them (one check a
    line), then each feature's combinations in its own function below.
    """
    p, c, h, r, i, s, o = (scene.plate, scene.cart, scene.hinge, scene.rails, scene.initial,
                           scene.solver, scene.output)
    _validate_plate(p)
    _finite_positive("cart.mass", c.mass)
    for k, v in enumerate(c.inertia):
        _finite_positive(f"cart.inertia[{k}]", v)
    I1, I2, I3 = c.inertia
    _check(I1 <= I2 + I3 and I2 <= I1 + I3 and I3 <= I1 + I2, "cart.inertia", list(c.inertia),
           "principal inertias must satisfy the triangle inequality")
    legs = np.array([c.leg_a, c.leg_b, c.leg_c])
    _check(bool(np.all(np.isfinite(legs))), "cart.leg_a/leg_b/leg_c", legs.tolist(), "must be finite")
    size = max(np.linalg.norm(legs - legs.mean(axis=0), axis=1).max(), 1e-300)
    _check(min(np.linalg.norm(legs[0] - legs[1]), np.linalg.norm(legs[0] - legs[2]),
               np.linalg.norm(legs[1] - legs[2])) > 1e-9 * size, "cart.leg_a/leg_b/leg_c", legs.tolist(),
           "legs must not coincide")
    area = np.linalg.norm(np.cross(legs[1] - legs[0], legs[2] - legs[0]))
    _check(area > 1e-6 * size**2, "cart.leg_a/leg_b/leg_c", legs.tolist(), "legs must not be collinear")
    _check(abs(c.leg_a[1] - c.leg_b[1]) <= 1e-12 * size and abs(c.leg_a[2] - c.leg_b[2]) <= 1e-12 * size,
           "cart.leg_b", list(c.leg_b), "A2 and B2 ride on one rail along b21: they must share y and z")
    _validate_flexible_cart(scene)
    for key in ("p_node", "q_node"):
        _check(bool(np.all(np.isfinite(getattr(h, key)))), f"hinge.{key}", list(getattr(h, key)), "must be finite")
    _check(0.0 <= h.p_node[0] <= p.length_x and 0.0 <= h.p_node[1] <= p.length_y and h.p_node[2] == 0.0,
           "hinge.p_node", list(h.p_node), "must be a point of the plate's mid-surface (0..a, 0..b, 0)")
    _check(h.p_frame in ROTATION_MAPS, "hinge.p_frame", h.p_frame, f"must be one of {', '.join(ROTATION_MAPS)}")
    for key in ("rail1_y", "rail2_y"):
        v = getattr(r, key)
        _check(math.isfinite(v) and 0.0 < v < p.length_y, f"rails.{key}", v,
               f"rail lies outside the plate (0 < y < {p.length_y:g})")
    for k in list(i.eta) + list(i.eta_dot):
        _check(k <= p.modes, f"initial.eta{k}", i.eta.get(k, i.eta_dot.get(k)),
               f"mode {k} is not in the basis (plate.modes = {p.modes})")
    for k, v in list(i.eta.items()) + list(i.eta_dot.items()):
        _check(math.isfinite(v), f"initial.eta{k}", v, "must be finite")
    _check(not (p.frozen and any(i.eta_dot.values())), "initial.eta_dot", dict(i.eta_dot),
           "must be zero when plate.frozen = true")
    _check(math.isfinite(i.cart_speed) and abs(i.cart_speed) <= MAX_CART_SPEED, "initial.cart_speed",
           i.cart_speed, f"must be finite with |value| <= {MAX_CART_SPEED:g} m/s")
    for k, v in i.eta_dot.items():
        _check(abs(v) <= MAX_ETA_DOT, f"initial.eta_dot{k}", v, f"|value| must be <= {MAX_ETA_DOT:g} sqrt(kg) m/s")
    # Initial contact points inside the plate (nominal, undeformed geometry).
    x_a = i.a1_x
    _check(math.isfinite(x_a) and 0.0 < x_a < p.length_x, "initial.a1_x", x_a,
           f"contact point A1 lies outside the plate (0 < x < {p.length_x:g})")
    offset = np.array(c.leg_b) - np.array(c.leg_a)
    x_b = x_a + offset[0]
    _check(0.0 < x_b < p.length_x, "initial.a1_x", x_a, f"puts B1 at x = {x_b:g}, outside the plate")
    xc = x_a + c.leg_c[0] - c.leg_a[0]
    yc = r.rail1_y + c.leg_c[1] - c.leg_a[1]
    _check(0.0 < xc < p.length_x and 0.0 < yc < p.length_y, "cart.leg_c", list(c.leg_c),
           f"puts C1 at ({xc:g}, {yc:g}), outside the plate")
    try:
        check_combination(s.method, s.stabilization, s.formulation, s.dt if s.dt > 0 else None)
    except InputError as exc:
        raise SceneError(exc.parameter, exc.value, exc.reason) from None
    _validate_formulation_and_method(scene)
    _validate_contact_mode(scene)
    _validate_base(scene)
    _check(math.isfinite(s.dt) and s.dt >= 0, "solver.dt", s.dt, "must be finite and >= 0")
    for key in ("baumgarte_alpha", "baumgarte_beta"):
        _check(math.isfinite(getattr(s, key)) and getattr(s, key) >= 0, f"solver.{key}", getattr(s, key),
               "must be finite and >= 0 (1/s)")
    _check(math.isfinite(s.tol) and 1e-14 <= s.tol <= 1e-2, "solver.tol", s.tol, "must lie in [1e-14, 1e-2]")
    _check(math.isfinite(s.accuracy) and 0.0 <= s.accuracy <= 1.0, "solver.accuracy", s.accuracy,
           "must lie in [0, 1] m (0: no target; auto then runs DOP853 at solver.tol)")
    _check(s.max_steps >= 1, "solver.max_steps", s.max_steps, "must be >= 1")
    _check(s.kernel in KERNELS, "solver.kernel", s.kernel, f"must be one of {', '.join(KERNELS)}")
    _check(s.trig_filter in TRIG_FILTERS, "solver.trig_filter", s.trig_filter, f"must be one of {', '.join(TRIG_FILTERS)}")
    _check(s.kernel != "numba" or importlib.util.find_spec("numba") is not None, "solver.kernel", s.kernel,
           "numba is not installed (pip install numba, a dependency of tricontact), or use auto or numpy")
    _finite_positive("solver.max_wall_time", s.max_wall_time)
    _check(math.isfinite(o.t_end) and o.t_end >= 0, "output.t_end", o.t_end, "must be finite and >= 0")
    _finite_positive("output.dt_out", o.dt_out)
    _validate_truss_and_drive(scene)
    _validate_load_and_static(scene)
    _validate_end(scene)


def _validate_plate(p) -> None:
    """The ``[plate]`` section's own keys: its size and material, its modes, basis, edges and mode file."""
    for key in ("length_x", "length_y", "thickness", "density", "youngs_modulus"):
        _finite_positive(f"plate.{key}", getattr(p, key))
    _check(math.isfinite(p.poisson_ratio) and -1.0 < p.poisson_ratio < 0.5,
           "plate.poisson_ratio", p.poisson_ratio, "must lie in (-1, 0.5)")
    # the bending rigidity E h^3 / 12 (1 - nu^2) and its frequencies must be floats, not overflow
    _check(math.log10(p.youngs_modulus) + 3.0 * math.log10(p.thickness) < MAX_RIGIDITY_LOG10, "plate.thickness",
           p.thickness, f"with plate.youngs_modulus = {p.youngs_modulus:g} gives a bending rigidity beyond 1e{MAX_RIGIDITY_LOG10:g} N m")
    _check(1 <= p.modes <= MAX_PLATE_MODES, "plate.modes", p.modes,
           f"must be an integer in 1..{MAX_PLATE_MODES}")
    _check(p.basis in PLATE_BASES, "plate.basis", p.basis, f"must be one of {', '.join(PLATE_BASES)}")
    _check(p.edges in PLATE_EDGES, "plate.edges", p.edges, f"must be one of {', '.join(PLATE_EDGES)}")
    _check(p.edges == "simply_supported" or p.basis == "fe", "plate.edges", p.edges,
           f"needs plate.basis = \"fe\" (the {p.basis} basis has its own edges)")
    _check((p.basis == "file") == bool(p.mode_file), "plate.mode_file", p.mode_file,
           "is the file of modes that plate.basis = \"file\" reads (give both, or neither)")
    _check(not p.mode_file or p.mode_file.endswith(MODE_FILE_SUFFIXES), "plate.mode_file", p.mode_file,
           f"must end in {', '.join(MODE_FILE_SUFFIXES)} (nodal modes, CalculiX results, a meshio mesh)")
    _check(math.isfinite(p.mode_file_youngs_modulus) and p.mode_file_youngs_modulus >= 0.0,
           "plate.mode_file_youngs_modulus", p.mode_file_youngs_modulus, "must be a finite number >= 0 (0: plate.youngs_modulus)")
    _check(2 <= p.fe_elements <= MAX_FE_ELEMENTS, "plate.fe_elements", p.fe_elements,
           f"must be an integer in 2..{MAX_FE_ELEMENTS}")


def _validate_formulation_and_method(scene) -> None:
    """What the check formulations (augmented, inertial) and the trigonometric methods model.

    (The planar, moving-base and flexible-cart sections check their own combinations below.)"""
    p, s = scene.plate, scene.solver
    _check(not (p.frozen and s.formulation in ("augmented", "inertial")), "plate.frozen", True,
           f"the {s.formulation} formulation has no frozen-plate option")
    _check(not (s.small_angle and s.formulation == "inertial"), "solver.small_angle", True,
           "the inertial formulation is exact only; the small-angle model is a hinge-chain approximation")
    blocker = trig_blocker(scene) if s.method in TRIG_METHODS else None
    if blocker is not None:
        key, value, why = blocker
        _check(False, key, value, f"{s.method} (tricontact.sim.integrators.trig) integrates the modes of "
               f"{', '.join(TRIG_BASES)} under the rigid cart (on the rails or in planar contact), with the PD or a "
               f"prescribed drive, modal damping, the [load] and a moving base; this scene has {why}")
    _check(s.trig_filter == "none" or s.method in TRIG_METHODS + ("auto",), "solver.trig_filter", s.trig_filter,
           f"filters the contacts of the trigonometric methods (trig, trig4, trig6), not of {s.method}")


#: Truss boundary conditions (``truss.boundary``).
TRUSS_BOUNDARIES = ("cantilever",)


def _validate_truss_and_drive(scene) -> None:
    """The [truss] and [drive] keys (:mod:`tricontact.sim.bodies.truss`, :mod:`tricontact.sim.bodies.drive`) and what they exclude."""
    t, d, s, c, i = scene.truss, scene.drive, scene.solver, scene.cart, scene.initial
    _check(t.boundary in TRUSS_BOUNDARIES, "truss.boundary", t.boundary,
           f"must be one of {', '.join(TRUSS_BOUNDARIES)}")
    for key in ("mass_per_length", "polar_inertia_per_length", "bending_stiffness_z", "bending_stiffness_y",
                "torsional_stiffness"):
        _finite_positive(f"truss.{key}", getattr(t, key))
    _check(math.isfinite(t.axis_depth) and t.axis_depth >= 0, "truss.axis_depth", t.axis_depth,
           "must be finite and >= 0 (m)")
    _check(math.isfinite(t.damping_ratio) and 0 <= t.damping_ratio < 1, "truss.damping_ratio", t.damping_ratio,
           "must lie in [0, 1)")
    _check(t.damping_ratio == 0 or scene.plate.basis == "truss", "truss.damping_ratio", t.damping_ratio,
           'damps the truss modes: it needs plate.basis = "truss"')
    _check(d.mode in DRIVE_MODES, "drive.mode", d.mode, f"must be one of {', '.join(DRIVE_MODES)}")
    _check(d.profile in DRIVE_PROFILES, "drive.profile", d.profile, f"must be one of {', '.join(DRIVE_PROFILES)}")
    _check(math.isfinite(d.speed), "drive.speed", d.speed, "must be finite (m/s)")
    if d.enabled or (scene.plate.basis == "truss" and t.damping_ratio > 0) or has_load(scene):
        _check(s.formulation == "eliminated" or (s.method in TRIG_METHODS and trig_blocker(scene) is None),
               "solver.formulation", s.formulation,
               "the drive, modal damping and [load] are applied in the eliminated formulation (and by the "
               "trigonometric methods on the inertial one)")
        _check(s.stabilization != "energy", "solver.stabilization", s.stabilization,
               "energy constraint control restores a conserved energy; with a drive, damping or load it is not")
    if not d.enabled:
        return
    for key in ("kp", "kd", "feedforward_mass"):
        _check(math.isfinite(getattr(d, key)) and getattr(d, key) >= 0, f"drive.{key}", getattr(d, key),
               "must be finite and >= 0")
    for key in ("top_speed", "acceleration", "max_force", "settle_tolerance", "settle_speed", "settle_hold"):
        _finite_positive(f"drive.{key}", getattr(d, key))
    _check(math.isfinite(d.t_start) and d.t_start >= 0, "drive.t_start", d.t_start, "must be finite and >= 0 (s)")
    _check(d.mode == "prescribed" or d.kp > 0 or d.kd > 0 or d.feedforward_mass > 0, "drive.kp", d.kp,
           "the controller needs a gain: kp, kd or feedforward_mass > 0")
    _check(d.mode == "controlled" or s.method != "nullspace", "solver.method", s.method,
           "the null-space method integrates the cart's rail coordinate freely; a prescribed travel fixes it")
    p = scene.plate
    if d.profile == "constant" and d.end_station != 0:     # the cart stops at its end station
        offsets = (0.0, c.leg_b[0] - c.leg_a[0], c.leg_c[0] - c.leg_a[0])
        e = d.end_station
        _check(math.isfinite(e) and 0 < e + min(offsets) and e + max(offsets) < p.length_x, "drive.end_station", e,
               f"puts a contact off the rails (0 < x < {p.length_x:g}) at the end of the travel")
        _check(d.speed != 0 and (e - i.a1_x) * d.speed > 0, "drive.end_station", e,
               f"lies behind the start (initial.a1_x = {i.a1_x:g} m) in the direction of drive.speed = {d.speed:g} m/s")
    elif d.profile == "constant":       # s = a1_x + speed t over the whole run: every foot on the rails
        t_end = scene.output.t_end
        s_end = i.a1_x + d.speed * t_end
        offsets = (0.0, c.leg_b[0] - c.leg_a[0], c.leg_c[0] - c.leg_a[0])
        lo, hi = min(offsets), max(offsets)
        if not (0 < s_end + lo and s_end + hi < p.length_x):      # then speed != 0
            room = (p.length_x - hi - i.a1_x) if d.speed > 0 else (i.a1_x + lo)
            raise SceneError("drive.speed", d.speed, f"takes a contact off the rails (0 < x < {p.length_x:g}) by "
                             f"output.t_end = {t_end:g} s (A1 at x = {s_end:g} m); at this speed the travel "
                             f"lasts at most {room / abs(d.speed):.6g} s")
    else:
        x_b = d.target + c.leg_b[0] - c.leg_a[0]
        x_c = d.target + c.leg_c[0] - c.leg_a[0]
        _check(math.isfinite(d.target) and 0 < min(d.target, x_b, x_c) and max(d.target, x_b, x_c) < p.length_x,
               "drive.target", d.target, f"puts a contact outside the rails (0 < x < {p.length_x:g}) at the target")
    _check(i.cart_speed == 0.0, "initial.cart_speed", i.cart_speed,
           "a driven MT starts at rest (the reference starts at rest at initial.a1_x)")
    _check(scene.rails.mode == "rails", "rails.mode", scene.rails.mode, "the drive acts along rail 1: rails only")


#: Drive modes (``drive.mode``, :mod:`tricontact.sim.bodies.drive`): the PD law, or the travel prescribed as a constraint.
DRIVE_MODES = ("controlled", "prescribed")
#: Drive references (``drive.profile``): the trapezoid to ``drive.target``, or a constant ``drive.speed`` from t = 0.
DRIVE_PROFILES = ("trapezoid", "constant")
#: What ends a run (``output.end``, :func:`tricontact.sim.runner.planned_end`): ``output.t_end``, or the
#: drive's arrival (a prescribed travel's end, a PD drive's target reached and settled) plus ``output.after_arrival``.
RUN_ENDS = ("t_end", "arrival")


def _validate_end(scene) -> None:
    """``output.end``, ``output.after_arrival`` and ``drive.end_station``: an arrival needs a drive whose travel ends."""
    o, d = scene.output, scene.drive
    _check(o.end in RUN_ENDS, "output.end", o.end, f"must be one of {', '.join(RUN_ENDS)}")
    _check(math.isfinite(o.after_arrival) and o.after_arrival >= 0, "output.after_arrival", o.after_arrival,
           "must be finite and >= 0 (s)")
    _check(math.isfinite(d.end_station), "drive.end_station", d.end_station, "must be finite (m; 0: no end)")
    _check(d.end_station == 0 or (d.enabled and d.profile == "constant"), "drive.end_station", d.end_station,
           "ends a drive's constant-speed travel (drive.enabled = true, drive.profile = \"constant\"); a "
           "trapezoid ends at drive.target")
    if o.end != "arrival":
        return
    _check(d.enabled, "output.end", o.end, "needs a drive whose travel arrives (drive.enabled = true)")
    _check(d.profile != "constant" or d.mode != "prescribed" or d.end_station != 0, "output.end", o.end,
           "a constant-speed travel has no arrival without drive.end_station (m, where it stops)")
    _check(d.mode == "prescribed" or d.profile == "trapezoid", "output.end", o.end,
           "a PD drive arrives when it has settled at drive.target: it needs drive.profile = \"trapezoid\"")


#: Plate bases whose mass per area gives the self-weight of ``load.gravity`` (:mod:`tricontact.sim.bodies.load`).
SELF_WEIGHT_BASES = ("analytic", "fe", "file")


def _validate_load_and_static(scene) -> None:
    """The ``[load]`` keys (:mod:`tricontact.sim.bodies.load`) and ``initial.static`` (:func:`tricontact.sim.dynamics.assembly.settle_static`)."""
    ld, i, s = scene.load, scene.initial, scene.solver
    for key in ("force", "gravity"):
        _check(bool(np.all(np.isfinite(getattr(ld, key)))), f"load.{key}", list(getattr(ld, key)), "must be finite")
    _check(not any(ld.gravity) or scene.plate.basis in SELF_WEIGHT_BASES, "load.gravity", list(ld.gravity),
           f"weighs the plate by its mass per area: plate.basis must be one of {', '.join(SELF_WEIGHT_BASES)} "
           f"(the {scene.plate.basis} basis has none)")
    if has_load(scene):
        key = "load.force" if any(ld.force) else "load.gravity"
        _check(scene.base.motion == "none", key, list(getattr(ld, key.split(".")[1])),
               "a load constant in b1 on a moving base is not implemented (base.motion must be \"none\")")
    if not i.static:
        return
    for k, v in sorted(i.eta_dot.items()):
        _check(v == 0.0, f"initial.eta_dot{k}", v,
               "a static start (initial.static = true) starts the modes at rest: give no eta_dotN")
    _check(not scene.plate.frozen, "initial.static", True, "a frozen plate (plate.frozen = true) has no modes to settle")
    _check(scene.base.motion == "none", "initial.static", True,
           "a static start needs the plate's base at rest (base.motion = \"none\")")
    _check(scene.rails.mode == "rails", "initial.static", True,
           "a static start holds A1 at its station on rail 1: rails only (rails.mode = \"rails\")")
    _check(s.formulation == "eliminated" or (s.formulation == "inertial" and scene.hinge.p_frame == "euler123"),
           "initial.static", True, "the static start is assembled in the eliminated formulation (solver.formulation "
           "= \"eliminated\"), or converted from it to the inertial one through hinge.p_frame = \"euler123\"")


def _validate_base(scene) -> None:
    """The ``[base]`` keys (:mod:`tricontact.sim.bodies.base_motion`) and the options a moving base excludes."""
    b, s = scene.base, scene.solver
    _check(b.motion in MOTIONS, "base.motion", b.motion, f"must be one of {', '.join(MOTIONS)}")
    for key in ("rotation_axis", "rotation_centre", "translation_direction"):
        _check(bool(np.all(np.isfinite(getattr(b, key)))), f"base.{key}", list(getattr(b, key)), "must be finite")
    for key in ("rotation_axis", "translation_direction"):
        _check(float(np.linalg.norm(getattr(b, key))) > 0.0, f"base.{key}", list(getattr(b, key)),
               "must be a non-zero vector (it is normalised)")
    for key in ("rotation_rate", "rotation_acceleration", "translation_velocity", "translation_acceleration",
                "translation_amplitude"):
        _check(math.isfinite(getattr(b, key)), f"base.{key}", getattr(b, key), "must be finite")
    _check(math.isfinite(b.translation_frequency) and b.translation_frequency >= 0.0,
           "base.translation_frequency", b.translation_frequency, "must be finite and >= 0 (Hz)")
    _check(b.translation_law in TRANSLATION_LAWS, "base.translation_law", b.translation_law,
           f"must be one of {', '.join(TRANSLATION_LAWS)}")
    if b.motion == "none":
        return
    _check(s.formulation == "eliminated" or (s.formulation == "inertial" and s.method in TRIG_METHODS),
           "solver.formulation", s.formulation,
           f"a moving base (base.motion = {b.motion!r}) is implemented in the eliminated formulation and in "
           f"the trigonometric methods' steps ({', '.join(TRIG_METHODS)}, formulation inertial) only")
    _check(s.stabilization != "energy", "solver.stabilization", s.stabilization,
           "energy constraint control restores a conserved energy; with a moving base the energy "
           "changes by the base's work: use projection")
    _check(not s.small_angle, "solver.small_angle", s.small_angle,
           "a moving base is implemented with the exact kinematics only")
    _check(scene.plate.basis in ("analytic", "fe"), "plate.basis", scene.plate.basis,
           "a moving base is implemented for the plate bases (analytic, fe)")
    _check(scene.cart.modes == 0, "cart.modes", scene.cart.modes,
           "a moving base is implemented for the rigid cart (cart.modes = 0)")
    _check(scene.rails.mode == "rails", "rails.mode", scene.rails.mode,
           "a moving base is implemented for the paper's rails")


def _validate_contact_mode(scene) -> None:
    """``rails.mode`` and the keys and methods that go with it (planar mode: :mod:`tricontact.sim.contact.planar`)."""
    r, i, s = scene.rails, scene.initial, scene.solver
    _check(r.mode in CONTACT_MODES, "rails.mode", r.mode, f"must be one of {', '.join(CONTACT_MODES)}")
    for key in ("cart_vx", "cart_vy"):
        v = getattr(i, key)
        _check(math.isfinite(v) and abs(v) <= MAX_CART_SPEED, f"initial.{key}", v,
               f"must be finite with |value| <= {MAX_CART_SPEED:g} m/s")
    _check(math.isfinite(i.yaw_rate) and abs(i.yaw_rate) <= MAX_YAW_RATE, "initial.yaw_rate", i.yaw_rate,
           f"must be finite with |value| <= {MAX_YAW_RATE:g} rad/s")
    if r.mode == "rails":
        for key in ("cart_vx", "cart_vy", "yaw_rate"):
            _check(getattr(i, key) == 0.0, f"initial.{key}", getattr(i, key),
                   'applies in planar mode only (rails.mode = "planar"); on the rails use initial.cart_speed')
        return
    _check(i.cart_speed == 0.0, "initial.cart_speed", i.cart_speed,
           "is the speed along the rail; in planar mode give initial.cart_vx, cart_vy and yaw_rate")
    _check(s.formulation in ("eliminated", "inertial"), "solver.formulation", s.formulation,
           "planar mode (rails.mode = \"planar\") is implemented in the eliminated and inertial formulations")
    _check(s.method != "nullspace", "solver.method", s.method,
           "the null-space reduction assumes the rails' single cart DOF; planar mode has three")
    _check(not s.small_angle, "solver.small_angle", s.small_angle,
           "planar mode uses the exact kinematics only: the small-angle form linearises the cart's "
           "rotation, and its yaw over the plate is a finite rotation")
    _check(scene.plate.basis in ("analytic", "fe"), "plate.basis", scene.plate.basis,
           "planar mode needs a plate (analytic or fe): its feet move over the plate's mid-surface")


def _validate_flexible_cart(scene) -> None:
    """The flexible-cart keys (``cart.modes > 0``, :mod:`tricontact.sim.bodies.flexible_cart`) and what they exclude."""
    c, s = scene.cart, scene.solver
    _check(0 <= c.modes <= 9 * MAX_LEG_ELEMENTS, "cart.modes", c.modes,
           f"must be an integer in 0..{9 * MAX_LEG_ELEMENTS} (0: rigid cart)")
    if c.modes == 0:
        return
    for key in ("leg_length", "leg_mass", "leg_bending_stiffness"):
        _finite_positive(f"cart.{key}", getattr(c, key))
    _check(c.leg_axial_stiffness > 0 and not math.isnan(c.leg_axial_stiffness), "cart.leg_axial_stiffness",
           c.leg_axial_stiffness, "must be > 0 (inf: legs rigid along their axis)")
    _check(1 <= c.leg_elements <= MAX_LEG_ELEMENTS, "cart.leg_elements", c.leg_elements,
           f"must be an integer in 1..{MAX_LEG_ELEMENTS}")
    directions = 3 if math.isfinite(c.leg_axial_stiffness) else 2
    _check(c.modes <= 3 * directions * c.leg_elements, "cart.modes", c.modes,
           f"the legs have 3 x {directions} x cart.leg_elements = {3 * directions * c.leg_elements} modes")
    _check(3 * c.leg_mass < c.mass, "cart.leg_mass", c.leg_mass,
           f"three legs must weigh less than the cart (cart.mass = {c.mass:g} kg)")
    _check(not s.small_angle, "solver.small_angle", s.small_angle,
           "the flexible cart (cart.modes > 0) uses the exact kinematics only")
    _check(c.frame in CART_FRAMES, "cart.frame", c.frame, f"must be one of {', '.join(CART_FRAMES)}")
    _check(s.method != "nullspace", "solver.method", s.method,
           "the flexible cart (cart.modes > 0) is not implemented for the null-space method")
    if c.frame == "mean":
        _check(s.formulation == "inertial", "solver.formulation", s.formulation,
               "the flexible cart in its mean axes (cart.frame = \"mean\") runs in the inertial formulation")
        extras = (("drive.enabled", scene.drive.enabled, not scene.drive.enabled),
                  ("load.force", list(scene.load.force), not any(scene.load.force)),
                  ("load.gravity", list(scene.load.gravity), not any(scene.load.gravity)),
                  ("initial.static", scene.initial.static, not scene.initial.static),
                  ("plate.basis", scene.plate.basis, scene.plate.basis in TRANSVERSE_BASES))
        for key, value, ok in extras:
            _check(ok, key, value, "is not modelled with the flexible cart in its mean axes (cart.frame = "
                   "\"mean\"): use cart.frame = \"deck\"")
        return
    _check(s.method not in TRIG_METHODS, "cart.modes", c.modes,
           f"a flexible cart in the deck's frame is not modelled by {s.method} (the trigonometric step needs a "
           "constant mass matrix, tricontact.sim.integrators.trig_core): use cart.frame = \"mean\", another "
           "method, or cart.modes = 0")
    _check(s.formulation in FLEXIBLE_CART_FORMULATIONS, "solver.formulation", s.formulation,
           f"the flexible cart (cart.modes > 0) in the deck's frame runs with "
           f"{' or '.join(FLEXIBLE_CART_FORMULATIONS)} (in its mean axes, cart.frame = \"mean\": inertial)")


