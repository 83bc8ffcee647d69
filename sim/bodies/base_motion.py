"""A prescribed rigid motion of the plate's base (the inboard body's motion of paper Eq. 18).

The paper keeps the plate fixed to ground; here the plate's base frame b1 may move
relative to the inertial frame N by a prescribed law.  Formulation: **b1 stays
attached to the moving base** and every generalised coordinate keeps its meaning
relative to b1 (the hinge at p, the modes, the contact coordinates): the nine
contact constraints are relations between points both written in b1, so they,
their Jacobians and gamma are unchanged.  What changes are the inertial terms of
the equations of motion (Kane's equations with the partial velocities of the
relative motion; ``R_f^L(j)`` rate and ``omega^L(j)`` of Eq. 18 are the base
velocity ``v0`` and angular velocity ``omega`` below):

* a point at ``r`` (b1, from b1's origin) with relative velocity ``v_rel`` and
  relative acceleration ``a_rel`` has the inertial acceleration, in b1 components,
  ``a = a0 + alpha x r + omega x (omega x r) + 2 omega x v_rel + a_rel``;
* the cart's absolute angular velocity is ``W = omega + w_rel`` and its inertial
  rate ``W' = alpha + alpha_rel + omega x w_rel``, so Euler's equation
  ``I W' + W x I W`` (``I = R I_b R^T``) replaces ``I alpha_rel + w_rel x I w_rel``;
* the plate modes (``r = r0 + Phi eta``) get the modal inertial force
  ``f = A^T a0 + sum_ij B_ij (E_ij + K_ij eta) + 2 sum_ij skew(omega)_ij K_ij eta_dot``
  with ``B = skew(alpha) + skew(omega)^2`` and the modal invariants of
  :class:`PlateInertia` (``A = int Phi dm``, ``E_ij = int Phi_i r0_j dm``,
  ``K_ij = int Phi_i^T Phi_j dm``; ``sum_ij B_ij K_ij`` is the centrifugal modal
  stiffness ``int Phi^T omega~ omega~ Phi dm``, for transverse modes
  ``-(omega_x^2 + omega_y^2) I``: spin softening only; the geometric stiffening by the
  in-plane centrifugal stress is outside this linear modal model, as membrane
  stiffening is in the paper's).

Motion laws (:class:`BaseMotion`), combinable: a rotation about a fixed axis ``n``
through the point ``c`` (both given in b1 at t = 0, which coincides with N) at the
rate ``omega(t) = rate + angular_acceleration t``; a translation ``s(t) d`` along the
inertial unit vector ``d``, with constant acceleration (``s = v t + a t^2 / 2``) or
sinusoidal (``s = A sin(2 pi f t)``).  A point with b1 coordinates r sits in N at
``X = c + C0(t) (r - c) + s(t) d``, ``C0 = exp(theta(t) skew(n))``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.rotations import cross, skew

#: Composite Gauss-Legendre rule of the plate's modal invariants: fewest cells per side ...
QUAD_CELLS = 12
#: ... cells per half-wave of the analytic plate's highest wave number (a product of two modes
#: then has at most one period per cell: 8 points integrate it to 1e-15; two periods, 1e-10) ...
QUAD_CELLS_PER_HALF_WAVE = 2
#: ... and points per cell (exact for polynomials of degree 15 per cell).
QUAD_POINTS = 8
#: Mode values evaluated at once while integrating (doubles; 4e6 = 32 MB).
QUAD_BLOCK = 4_000_000


@dataclass(frozen=True)
class BaseState:
    """The base frame b1 at one instant.

    position : (3,) origin of b1 in N, m
    rotation : (3, 3) C0, b1 components -> N components
    v0 : (3,) velocity of b1's origin, b1 components, m/s
    omega : (3,) angular velocity of b1 in N, b1 components, rad/s
    a0 : (3,) acceleration of b1's origin, b1 components, m/s^2
    alpha : (3,) angular acceleration of b1, b1 components, rad/s^2
    """

    position: np.ndarray
    rotation: np.ndarray
    v0: np.ndarray
    omega: np.ndarray
    a0: np.ndarray
    alpha: np.ndarray

    def velocity_of(self, r: np.ndarray) -> np.ndarray:
        """Transport velocity ``v0 + omega x r`` of points r (..., 3) of b1, m/s (b1 components)."""
        return self.v0 + cross(np.broadcast_to(self.omega, np.shape(r)), r)

    def acceleration_of(self, r: np.ndarray, v_rel: np.ndarray, a_rel: np.ndarray) -> np.ndarray:
        """Inertial acceleration (..., 3) of points at r with relative velocity and acceleration, m/s^2.

        ``a0 + alpha x r + omega x (omega x r) + 2 omega x v_rel + a_rel``, b1 components.
        """
        w = np.broadcast_to(self.omega, np.shape(r))
        al = np.broadcast_to(self.alpha, np.shape(r))
        return (self.a0 + cross(al, r) + cross(w, cross(w, r)) + 2.0 * cross(w, v_rel) + a_rel)


@dataclass(frozen=True)
class BaseMotion:
    """The prescribed law of the base frame (see the module docstring); built from ``scene.base``.

    rotates, translates : bool
    axis : (3,) unit vector n; centre : (3,) c, m (both b1 = N at t = 0)
    rate : float, rad/s; angular_acceleration : float, rad/s^2
    direction : (3,) unit vector d in N; law : str (:data:`tricontact.sim.scenes.validate.TRANSLATION_LAWS`)
    velocity (m/s), acceleration (m/s^2): constant-acceleration law
    amplitude (m), frequency (Hz): sinusoidal law
    """

    rotates: bool
    translates: bool
    axis: np.ndarray
    centre: np.ndarray
    rate: float
    angular_acceleration: float
    direction: np.ndarray
    law: str
    velocity: float
    acceleration: float
    amplitude: float
    frequency: float

    @classmethod
    def from_params(cls, b) -> "BaseMotion":
        axis = np.array(b.rotation_axis, dtype=float)
        d = np.array(b.translation_direction, dtype=float)
        return cls(rotates="rotation" in b.motion, translates="translation" in b.motion,
                   axis=axis / np.linalg.norm(axis), centre=np.array(b.rotation_centre, dtype=float),
                   rate=b.rotation_rate, angular_acceleration=b.rotation_acceleration,
                   direction=d / np.linalg.norm(d), law=b.translation_law, velocity=b.translation_velocity,
                   acceleration=b.translation_acceleration, amplitude=b.translation_amplitude,
                   frequency=b.translation_frequency)

    def angle(self, t: float) -> tuple[float, float, float]:
        """Turn angle theta (rad), rate (rad/s) and angular acceleration (rad/s^2) about the axis."""
        if not self.rotates:
            return 0.0, 0.0, 0.0
        al = self.angular_acceleration
        return self.rate * t + 0.5 * al * t * t, self.rate + al * t, al

    def travel(self, t: float) -> tuple[float, float, float]:
        """Translation s (m), its rate (m/s) and acceleration (m/s^2) along the direction d."""
        if not self.translates:
            return 0.0, 0.0, 0.0
        if self.law == "sinusoid":
            w = 2.0 * np.pi * self.frequency
            s, c = np.sin(w * t), np.cos(w * t)
            return self.amplitude * s, self.amplitude * w * c, -self.amplitude * w * w * s
        a, v = self.acceleration, self.velocity
        return v * t + 0.5 * a * t * t, v + a * t, a

    def at(self, t: float) -> BaseState:
        """The base frame at time t (s)."""
        th, rate, acc = self.angle(t)
        n, c = self.axis, self.centre
        K = skew(n)
        C0 = np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * (K @ K)
        s, sd, sdd = self.travel(t)
        omega, alpha = rate * n, acc * n      # the axis is fixed: same components in b1 and N
        d_b1 = C0.T @ self.direction
        v0 = -cross(omega, c) + sd * d_b1
        a0 = -cross(alpha, c) - cross(omega, cross(omega, c)) + sdd * d_b1
        return BaseState(position=c - C0 @ c + s * self.direction, rotation=C0, v0=v0, omega=omega,
                         a0=a0, alpha=alpha)


@dataclass(frozen=True)
class PlateInertia:
    """Modal invariants of the plate over its reference surface (r0 = (x, y, 0) in b1).

    mass : float, kg;  first : (3,) int r0 dm, kg m;  second : (3, 3) int r0 r0^T dm, kg m^2
    A : (3, NM) int Phi dm, sqrt(kg)
    E : (3, 3, NM) ``E[i, j] = int Phi_i r0_j dm``, sqrt(kg) m
    K : (3, 3, NM, NM) ``K[i, j] = int Phi_i^T Phi_j dm`` (dimensionless; sum_i K[i, i] = I for
        mass-normalised modes)

    Computed by a composite Gauss-Legendre rule (:data:`QUAD_CELLS` x :data:`QUAD_POINTS`
    points per side) from the basis, so any :class:`~tricontact.sim.bodies.basis.ModalBasis` works;
    ``dm = density thickness dx dy``.
    """

    mass: float
    first: np.ndarray
    second: np.ndarray
    A: np.ndarray
    E: np.ndarray
    K: np.ndarray

    @classmethod
    def of(cls, basis, areal_density: float, cells: int = QUAD_CELLS, points: int = QUAD_POINTS) -> "PlateInertia":
        g, w = np.polynomial.legendre.leggauss(points)

        def rule(length):
            h = length / cells
            x = ((np.arange(cells)[:, None] + 0.5) * h + 0.5 * h * g[None, :]).ravel()
            return x, np.tile(0.5 * h * w, cells)

        xs, wx = rule(basis.length_x)
        ys, wy = rule(basis.length_y)
        nm = len(basis.frequencies)
        A, E, K = np.zeros((3, nm)), np.zeros((3, 3, nm)), np.zeros((3, 3, nm, nm))
        first, second, mass = np.zeros(3), np.zeros((3, 3)), 0.0
        lines = max(1, QUAD_BLOCK // (3 * nm * len(ys)))
        for k in range(0, len(xs), lines):          # a block of lines of points at a time (memory)
            X, Y = (g.ravel() for g in np.meshgrid(xs[k:k + lines], ys, indexing="ij"))
            u = basis.evaluate(X, Y).u                             # (P, 3, NM)
            dm = areal_density * np.outer(wx[k:k + lines], wy).ravel()   # (P,)
            r0 = np.stack([X, Y, np.zeros_like(X)], axis=1)
            mass += dm.sum()
            first += dm @ r0
            second += np.einsum("p,pi,pj->ij", dm, r0, r0)
            A += np.einsum("p,pik->ik", dm, u)
            E += np.einsum("p,pik,pj->ijk", dm, u, r0)
            c = np.flatnonzero(np.any(u != 0.0, axis=(0, 2)))     # components that move (transverse: z)
            Ud = (u[:, c, :] * np.sqrt(dm)[:, None, None]).reshape(len(X), -1)
            K[np.ix_(c, c)] += (Ud.T @ Ud).reshape(len(c), nm, len(c), nm).transpose(0, 2, 1, 3)
        for a in (first, second, A, E, K):
            a.setflags(write=False)
        return cls(float(mass), first, second, A, E, K)

    def modal_inertial_force(self, bs: BaseState, eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
        """``f`` (NM,) of the module docstring, ``int Phi^T (a - Phi eta_ddot) dm``, sqrt(kg) m/s^2.

        The modal equation reads ``eta_ddot + Omega^2 eta + f = (contact forces)``;
        eta (NM,) in sqrt(kg) m, eta_dot (NM,) in sqrt(kg) m/s.
        """
        W = skew(bs.omega)
        B = skew(bs.alpha) + W @ W
        return (bs.a0 @ self.A + np.einsum("ij,ijk->k", B, self.E)
                + np.einsum("ij,ijkl,l->k", B, self.K, eta) + 2.0 * np.einsum("ij,ijkl,l->k", W, self.K, eta_dot))

    def second_moment(self, eta: np.ndarray) -> np.ndarray:
        """``int r r^T dm`` (3, 3) of the deformed plate, r = r0 + Phi eta, kg m^2."""
        Ee = self.E @ eta
        return self.second + Ee + Ee.T + np.einsum("ijkl,k,l->ij", self.K, eta, eta)

    def moment_of(self, eta: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``N(x) = int r (Phi x)^T dm`` (3, 3) for a modal vector x (e.g. eta_dot, eta_ddot)."""
        return (self.E @ x).T + np.einsum("ijkl,k,l->ij", self.K, eta, x)


@dataclass(frozen=True)
class MovingBase:
    """What a model with a moving base holds: the law and the plate's modal invariants."""

    motion: BaseMotion
    plate: PlateInertia


def build_moving_base(scene, basis) -> MovingBase | None:
    """The moving base of a scene, or None when ``base.motion = "none"`` (the paper's fixed plate)."""
    if scene.base.motion == "none":
        return None
    p = scene.plate
    if p.basis == "fe":               # one cell per element: no kinks inside a cell
        cells = p.fe_elements
    else:                             # the analytic plate: resolve its highest wave number
        waves = max(np.max(basis.kx) * basis.length_x, np.max(basis.ky) * basis.length_y) / np.pi
        cells = max(QUAD_CELLS, int(np.ceil(QUAD_CELLS_PER_HALF_WAVE * waves)))
    return MovingBase(BaseMotion.from_params(scene.base), PlateInertia.of(basis, p.density * p.thickness, cells))


def axial(Y: np.ndarray) -> np.ndarray:
    """``eps_ijk Y_jk`` (..., 3) of (..., 3, 3) matrices: ``int r x s dm = axial(int r s^T dm)``."""
    return np.stack([Y[..., 1, 2] - Y[..., 2, 1], Y[..., 2, 0] - Y[..., 0, 2], Y[..., 0, 1] - Y[..., 1, 0]], axis=-1)


def base_forces(model, kin, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
    """Generalised inertial forces of the moving base frame, (n,), added to Q of Eq. 14.

    ``kin`` is the (exact) :class:`~tricontact.sim.contact.kinematics.CartKinematics` at the state (q, v): the
    generalised coordinates and speeds (n,); t in s.  Cart: ``-m Jc^T (a0 + alpha x r + omega x (omega x r) + 2 omega x v_rel)
    - Jw^T (I (alpha + omega x w_rel) + W x I W - w_rel x I w_rel)``; plate: ``-f`` of
    :meth:`PlateInertia.modal_inertial_force`.  Zero motion gives exactly zero.
    """
    base = model.base
    bs = base.motion.at(t)
    Jc, r_cm = kin.J[3], kin.points[3]
    extra = bs.acceleration_of(r_cm, Jc @ v, np.zeros(3))
    I_s = kin.R @ model.inertia @ kin.R.T
    w_rel = kin.omega
    W = bs.omega + w_rel
    ang = I_s @ (bs.alpha + cross(bs.omega, w_rel)) + cross(W, I_s @ W) - cross(w_rel, I_s @ w_rel)
    Q = -model.mass * (Jc.T @ extra) - kin.Jw.T @ ang
    plate = slice(6, 6 + model.n_modes)
    Q[plate] -= base.plate.modal_inertial_force(bs, q[plate], v[plate])
    return Q
