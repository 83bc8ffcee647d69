"""The Mobile Transporter's translation controller and the loads it applies (paper Sec. VII).

The MT is the cart (body j); its three contacts map onto the three-point model as

* A = the linear drive unit (LDU), on rail 1: the drive acts here;
* B = the first roller suspension unit (RSU 1), on rail 1 with the LDU;
* C = the second roller suspension unit (RSU 2), on rail 2, free in the face's plane.

The LDU and RSU 1 share rail 1 because the two contacts on that rail are the ones the
model guides laterally (A and B fix the MT's yaw and lateral position); the unit that
grips the rail to drive along it belongs on the guiding rail, so that its reaction, the
drive force, acts along a rail whose line is fixed in the truss.  RSU 2 on rail 2 is
free across the rail in the model, so the two rails need not be exactly parallel.
(The public descriptions of the MT name two RSUs and one LDU, paper Sec. VII; which
unit runs on which rail of the real MT is not given there: this is the model's choice.)

Travel coordinate: ``s = xi1``, the material x of the LDU contact point A1 on rail 1
(m along the truss from its clamped end), and ``s_dot = xi1_dot`` its rate: the MT's
position along the rail measured on the (possibly deforming) truss, which is what a
drive encoder reading the rail measures.

Reference (trapezoidal velocity profile, :func:`reference`): from ``s0`` (the initial
``initial.a1_x``) to ``drive.target``, starting at ``drive.t_start``, accelerating at
``drive.acceleration`` to ``drive.top_speed``, cruising, and decelerating to rest at the
target; a triangular profile when the move is too short to reach the top speed.

Control law (a pure function of t, s, s_dot; no controller state, so the flat state
layout is unchanged): PD about the reference with acceleration feed-forward and
saturation,

    F = clip(m_ff a_ref(t) + k_p (s_ref(t) - s) + k_d (v_ref(t) - s_dot), -F_max, F_max)

in N along the deformed rail's unit tangent at A1.  The force acts on the MT at the LDU
point A2 and its reaction, -F, on the truss at the material point A1; their generalised
force is ``Phi_A^T (F t_hat)`` with Phi_A the three constraint rows of A (the cart point's
Jacobian minus the truss's mode values at A1), and its power, both bodies together, is

    P_drive = F t_hat . (v_A2 - v_A1,material) = F |t_x(A1)| s_dot,

since the velocity constraint gives v_A2 - v_A1,material = t_x(A1) xi1_dot.

Settled (:func:`settling_time`): ``|s - target| <= drive.settle_tolerance`` and
``|s_dot| <= drive.settle_speed`` at every sample from the settling time to the end of
the run, for at least ``drive.settle_hold`` seconds before the run ends.

Prescribed travel (``drive.mode = "prescribed"``, :class:`PrescribedDrive`): no control law;
``s = xi1`` follows the reference exactly, a rheonomic constraint added to the five kept ones
of approach 1 (:func:`prescribed_row`).  Approach 1 gives ``xi_dot = X nu_dot`` (X the rows
``xi_of_v`` of the elimination) from the eliminating rows of the velocity constraints, and
from their time derivative ``xi_ddot = X nu_ddot - S^-1 gamma_E`` (S the eliminating rows of
Phi_xi, gamma_E those of gamma, paper Eq. 18-24); so ``xi1_ddot = a_ref(t)`` reads

    X_1 nu_ddot = a_ref(t) + (S^-1 gamma_E)_1,

a sixth row ``X_1`` of the saddle-point system whose multiplier lambda_s (N) is the generalised
force conjugate to s.  Its power is ``lambda_s s_dot``; the same force expressed along the
deformed rail's unit tangent at A1, as the controlled drive's, is ``F = lambda_s / |t_x(A1)|``
(the ``drive_force`` column), so that ``P_drive = F |t_x(A1)| s_dot`` in both modes.  The
reference: the trapezoid above (``drive.profile = "trapezoid"``) or the constant speed
``s = initial.a1_x + drive.speed t`` from t = 0 (``"constant"``, :class:`ConstantSpeed`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import SceneError
from .load import generalised_load, has_load


@dataclass(frozen=True)
class Profile:
    """A trapezoidal (or triangular) move: start s0, distance D (signed), times in s.

    t0 start; ta duration of the acceleration (and of the deceleration) phase; tc of the
    cruise; v_peak (> 0) and a (> 0) the peak speed and acceleration magnitudes.
    """

    s0: float
    distance: float
    t0: float
    ta: float
    tc: float
    v_peak: float
    a: float

    @property
    def t_end(self) -> float:
        """Time the reference comes to rest at the target, s."""
        return self.t0 + 2.0 * self.ta + self.tc

    @property
    def corners(self) -> tuple[float, float, float, float]:
        """The four times where the reference acceleration jumps, s."""
        t1 = self.t0 + self.ta
        return (self.t0, t1, t1 + self.tc, self.t_end)

    def velocity_after(self, t: float) -> float | None:
        """The reference's velocity just after t (m/s) where it jumps at t (s), else None: never here (the
        trapezoid's velocity is continuous)."""
        return None

    def at(self, t: float) -> tuple[float, float, float]:
        """Reference position (m), velocity (m/s) and acceleration (m/s^2) at one time t (s)."""
        return reference_at(self, t)


@dataclass(frozen=True)
class ConstantSpeed:
    """The constant-speed reference ``s = s0 + speed t`` (m, m/s) from t = 0, to the end station ``end``
    (m; nan: no end) where it stops: after the arrival ``t_end = (end - s0) / speed``, ``s = end`` at rest
    (a buffer stop: the velocity jumps to zero there, a breakpoint of the run)."""

    s0: float
    speed: float
    end: float = np.nan

    @property
    def t_end(self) -> float:
        """Time of the arrival at the end station, s (inf without one: it never comes to rest)."""
        return (self.end - self.s0) / self.speed if np.isfinite(self.end) and self.speed != 0 else np.inf

    @property
    def corners(self) -> tuple[float, ...]:
        """Where the reference jumps: its arrival, if it has one (s)."""
        return (self.t_end,) if np.isfinite(self.t_end) else ()

    @property
    def distance(self) -> float:
        """The direction of travel as a signed number (m per s of travel)."""
        return self.speed

    def velocity_after(self, t: float) -> float | None:
        """The reference's velocity just after t (m/s) where it jumps at t (s), else None: 0 at the arrival at
        the end station (the buffer stop)."""
        return 0.0 if t == self.t_end and self.speed != 0 else None

    def at(self, t: float) -> tuple[float, float, float]:
        """Reference position (m), velocity (m/s) and acceleration (m/s^2) at one time t (s)."""
        if t > self.t_end:                # at the arrival itself the travel's left limit (still moving)
            return self.end, 0.0, 0.0
        return self.s0 + self.speed * t, self.speed, 0.0


def profile_from_scene(scene) -> Profile | ConstantSpeed:
    """The scene's drive reference (``drive.profile``) starting at ``initial.a1_x``."""
    d = scene.drive
    if d.profile == "constant":
        return ConstantSpeed(float(scene.initial.a1_x), float(d.speed),
                             float(d.end_station) if d.end_station != 0 else np.nan)
    return make_profile(scene.initial.a1_x, d.target, d.t_start, d.top_speed, d.acceleration)


def arrival_time(scene) -> float:
    """When the scene's travel arrives, s, where that is known before the run: a prescribed drive's
    reference at rest at its end (``drive.end_station`` of a constant-speed travel, ``drive.target`` of a
    trapezoid: :attr:`Profile.t_end`); nan for a PD drive (it arrives when it has settled at the target,
    found during the run: :func:`settled_from`), a travel without an end, or no drive."""
    d = scene.drive
    if not d.enabled or d.mode != "prescribed":
        return float("nan")
    t = float(profile_from_scene(scene).t_end)
    return t if np.isfinite(t) else float("nan")


def settled_from(t: np.ndarray, s: np.ndarray, s_dot: np.ndarray, scene, t_ref_end: float) -> float:
    """The arrival of a PD drive on the samples so far, s: the first sample time from which
    ``|s - drive.target| <= drive.settle_tolerance`` and ``|s_dot| <= drive.settle_speed`` hold at every
    sample to the last, not before the reference's rest ``t_ref_end`` (s), once they have held
    ``drive.settle_hold`` s; nan before then.  ``t``, ``s``, ``s_dot`` (K,) s, m, m/s."""
    d = scene.drive
    keep = t >= t_ref_end
    if not keep.any():
        return float("nan")
    ts = settling_time(t[keep], s[keep], s_dot[keep], d.target, d.settle_tolerance, d.settle_speed, d.settle_hold)
    return ts


def make_profile(s0: float, target: float, t0: float, top_speed: float, acceleration: float) -> Profile:
    """The trapezoidal profile from s0 to target (m) with the given top speed (m/s) and acceleration (m/s^2)."""
    if not (np.isfinite(top_speed) and top_speed > 0):
        raise SceneError("drive.top_speed", top_speed, "must be finite and > 0 (m/s)")
    if not (np.isfinite(acceleration) and acceleration > 0):
        raise SceneError("drive.acceleration", acceleration, "must be finite and > 0 (m/s^2)")
    dist = float(target - s0)
    d = abs(dist)
    if d * acceleration >= top_speed**2:          # reaches the top speed: trapezoid
        v = float(top_speed)
        ta = v / acceleration
        tc = (d - v * ta) / v
    else:                                          # triangle
        v = float(np.sqrt(d * acceleration))
        ta = v / acceleration
        tc = 0.0
    return Profile(float(s0), dist, float(t0), ta, tc, v, float(acceleration))


def reference(profile: Profile, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference position (m), velocity (m/s) and acceleration (m/s^2) at times t (array or scalar)."""
    t = np.asarray(t, dtype=float)
    out = np.array([profile.at(float(x)) for x in t.reshape(-1)]).reshape(t.shape + (3,))
    return out[..., 0], out[..., 1], out[..., 2]


def reference_on_piece(profile, t: float, t_piece: float) -> tuple[float, float, float]:
    """The reference (m, m/s, m/s^2) of the profile's piece holding ``t_piece`` (s), at time t (s): each
    piece is at most quadratic in time, so its expansion about t_piece is exact on it and continues it."""
    s, v, a = profile.at(t_piece)
    d = t - t_piece
    return s + v * d + 0.5 * a * d * d, v + a * d, a


def reference_at(profile: Profile, t: float) -> tuple[float, float, float]:
    """:func:`reference` at one time t (s), as floats (the right-hand side's scalar path)."""
    sign = 1.0 if profile.distance >= 0 else -1.0
    a, v, ta, tc = profile.a, profile.v_peak, profile.ta, profile.tc
    tau = t - profile.t0
    if tau < 0.0:
        return profile.s0, 0.0, 0.0
    if tau < ta:
        return profile.s0 + sign * 0.5 * a * tau * tau, sign * a * tau, sign * a
    if tau < ta + tc:
        return profile.s0 + sign * (0.5 * a * ta * ta + v * (tau - ta)), sign * v, 0.0
    r = min(tau - ta - tc, ta)
    pos = 0.5 * a * ta * ta + v * tc + v * r - 0.5 * a * r * r
    if tau >= 2.0 * ta + tc:
        return profile.s0 + sign * pos, 0.0, 0.0
    return profile.s0 + sign * pos, sign * (v - a * r), -sign * a


@dataclass(frozen=True)
class Controller:
    """The PD law with feed-forward and saturation (see the module docstring); gains in N/m, N s/m."""

    profile: Profile | ConstantSpeed
    kp: float
    kd: float
    feedforward_mass: float
    max_force: float
    prescribed = False    # the force comes from the law, not from a constraint

    def force(self, t: float, s: float, s_dot: float, t_piece: float | None = None) -> tuple[float, float, float, float]:
        """Drive force F (N, saturated) and the reference (s_ref, v_ref, a_ref) at time t (s).

        ``t_piece``: the reference of the profile's piece holding that time instead, continued to t
        (:func:`reference_on_piece`): a step that ends on a corner sees its own piece's feed-forward there,
        and the substeps of a composition that overshoot the step's ends see it too."""
        s_ref, v_ref, a_ref = self.profile.at(t) if t_piece is None else reference_on_piece(self.profile, t, t_piece)
        f = self.feedforward_mass * a_ref + self.kp * (s_ref - s) + self.kd * (v_ref - s_dot)
        return min(max(f, -self.max_force), self.max_force), s_ref, v_ref, a_ref


@dataclass(frozen=True)
class PrescribedDrive:
    """Prescribed travel (``drive.mode = "prescribed"``): s follows ``profile`` exactly; the drive
    force is the multiplier of the constraint row :func:`prescribed_row` (module docstring)."""

    profile: Profile | ConstantSpeed
    prescribed = True


def controller_from_scene(scene) -> Controller | PrescribedDrive | None:
    """The scene's drive (its controller, or its prescribed travel), or None when ``drive.enabled`` is false."""
    d = scene.drive
    if not d.enabled:
        return None
    if d.mode == "prescribed":
        return PrescribedDrive(profile_from_scene(scene))
    return Controller(profile_from_scene(scene), d.kp, d.kd, d.feedforward_mass, d.max_force)


def prescribed_drive(model) -> PrescribedDrive | None:
    """The model's prescribed travel, or None (no drive, or a controlled one)."""
    ctrl = model.controller
    return ctrl if ctrl is not None and ctrl.prescribed else None


def prescribed_row(drive: PrescribedDrive, t: float, elim, g: np.ndarray, v: np.ndarray,
                   baumgarte: tuple[float, float] | None = None, s: float = np.nan) -> tuple[np.ndarray, float]:
    """The rheonomic constraint ``xi1 = s_ref(t)`` at acceleration level: ``row @ nu_ddot = rhs``.

    Parameters
    ----------
    drive : PrescribedDrive
    t : float
        Time, s.
    elim : :class:`~tricontact.sim.contact.constraints.Elimination`
        Approach 1's elimination at the state (``xi_of_v`` (4, n), ``S_inv``, ``rows``).
    g : (9,) array
        The nine constraints' quadratic-velocity term gamma, m/s^2
        (:func:`tricontact.sim.contact.constraints.gamma`).
    v : (n,) array
        Generalised speeds nu_dot.
    baumgarte : (alpha, beta) in 1/s, optional
        Adds ``- 2 alpha (s_dot - v_ref) - beta^2 (s - s_ref)`` (Baumgarte's feedback, as on the
        kept constraints of :func:`tricontact.sim.dynamics.eliminated.evaluate`); needs ``s`` = xi1 (m).

    Returns ``row`` (n,) = X_1 (the first row of ``xi_of_v``) and ``rhs`` (m/s^2) =
    ``a_ref(t) + (S^-1 gamma_E)_1`` (module docstring).
    """
    s_ref, v_ref, a_ref = drive.profile.at(t)
    row = elim.xi_of_v[0]
    rhs = a_ref + float(elim.S_inv[0] @ g[elim.rows])
    if baumgarte is not None:
        alpha, beta = baumgarte
        rhs -= 2.0 * alpha * (float(row @ v) - v_ref) + beta**2 * (s - s_ref)
    return row, rhs


def prescribed_force(elim, tx_a: np.ndarray, lam: float) -> tuple[np.ndarray, float]:
    """The prescribed drive's force from its multiplier ``lam`` (N, conjugate to s).

    Returns ``f9`` (9,) N, the force of ``row^T lam`` on the nine constraint components
    (``row = X_1 = d^T Phi_q`` with ``d[rows] = -S^-1[0]``: on a rail basis only A's x
    component), and ``F = lam / |t_x(A1)|`` (N), the drive force along the deformed rail's unit
    tangent at A1 (``f9`` less ``F t_hat`` at A is normal to the rail: frictionless).
    """
    f9 = np.zeros(9)
    f9[elim.rows] = -elim.S_inv[0] * lam
    return f9, lam / float(np.linalg.norm(tx_a))


def rhs_breakpoints(model) -> tuple[float, ...]:
    """Times (s) where the right-hand side jumps: the reference's acceleration corners, where the
    feed-forward force steps (none without a drive or feed-forward), or where a prescribed
    travel's acceleration steps, and a constant-speed travel's stop at its end station (its velocity
    jumps: the PD force too).  :class:`~tricontact.sim.integrators.stepper.Stepper`
    ends a step on each and restarts its method there, so that no step straddles a jump (an
    embedded error estimate does not control the error across one)."""
    ctrl = getattr(model, "controller", None)
    if ctrl is None:
        return ()
    if not ctrl.prescribed and ctrl.feedforward_mass == 0 and not isinstance(ctrl.profile, ConstantSpeed):
        return ()
    return tuple(sorted(set(ctrl.profile.corners)))


def has_loads(scene) -> bool:
    """Whether the scene applies generalised loads beyond the paper's (a drive, modal damping, or
    the ``[load]`` section's force and gravity, :mod:`tricontact.sim.bodies.load`)."""
    return bool(scene.drive.enabled or (scene.plate.basis == "truss" and scene.truss.damping_ratio > 0)
                or has_load(scene))


@dataclass(frozen=True)
class Loads:
    """Applied loads at one state: generalised force Q (n,), drive force F (N), reference, powers (W).

    A prescribed drive's ``force`` and ``drive_power`` come from its multiplier, after the
    saddle-point solve (:func:`tricontact.sim.dynamics.eliminated.evaluate_staged` fills them in);
    ``load_power`` is ``Q_load . nu_dot`` of the ``[load]`` (:mod:`tricontact.sim.bodies.load`).
    """

    Q: np.ndarray
    force: float
    s_ref: float
    v_ref: float
    drive_power: float
    damping_power: float
    load_power: float = 0.0


def applied_loads(model, t: float, Phi_q: np.ndarray, tx_a: np.ndarray, s: float, s_dot: float,
                  eta_dot: np.ndarray, kin=None, v: np.ndarray | None = None) -> Loads:
    """Generalised forces of the drive, the modal damping and the ``[load]`` at one state.

    Parameters
    ----------
    model : Model
    t : float
        Time, s.
    Phi_q : (9, n) array
        Constraint Jacobian (:func:`tricontact.sim.contact.constraints.jacobians`); rows 0:3 are those of A.
    tx_a : (3,) array
        Deformed rail tangent dS/dx at A1 in b1 (dimensionless).
    s, s_dot : float
        LDU contact coordinate xi1 (m) and its rate (m/s).
    eta_dot : (NM,) array
        Modal rates.
    kin : CartKinematics, optional
        The cart's kinematics at the state; needed with a ``[load]``.
    v : (n,) array, optional
        Generalised speeds nu_dot; needed with a ``[load]`` (its power).

    Returns :class:`Loads`; ``Q`` adds to the Q of :func:`tricontact.sim.dynamics.eliminated.mass_and_forces`.
    Modal damping: ``Q_eta -= 2 zeta Omega eta_dot``, dissipating ``sum 2 zeta Omega eta_dot^2``.
    A prescribed drive adds nothing to Q (its force is a multiplier): ``force`` and
    ``drive_power`` are nan here until the solve fills them in.
    """
    Q = np.zeros(model.n_coords)
    force = s_ref = v_ref = drive_power = load_power = 0.0
    ctrl = model.controller
    if ctrl is not None and ctrl.prescribed:
        s_ref, v_ref, _ = ctrl.profile.at(t)
        force = drive_power = np.nan
    elif ctrl is not None:
        force, s_ref, v_ref, _ = ctrl.force(t, s, s_dot)
        norm = float(np.linalg.norm(tx_a))
        Q += Phi_q[0:3].T @ (force * tx_a / norm)
        drive_power = force * norm * s_dot
    c = model.damping
    Q[6:] -= c * eta_dot
    if model.load is not None:
        q_load = generalised_load(model, kin)
        Q += q_load
        load_power = float(q_load @ v)
    return Loads(Q, force, s_ref, v_ref, drive_power, float(c @ (eta_dot * eta_dot)), load_power)


def settling_time(t: np.ndarray, s: np.ndarray, s_dot: np.ndarray, target: float, tolerance: float,
                  speed: float, hold: float) -> float:
    """First sample time from which ``|s - target| <= tolerance`` and ``|s_dot| <= speed`` hold to the end.

    Returns nan when the run never settles, or settles less than ``hold`` seconds before its end.
    """
    ok = (np.abs(s - target) <= tolerance) & (np.abs(s_dot) <= speed)
    if not ok[-1]:
        return float("nan")
    bad = np.nonzero(~ok)[0]
    k = bad[-1] + 1 if len(bad) else 0
    ts = float(t[k])
    return ts if t[-1] - ts >= hold else float("nan")


def move_metrics(traj, scene) -> dict:
    """Figures of a driven run (a :class:`~tricontact.sim.io.trajectory.Trajectory` with the drive columns).

    * ``settling_time`` (s, nan if never): :func:`settling_time` with the scene's bounds;
    * ``final_error`` (m): ``s - target`` at the last sample;
    * ``overshoot`` (m): largest travel past the target, in the direction of the move (>= 0);
    * ``peak_tracking_error`` (m): largest ``|s - s_ref|`` during the run;
    * ``residual_error`` (m): largest ``|s - target|`` after the reference has stopped;
    * ``residual_deflection`` (m): largest ``|w_mid|`` (the truss face's mid-length deflection)
      after the reference has stopped: the truss's residual vibration;
    * ``peak_drive_force`` (N); ``peak_normal_force`` (N, per foot A, B, C: largest ``|f_n|``);
    * ``energy_balance_error`` (J): largest ``|E - E0 - W|`` over the samples, W the
      ``external_work`` column (:mod:`tricontact.sim.observables.energy_balance`: the drive's work less the damping's
      dissipation, by Gauss-Legendre quadrature of the power: on the dense output, or along the steps
      of a batched trig run) and E the ``energy``
      (``energy_inertial`` on a moving base, whose work W then includes).

    A constant-speed reference (``drive.profile = "constant"``) has no target: the figures that
    refer to it (settling, final error, overshoot, residuals) are nan.
    """
    d = scene.drive
    prof = profile_from_scene(scene)
    target = d.target if d.profile == "trapezoid" else np.nan
    t, s = traj.t, traj["s"]
    after = t >= prof.t_end
    direction = np.sign(prof.distance) or 1.0
    work = traj["external_work"]
    e = traj["energy_inertial"] if "energy_inertial" in traj.names else traj["energy"]
    return dict(
        settling_time=settling_time(t, s, traj["s_dot"], target, d.settle_tolerance, d.settle_speed,
                                    d.settle_hold),
        final_error=float(s[-1] - target),
        overshoot=float(max(0.0, np.max(direction * (s - target)))) if target == target else float("nan"),
        peak_tracking_error=float(np.max(np.abs(traj["tracking_error"]))),
        residual_error=float(np.max(np.abs(s[after] - d.target))) if after.any() else float("nan"),
        residual_deflection=float(np.max(np.abs(traj["w_mid"][after]))) if after.any() else float("nan"),
        peak_drive_force=float(np.max(np.abs(traj["drive_force"]))),
        peak_normal_force={f: float(np.max(np.abs(traj[f"f{f}_n"]))) for f in "ABC"},
        energy_balance_error=float(np.max(np.abs(e - e[0] - work))),
    )


def summary_lines(traj, scene) -> list[str]:
    """Console lines on a driven run (the headless command prints them)."""
    m = move_metrics(traj, scene)
    d = scene.drive
    settled = (f"settled at t = {m['settling_time']:.1f} s (|s - target| <= {d.settle_tolerance * 1e3:g} mm, "
               f"|s_dot| <= {d.settle_speed * 1e3:g} mm/s, held {d.settle_hold:g} s)"
               if m["settling_time"] == m["settling_time"] else "not settled by the end of the run")
    first = (f"drive: s = {traj['s'][-1]:.6f} m, target {d.target:g} m, final error {m['final_error']:.3e} m; {settled}"
             if d.profile == "trapezoid" else
             f"drive: s = {traj['s'][-1]:.6f} m at constant speed {d.speed:g} m/s from {scene.initial.a1_x:g} m")
    if d.mode == "prescribed":
        first += " (prescribed: s follows the reference as a constraint)"
    return [first,
            (f"drive: overshoot {m['overshoot']:.3e} m, " if d.profile == "trapezoid" else "drive: ")
            + f"peak tracking error {m['peak_tracking_error']:.3e} m, peak drive force {m['peak_drive_force']:.3g} N",
            f"drive: energy balance E - E0 - W within {m['energy_balance_error']:.2e} J (W = external_work: "
            "W_drive - D_damping + W_load by Gauss-Legendre quadrature of the power)"]
