"""Putting a state on the constraint manifold: initial assembly and projection.

* :func:`assemble` -- the initial configuration by Newton's method from the scene's
  modal amplitudes (held fixed) and the material position of A1 (xi1 held fixed):
  nine equations Eq. 15-17 in y (3), theta (3), xi2, xi3, xi4; then consistent
  velocities from the five kept velocity constraints plus the rail speed of A.
  Planar mode (six xi): A1 = (a1_x, rail1_y) and B1's y = rail1_y held, the other
  nine unknowns solved; velocities from the three kept constraints plus the
  mass-centre velocity (x, y) and the yaw rate (:func:`tricontact.sim.contact.planar.launch_rows`).
* :func:`project` -- geometric constraint control (Yoon et al., paper Ref. 17):
  the cart coordinates (y, theta) and xi brought back onto Phi = 0 by minimum-norm
  Gauss-Newton steps, and the cart rates onto J5 nu_dot = 0 by a minimum-norm
  correction.  The plate's modal state is never changed: it is the independent
  part of the state.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bodies.drive import prescribed_drive
from ..contact.constraints import eliminate, jacobians, material_points, plate_surface, residual
from ..core.errors import AssemblyError, ContactLeftPlate, InputError, RunStopped, SingularConstraints
from ..contact.kinematics import cart_kinematics
from ..model import Model
from ..core.tolerances import ASSEMBLY_MAX_ITER, ASSEMBLY_TOL, PROJECTION_MAX_ITER, PROJECTION_TOL, VELOCITY_TOL
from ..core.state import MODAL, RIGID, TRANSLATION



@dataclass
class ProjectionStats:
    """Counter of the projection work: Gauss-Newton iterations (the stepper counts projections)."""

    newton_iterations: int = 0


def position_system(model: Model, q: np.ndarray, xi: np.ndarray):
    """Nine position constraints Phi (9,) m and their Jacobians Phi_q (9, n), Phi_xi (9, n_xi) at (q, xi)."""
    zero = np.zeros(model.n_coords)
    kin = cart_kinematics(model, q, zero)
    surf = plate_surface(model, xi, q[MODAL])
    Phi_q, Phi_xi = jacobians(model, kin, surf)
    return residual(kin.points, surf), Phi_q, Phi_xi


def assemble(model: Model) -> tuple[np.ndarray, int]:
    """Initial flat state on the constraints, and the Newton iterations used.

    Raises :class:`AssemblyError` when Newton's method does not converge (an absurd
    amplitude) or the assembled contact points lie outside the plate.  A flexible cart
    with ``cart.start_deflected`` (the default) starts with its legs at their
    quasi-static deflection under the initial loads (:func:`_settle_cart_modes`).
    ``initial.static``: every mode starts at rest in its static deflection under the loads
    (:func:`settle_static`; for a flexible cart that includes its legs).
    """
    state, it = _assemble(model)
    if model.scene.initial.static:
        state, more = settle_static(model, state)
        return state, it + more
    if model.cart is not None and model.scene.cart.start_deflected:
        state, more = _settle_cart_modes(model, state)
        it += more
    return state, it


#: The static start has converged when the modal accelerations (every rate zero, A1 held) are
#: below this fraction of the modal forces in play (the largest of the first residual and of
#: Omega^2 eta): Newton converges in 2-3 iterations to rounding on the near-linear equations.
STATIC_TOL = 1e-12
#: Newton iterations allowed for the static start (Broyden's from the modes' own stiffness: 5-8 on moving-load).
STATIC_MAX_ITER = 30
#: Relative step of its finite-difference Jacobian (on eta scaled by the deflection's size: the
#: residual is linear in eta but for the geometry's small part, so the difference is exact to ~1e-8).
STATIC_FD_STEP = 1e-6
#: A chord step (the last Jacobian kept) must cut the modal accelerations by this factor, or the
#: Jacobian is rebuilt: NM re-assemblies each, so it is kept while it serves.
STATIC_CHORD_RATE = 0.1


def _static_jacobian(accel, eta: np.ndarray, r: np.ndarray, size: float, om2: np.ndarray) -> np.ndarray:
    """The static start's Jacobian d(eta_ddot)/d(eta) (NM, NM) by forward differences at ``eta`` (residual ``r``,
    of size ``size``): NM re-assemblies (:data:`STATIC_FD_STEP`)."""
    h = STATIC_FD_STEP * max(np.max(np.abs(eta)), size / max(np.max(om2), 1e-300), 1e-9)
    return np.column_stack([(accel(eta + h * e)[1] - r) / h for e in np.eye(len(eta))])


def settle_static(model: Model, state: np.ndarray) -> tuple[np.ndarray, int]:
    """The static start (``initial.static``): every mode at rest in static equilibrium at t = 0.

    Unknowns: all modal amplitudes eta (NM,) (a flexible cart's too).  Residual: their
    accelerations ``eta_ddot(eta)`` (:func:`tricontact.sim.dynamics.eliminated.evaluate_staged` with every rate zero and
    A1 held at its station, ``hold = True``), i.e. the modal equations of Eq. 25 at rest,
    ``Omega^2 eta = Q_eta + Phi_eta^T lambda``: the loads (:mod:`tricontact.sim.bodies.load`) and the contact
    forces that carry them, the cart held by the five kept constraints and the hold row.  At each
    trial eta the cart is re-assembled on the deflected plate (xi1 held at ``initial.a1_x``);
    Broyden's method from the modes' own stiffness ``-Omega^2`` (the contacts' part of the Jacobian is of
    the cart's low rank, which the rank-one updates learn in a few steps); where a step fails to cut the
    residual, Newton's with a finite-difference Jacobian (NM re-assemblies, :func:`_static_jacobian`), kept
    as a chord while each step cuts the residual by :data:`STATIC_CHORD_RATE`: the equations are linear in
    eta but for the geometry's small part.

    Returns the assembled state with the modes at rest in that deflection and the cart launched
    as :func:`assemble` launches it (``initial.cart_speed``, or a prescribed travel's speed at
    t = 0), and the assembly's Newton iterations.  Raises :class:`AssemblyError` naming
    ``initial.static`` when Newton's method does not converge (e.g. a mode of zero frequency: a
    free plate has no static equilibrium under a net load).
    """
    from .eliminated import evaluate_staged

    lay = model.layout
    om2 = model.omega2
    total = 0

    def accel(eta):
        nonlocal total
        try:
            st, more = _assemble(model, modal=eta)
            total += more
            rest = st.copy()
            rest[lay.v] = 0.0
            return st, evaluate_staged(model, rest, 0.0, hold=True).nu_ddot[6:]
        except (InputError, RunStopped) as exc:     # a Newton step threw the plate out of shape
            why = exc.reason if hasattr(exc, "reason") else str(exc)
            raise AssemblyError("initial.static", True, f"the static start failed at a trial deflection ({why}); "
                                "start from initial.etaN instead with initial.static = false") from None

    eta = np.array(state[lay.q][6:], dtype=float)
    state, r = accel(eta)
    scale = max(np.max(np.abs(r)), np.max(np.abs(om2 * eta)))
    # The residual is -Omega^2 eta plus the contacts' part, whose dependence on eta is of low rank (the cart's
    # few degrees of freedom): Broyden's updates learn it from -Omega^2, and the finite-difference Jacobian
    # (NM re-assemblies) is built only where a step fails to cut the residual.
    Jac, exact = -np.diag(om2), False
    for _ in range(STATIC_MAX_ITER):
        size = np.max(np.abs(r))
        if size <= STATIC_TOL * scale:
            return state, total
        try:
            step = np.linalg.solve(Jac, -r)
        except np.linalg.LinAlgError:
            step = None
        if step is None or not np.all(np.isfinite(step)):
            if exact:
                break
            Jac, exact = _static_jacobian(accel, eta, r, size, om2), True
            continue
        eta_new = eta + step
        state_new, r_new = accel(eta_new)
        if np.max(np.abs(r_new)) > (STATIC_CHORD_RATE if exact else 1.0) * size:
            if not exact:                          # Broyden lost its way: the Jacobian itself, from here
                Jac, exact = _static_jacobian(accel, eta, r, size, om2), True
                continue
            Jac = _static_jacobian(accel, eta_new, r_new, np.max(np.abs(r_new)), om2)
        else:                                      # Broyden's ("good") rank-one update
            Jac = Jac + np.outer(r_new - r - Jac @ step, step) / (step @ step)
        eta, state, r = eta_new, state_new, r_new
    raise AssemblyError("initial.static", True, f"the static start did not converge in {STATIC_MAX_ITER} Newton "
                        f"iterations (modal accelerations {np.max(np.abs(r)):.3g} of {scale:.3g}); "
                        "start from initial.etaN instead with initial.static = false")


#: The flexible cart's legs are settled when the cart modes' accelerations are below this
#: fraction of their elastic accelerations Omega_c^2 |zeta| (Newton converges quadratically).
SETTLE_TOL = 1e-12
#: Newton iterations allowed to settle the legs.
SETTLE_MAX_ITER = 20
#: Relative step of the finite-difference Jacobian of the settling Newton iteration (on zeta
#: scaled by the static deflection size; the residual is linear to ~1e-8 there).
SETTLE_FD_STEP = 1e-6


def _settle_cart_modes(model: Model, state: np.ndarray) -> tuple[np.ndarray, int]:
    """The legs of the hinge chain's flexible cart settled (:func:`settle_legs`) from ``state``."""
    from .eliminated import evaluate_staged

    npl = model.n_plate_modes
    return settle_legs(model, state, lambda zeta: _assemble(model, zeta),
                       lambda st: evaluate_staged(model, st, 0.0).nu_ddot[6 + npl:])


def settle_legs(model: Model, state: np.ndarray, assemble_at, leg_accelerations) -> tuple[np.ndarray, int]:
    """Cart modes at rest and in equilibrium at t = 0: ``zeta_ddot(zeta) = 0`` with ``zeta_dot = 0``.

    The legs carry the contact forces, so their modal accelerations depend strongly on
    their deflection through the constraints (a foot held on the plate): Newton's method
    on ``zeta_ddot(zeta) = 0``, the cart re-assembled on the constraints at each trial
    zeta, with a finite-difference Jacobian (NMc re-assemblies per iteration).  ``state`` is the
    formulation's state assembled at zeta = 0, ``assemble_at(zeta)`` its assembly at ``zeta`` (NMc,) and its
    Newton iterations, ``leg_accelerations(state)`` the cart modes' accelerations (NMc,) there: the hinge
    chain's (clamped modes) or the inertial formulation's (free-free modes in the mean axes).
    Returns the settled state and the assemblies' iterations.
    """
    npl = model.n_plate_modes
    om2 = model.omega2[npl:]
    nc = len(om2)
    total = 0

    def accel(zeta):
        nonlocal total
        st, more = assemble_at(zeta)
        total += more
        return st, leg_accelerations(st)

    zeta = np.zeros(nc)
    zdd = leg_accelerations(state)
    for _ in range(SETTLE_MAX_ITER):
        if np.max(np.abs(zdd)) <= SETTLE_TOL * max(1.0, np.max(np.abs(om2 * zeta))):
            return state, total
        h = SETTLE_FD_STEP * max(np.max(np.abs(zdd / om2)), np.max(np.abs(zeta)), 1e-9)
        Jac = np.column_stack([(accel(zeta + h * e)[1] - zdd) / h for e in np.eye(nc)])
        try:
            step = np.linalg.solve(Jac, -zdd)
        except np.linalg.LinAlgError:
            break
        zeta = zeta + step
        state, zdd = accel(zeta)
    raise AssemblyError("cart.start_deflected", True, f"the legs did not settle in {SETTLE_MAX_ITER} Newton "
                        f"iterations (modal accelerations {np.max(np.abs(zdd)):.3g}); start them undeformed "
                        f"with cart.start_deflected = false")


def _assemble(model: Model, cart_zeta: np.ndarray | None = None,
              modal: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """:func:`assemble` with the flexible cart's modes held at ``cart_zeta`` (default 0), or
    every mode (plate and cart, (NM,)) at ``modal`` (the static start's trial amplitudes)."""
    sc = model.scene
    n = model.n_coords
    eta = np.zeros(model.n_modes)
    for k, val in sc.initial.eta.items():
        eta[k - 1] = val
    if cart_zeta is not None:
        eta[model.n_plate_modes:] = cart_zeta
    if modal is not None:
        eta = np.array(modal, dtype=float)
    eta_dot = np.zeros(model.n_modes)
    for k, val in sc.initial.eta_dot.items():
        eta_dot[k - 1] = val
    a2, b2, c2 = (np.array(p) for p in (sc.cart.leg_a, sc.cart.leg_b, sc.cart.leg_c))
    A1 = np.array([sc.initial.a1_x, model.rail1_y, 0.0])
    q = np.zeros(n)
    q[MODAL] = eta
    q[TRANSLATION] = A1 + (model.r_q - a2) - model.r_p
    q[2] += float(model.basis.evaluate(A1[0], A1[1]).u[0, 2] @ eta)
    xi = np.array([A1[0], A1[0] + b2[0] - a2[0], A1[0] + c2[0] - a2[0], A1[1] + c2[1] - a2[1]])
    free = np.array([1, 2, 3])                  # xi solved by the Newton assembly (xi1 held)
    if model.planar:                            # A1 and B1's y held, on the line y = rail1_y
        xi = np.array([A1[0], A1[1], xi[1], A1[1], xi[2], xi[3]])
        free = np.array([2, 4, 5])
    amplitude = _describe_initial(sc)
    for it in range(1, ASSEMBLY_MAX_ITER + 1):
        Phi, Phi_q, Phi_xi = position_system(model, q, xi)
        if not np.all(np.isfinite(Phi)):
            break
        if np.max(np.abs(Phi)) <= ASSEMBLY_TOL:
            break
        A = np.hstack([Phi_q[:, :6], Phi_xi[:, free]])
        try:
            step = np.linalg.solve(A, -Phi)
        except np.linalg.LinAlgError:
            raise AssemblyError(amplitude[0], amplitude[1], "assembly Jacobian is singular") from None
        q[RIGID] += step[:6]
        xi[free] += step[6:]
        if np.max(np.abs(step)) > 1e3 * max(model.basis.length_x, model.basis.length_y):
            break
    else:
        it = ASSEMBLY_MAX_ITER + 1
    Phi = position_system(model, q, xi)[0]
    if not (np.all(np.isfinite(Phi)) and np.max(np.abs(Phi)) <= ASSEMBLY_TOL):
        raise AssemblyError(amplitude[0], amplitude[1],
                            f"Newton assembly of the cart on the deformed plate did not converge "
                            f"in {ASSEMBLY_MAX_ITER} iterations (residual {np.max(np.abs(Phi)):.3g} m)")
    check_xi_on_plate(model, xi, 0.0, AssemblyError, amplitude)
    # Consistent velocities: J5 nu_dot = 0 and xi1_dot = cart_speed, eta_dot given.
    v = np.zeros(n)
    v[MODAL] = eta_dot
    kin = cart_kinematics(model, q, v)
    surf = plate_surface(model, xi, eta)
    elim = eliminate(*jacobians(model, kin, surf))
    if model.planar:
        from ..contact.planar import launch_rows

        rows, rates, key = launch_rows(model, kin, sc.initial)
    elif prescribed_drive(model) is not None:     # launched at the prescribed travel's speed (tricontact.sim.bodies.drive)
        rows, rates, key = elim.xi_of_v[[0]], np.array([model.controller.profile.at(0.0)[1]]), "drive.speed"
    else:
        rows, rates, key = elim.xi_of_v[[0]], np.array([sc.initial.cart_speed]), "initial.cart_speed"
    A = np.vstack([elim.J5[:, :6], rows[:, :6]])
    b = -np.concatenate([elim.J5[:, 6:] @ eta_dot, rows[:, 6:] @ eta_dot - rates])
    try:
        v[RIGID] = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        section, name = key.split(".")
        raise AssemblyError(key, getattr(getattr(sc, section), name),
                            "velocity constraints are singular at the initial configuration") from None
    return model.layout.pack(q, v, xi), it


def _describe_initial(scene) -> tuple[str, object]:
    eta = dict(scene.initial.eta)
    if len(eta) == 1:
        k, val = next(iter(eta.items()))
        return f"initial.eta{k}", val
    return "initial.eta", eta


def check_xi_on_plate(model: Model, xi: np.ndarray, t: float, error=ContactLeftPlate, amplitude=None) -> None:
    """Raise ``error`` (ContactLeftPlate, or AssemblyError naming ``amplitude``) if a contact
    point's material coordinates ``xi`` (4,) or, planar, (6,) lie outside the plate."""
    r = material_points(model, xi)
    a, b = model.basis.length_x, model.basis.length_y
    for name, (x, y) in zip("ABC", r):
        if not (0.0 <= x <= a and 0.0 <= y <= b):
            msg = f"contact point {name}1 at ({x:.6g}, {y:.6g}) m left the plate (0..{a:g}, 0..{b:g})"
            if error is AssemblyError:
                raise AssemblyError(amplitude[0], amplitude[1], msg)
            raise error(t, msg)


def plate_margin(model: Model, xi: np.ndarray) -> float:
    """Smallest distance (m) of a contact point's material coordinates inside the plate; < 0 outside."""
    r = material_points(model, xi)
    a, b = model.basis.length_x, model.basis.length_y
    return float(min(r[:, 0].min(), (a - r[:, 0]).min(), r[:, 1].min(), (b - r[:, 1]).min()))


def project(model: Model, flat: np.ndarray, stats: ProjectionStats, t: float = np.nan) -> np.ndarray:
    """Geometric constraint control: positions then velocities onto the constraints.

    Returns a new flat state (or ``flat`` itself when it is already within
    :data:`PROJECTION_TOL` and :data:`VELOCITY_TOL`).  Only y, theta, xi and
    their rates change.
    """
    lay = model.layout
    q, v, xi = flat[lay.q].copy(), flat[lay.v].copy(), flat[lay.xi].copy()
    changed = False
    drive = prescribed_drive(model) if np.isfinite(t) else None    # s = xi1 held on its reference
    free = slice(0, None)
    if drive is not None:
        s_ref, v_ref, _ = drive.profile.at(t)
        free = slice(1, None)
        if abs(xi[0] - s_ref) > PROJECTION_TOL:
            xi[0] = s_ref
            changed = True
    for _ in range(PROJECTION_MAX_ITER):
        Phi, Phi_q, Phi_xi = position_system(model, q, xi)
        if np.max(np.abs(Phi)) <= PROJECTION_TOL:
            break
        A = np.hstack([Phi_q[:, :6], Phi_xi[:, free]])
        step = np.linalg.lstsq(A, -Phi, rcond=None)[0]
        q[RIGID] += step[:6]
        xi[free] += step[6:]
        stats.newton_iterations += 1
        changed = True
    else:
        raise SingularConstraints(t, f"position projection did not converge (residual {np.max(np.abs(Phi)):.3g} m)")
    kin = cart_kinematics(model, q, v)
    surf = plate_surface(model, xi, q[MODAL])
    elim = eliminate(*jacobians(model, kin, surf))
    J, err = elim.J5, elim.J5 @ v
    if drive is not None:              # and s_dot on the reference's rate
        J, err = np.vstack([J, elim.xi_of_v[0]]), np.append(err, elim.xi_of_v[0] @ v - v_ref)
    if np.max(np.abs(err)) > VELOCITY_TOL:
        v[RIGID] -= np.linalg.lstsq(J[:, :6], err, rcond=None)[0]
        changed = True
    if not changed:
        return flat
    return lay.pack(q, v, xi)
