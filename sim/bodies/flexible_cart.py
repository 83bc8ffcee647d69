"""A flexible cart: a rigid deck on three legs that bend as cantilevers (paper Eq. 7, 11, 22 for body j).

The cart model (``cart.modes > 0``):

* a rigid deck carrying the hinge node q, its mass centre ``c0`` and inertia ``I0``
  chosen so that the whole undeformed cart has the scene's mass, its mass centre
  at the origin of b2 and the scene's principal inertias there: the rigid-cart
  limit of this model is exactly the rigid cart of the paper;
* three straight legs, one per foot, from a hip on the deck ``cart.leg_length``
  above the foot (along b23) down to the foot A2, B2 or C2; each a uniform
  Euler-Bernoulli beam of bending stiffness ``EI`` (``cart.leg_bending_stiffness``,
  N m^2, the same in both bending planes) and mass ``cart.leg_mass`` (kg), clamped
  to the deck at the hip, rigid along its axis, split into ``cart.leg_elements``
  elements with the mass lumped at the nodes (half an element at the hip, which
  joins the deck, and at the foot; one element at interior nodes);
* no rotary inertia at the lumped masses (the rotation degrees of freedom are
  statically condensed, Guyan), so the kinetic energy of the model is *exactly*
  ``1/2 m0 |v_c0|^2 + 1/2 w.I0 w + sum_k 1/2 m_k |v_k|^2``: the mass matrix is
  complete, computed point by point in :func:`tricontact.sim.dynamics.eliminated.mass_and_forces`, and
  the modal inertia invariants (:meth:`FlexibleCart.invariants`) are reported.

The modes are those of each leg clamped to the deck, so they are cantilever modes
relative to b2: the elastic displacement and rotation at q (on the deck) vanish
identically and Eq. 2 and 5 keep their rigid form (``u_q = 0``, ``u'_q = 0``); the
reference frame b2 is the deck's.  Each leg has ``leg_elements`` modes per plane;
the legs are identical, so each frequency is six-fold (3 legs x 2 planes): modes are
built per leg and plane (never mixed by an eigensolver), ordered by frequency, then
leg A, B, C, then bending along b21 before b22, and signed so the foot moves along
+b21 / +b22.  Mass-normalised: ``Phi^T diag(m) Phi = I`` (units: m per sqrt(kg) m).

With ``cart.frame = "mean"`` (:func:`mean_axes`) the same legs give the free-free modes of the whole cart and
b2 is its mean axes: the linear floating-frame model, whose mass matrix is constant (the inertial formulation
and the trigonometric methods run it); the model above is its exact reference, second order apart.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.linalg import eigh

from .basis import ModalSample
from ..core.errors import SceneError

#: The clamped-free uniform beam's first eigenvalue ``beta1 L`` (root of cos x cosh x = -1).
CANTILEVER_BETA1_L = 1.8751040687119611


def cantilever_stiffness(n_elements: int, length: float, bending_stiffness: float):
    """Stiffness of a clamped-free Hermite beam in one plane and its condensed form.

    Nodes 1..n at distances ``i length / n`` from the clamp (node 0 clamped), each with a
    deflection w (m) and a slope t = dw/ds (rad).  Returns ``K`` (2n, 2n), the index
    arrays ``w`` and ``t`` of its deflection and slope rows, and the translational
    stiffness (n, n) N/m with the massless slopes eliminated statically (Guyan):
    ``K_ww - K_wt K_tt^-1 K_tw``.
    """
    n, h, EI = n_elements, length / n_elements, bending_stiffness
    ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    K = np.zeros((2 * n + 2, 2 * n + 2))                 # dofs (w_i, t_i), i = 0..n
    for e in range(n):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
    K = K[2:, 2:]                                        # clamp node 0
    w, t = np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)
    condensed = K[np.ix_(w, w)] - K[np.ix_(w, t)] @ np.linalg.solve(K[np.ix_(t, t)], K[np.ix_(t, w)])
    return K, w, t, condensed


def bar_stiffness(n_elements: int, length: float, axial_stiffness: float) -> np.ndarray:
    """Axial stiffness (n, n) N/m of a clamped-free bar of ``EA = axial_stiffness`` N, nodes 1..n."""
    k = axial_stiffness * n_elements / length
    K = 2.0 * k * np.eye(n_elements) - k * (np.eye(n_elements, k=1) + np.eye(n_elements, k=-1))
    K[-1, -1] = k
    return K


def _leg_modes(K: np.ndarray, node_m: np.ndarray):
    """Eigenvalues (n,) rad^2/s^2 and mass-orthonormal modes (n, n), signed so the foot moves along +axis."""
    lam, vec = eigh(K, np.diag(node_m))
    return lam, vec * np.sign(vec[-1])


def lumped_masses(n_elements: int, mass: float) -> np.ndarray:
    """Node masses (n,) kg of a uniform leg of ``mass`` kg, nodes 1..n (the hip's half element,
    ``mass / (2 n)``, belongs to the deck)."""
    me = mass / n_elements
    m = np.full(n_elements, me)
    m[-1] = 0.5 * me
    return m


@dataclass(frozen=True, eq=False)
class FlexibleCart:
    """The deck-and-legs cart of the module docstring, built from the scene's cart keys.

    Attributes (b2 components, origin at the undeformed mass centre)
    ----------
    points : (K, 3) array
        Lumped leg masses: leg A's nodes hip to foot, then B's, then C's, m.
    masses : (K,) array
        Their masses, kg.
    foot_rows : (3,) int array
        Rows of ``points`` that are the feet A2, B2, C2.
    phi : (K, 3, NMc) array
        Mode displacements at the lumped masses, m per sqrt(kg) m.
    foot_slopes : (3, 3, NMc) array
        Elastic rotation of the leg's tip section at A2, B2, C2 (rad per modal unit, b2):
        reported; point contacts do not use them.
    frequencies : (NMc,) array
        Natural frequencies of the legs clamped to the deck, rad/s.
    labels : tuple of str
        ``"A1x"``: leg A, first mode, bending along b21.
    deck_mass : float
        m0, kg.  ``deck_centre`` (3,) c0, m.  ``deck_inertia`` (3, 3) I0 about c0, kg m^2.
    """

    points: np.ndarray
    masses: np.ndarray
    foot_rows: np.ndarray
    phi: np.ndarray
    foot_slopes: np.ndarray
    frequencies: np.ndarray
    labels: tuple[str, ...]
    deck_mass: float
    deck_centre: np.ndarray
    deck_inertia: np.ndarray
    #: ``"deck"``: the modes are the legs' clamped to the deck and b2 is the deck's frame (the exact lumped
    #: model); ``"mean"``: the free-free modes of :func:`mean_axes`, b2 the mean axes (the linear model).
    frame: str = "deck"
    #: Mean axes only: the deck's rigid motion in each free-free mode, (2, 3, NMc): its translation (of the b2
    #: origin, m per sqrt(kg) m) and its rotation (rad per sqrt(kg) m), b2; zero in the deck frame.
    deck_modes: np.ndarray | None = None

    @property
    def n_modes(self) -> int:
        return self.phi.shape[2]

    def invariants(self, zeta: np.ndarray | None = None) -> dict:
        """Modal inertia invariants of the whole cart about the b2 origin (b2 components).

        ``mass`` (kg); ``first_moment`` (3,) = integral r dm (kg m, includes the elastic
        displacement at ``zeta``); ``S`` (3, NMc) = integral phi dm; ``Srot`` (3, NMc) =
        integral (r + u) x phi dm; ``modal_mass`` (NMc, NMc) = integral phi^T phi dm (= I);
        ``inertia`` (3, 3) = integral (|r|^2 I - r r^T) dm at the deformed shape, kg m^2.
        """
        zeta = np.zeros(self.n_modes) if zeta is None else np.asarray(zeta, float)
        r = self.points + self.phi @ zeta
        m = self.masses
        S = np.einsum("k,kim->im", m, self.phi)
        rx = np.cross(r[:, :, None], self.phi, axisa=1, axisb=1, axisc=1)
        rr = np.einsum("k,ki,kj->ij", m, r, r)
        c0, m0 = self.deck_centre, self.deck_mass
        inertia = (np.trace(rr) * np.eye(3) - rr + self.deck_inertia
                   + m0 * (c0 @ c0 * np.eye(3) - np.outer(c0, c0)))
        return dict(mass=m0 + m.sum(), first_moment=m0 * c0 + m @ r, S=S,
                    Srot=np.einsum("k,kim->im", m, rx),
                    modal_mass=np.einsum("kim,k,kin->mn", self.phi, m, self.phi), inertia=inertia)


def build_flexible_cart(cart) -> FlexibleCart:
    """The :class:`FlexibleCart` of the scene's ``cart`` section (:class:`tricontact.sim.scenes.scene.CartParams`):
    the legs' clamped modes in the deck's frame, or with ``cart.frame = "mean"`` their free-free modes in the
    mean axes (:func:`mean_axes`)."""
    clamped = _clamped_cart(cart)
    return mean_axes(clamped) if cart.frame == "mean" else clamped


def mean_axes(cart: FlexibleCart) -> FlexibleCart:
    """The free-free modes of the cart in its mean axes, from its clamped modes (the linear floating-frame model).

    Linearised about the undeformed cart, a small rigid motion (translation ``a``, rotation ``alpha`` of the deck,
    b2) and the clamped modes ``zeta`` have the mass matrix ``[[m I, 0, S], [0, I_c, Srot], [S^T, Srot^T, I]]``
    (:meth:`FlexibleCart.invariants` at zeta = 0; the undeformed mass centre is the b2 origin) and the stiffness
    ``diag(0, 0, Omega^2)``.  Its elastic modes are orthogonal to the six rigid ones in the mass, which is the
    mean-axis condition (the deformation carries no linear and no angular momentum about the mass centre):
    ``m a + S z = 0``, ``I_c alpha + Srot z = 0``.  Eliminating ``a``, ``alpha`` leaves
    ``(I - S^T S / m - Srot^T I_c^-1 Srot) z'' + Omega^2 z = 0``, whose eigenvectors, normalised in that reduced
    mass, give the free-free modes ``a_j + alpha_j x r_k + Phi_k z_j`` at the lumped points, of unit modal mass
    over the whole cart (deck included).  In those coordinates the kinetic energy is
    ``1/2 m |v_c|^2 + 1/2 w.I_c w + 1/2 |zeta'|^2`` to first order in the deformation: the mean axes' model of
    flexible vehicles (M. R. Waszak and D. K. Schmidt, J. Aircraft 25, 563-571, 1988) with the inertia held at
    its undeformed value, the second-order terms (the inertia's change ``I(zeta)`` and the relative angular
    momentum ``sum m u x u'``) dropped.  Frequencies ascending; labels ``F1`` .. (free-free mode j).
    """
    inv = cart.invariants()
    m, Ic = inv["mass"], inv["inertia"]
    S, Srot = inv["S"], inv["Srot"]
    Ic_inv_Srot = np.linalg.solve(Ic, Srot)
    reduced = np.eye(cart.n_modes) - S.T @ S / m - Srot.T @ Ic_inv_Srot
    lam, Z = eigh(np.diag(cart.frequencies**2), reduced)
    Z = Z * np.sign(Z[np.argmax(np.abs(Z), axis=0), np.arange(Z.shape[1])])   # largest clamped part positive
    a, alpha = -S @ Z / m, -Ic_inv_Srot @ Z                                     # (3, NMc) each
    phi = (a[None] + np.cross(alpha.T[None], cart.points[:, None, :]).transpose(0, 2, 1)
           + np.einsum("kin,nj->kij", cart.phi, Z))
    slopes = alpha[None] + np.einsum("kin,nj->kij", cart.foot_slopes, Z)
    deck = np.stack([a, alpha])
    for arr in (phi, slopes, deck):
        arr.setflags(write=False)
    freq = np.sqrt(np.maximum(lam, 0.0))
    freq.setflags(write=False)
    return FlexibleCart(points=cart.points, masses=cart.masses, foot_rows=cart.foot_rows, phi=phi,
                        foot_slopes=slopes, frequencies=freq, labels=tuple(f"F{j + 1}" for j in range(len(lam))),
                        deck_mass=cart.deck_mass, deck_centre=cart.deck_centre, deck_inertia=cart.deck_inertia,
                        frame="mean", deck_modes=deck)


def _clamped_cart(cart) -> FlexibleCart:
    """The legs' clamped modes (the module docstring's deck-frame model)."""
    legs = np.array([cart.leg_a, cart.leg_b, cart.leg_c], dtype=float)
    n_el, L, EI = cart.leg_elements, cart.leg_length, cart.leg_bending_stiffness
    node_m = lumped_masses(n_el, cart.leg_mass)
    Kfull, wi, ti, K = cantilever_stiffness(n_el, L, EI)
    lam, vec = _leg_modes(K, node_m)                     # bending, the same in both planes
    tip_slope = -np.linalg.solve(Kfull[np.ix_(ti, ti)], Kfull[np.ix_(ti, wi)] @ vec)[-1]   # dw/ds at the foot
    per_axis = [(lam, vec), (lam, vec)]
    if np.isfinite(cart.leg_axial_stiffness):            # axial modes (else rigid along the leg)
        per_axis.append(_leg_modes(bar_stiffness(n_el, L, cart.leg_axial_stiffness), node_m))
    depth = L * np.arange(1, n_el + 1) / n_el            # node distance below the hip, m
    points = np.concatenate([foot + np.outer(L - depth, (0.0, 0.0, 1.0)) for foot in legs])
    masses = np.tile(node_m, 3)
    order = sorted(((per_axis[axis][0][j], leg, axis, j) for leg in range(3) for axis in range(len(per_axis))
                    for j in range(n_el)))
    # cart.modes <= len(order): checked when the scene is loaded (tricontact.sim.scenes.validate._validate_flexible_cart)
    kept = order[:cart.modes]
    phi = np.zeros((3 * n_el, 3, len(kept)))
    slopes = np.zeros((3, 3, len(kept)))
    for col, (_, leg, axis, j) in enumerate(kept):
        rows = slice(leg * n_el, (leg + 1) * n_el)
        phi[rows, axis, col] = per_axis[axis][1][:, j]
        if axis == 2:
            continue                                     # axial: the foot's section does not turn
        # The leg runs along -b23 from the hip: deflection along b21 with slope s turns the foot's
        # section by -s about b22; along b22, by +s about b21.
        slopes[leg, 1 - axis, col] = (-1.0 if axis == 0 else 1.0) * tip_slope[j]
    labels = tuple(f"{'ABC'[leg]}{j + 1}{'xyz'[axis]}" for _, leg, axis, j in kept)
    # The deck: the rest of the mass, placed so the mass centre is the b2 origin and the
    # inertia about it the scene's.
    m0 = cart.mass - masses.sum()
    leg_moment = masses @ points
    c0 = -leg_moment / m0
    rr = np.einsum("k,ki,kj->ij", masses, points, points)
    I_legs = np.trace(rr) * np.eye(3) - rr
    I0 = np.diag(np.array(cart.inertia, float)) - I_legs - m0 * (c0 @ c0 * np.eye(3) - np.outer(c0, c0))
    ev = np.linalg.eigvalsh(I0)
    if not (ev.min() > 0 and ev.max() <= ev.sum() - ev.max() + 1e-9 * ev.max()):
        raise SceneError("cart.leg_mass", cart.leg_mass,
                         f"leaves the deck an impossible inertia (principal values {np.round(ev, 6).tolist()} "
                         f"kg m^2): lighter legs or larger cart.inertia")
    foot_rows = np.array([(leg + 1) * n_el - 1 for leg in range(3)])
    arrays = (points, masses, phi, slopes, np.sqrt([k[0] for k in kept]), c0, I0)
    for a in arrays:
        a.setflags(write=False)
    return FlexibleCart(points=points, masses=masses, foot_rows=foot_rows, phi=phi, foot_slopes=slopes,
                        frequencies=arrays[4], labels=labels, deck_mass=float(m0), deck_centre=c0,
                        deck_inertia=I0)



class WithCartModes:
    """The plate's basis with the cart's modes appended as columns that do not move the plate.

    The system's modal coordinates are ``[eta_plate (NM), zeta_cart (NMc)]`` (DESIGN:
    nu = [y, theta, eta_plate, eta_cart]); every plate quantity (mode values, slopes,
    rotations at p and at the contacts) is zero in the cart's columns, and ``frequencies``
    lists the plate's then the cart's.  Everything else is the plate basis's.
    """

    def __init__(self, plate, cart: FlexibleCart):
        self.plate = plate
        self.n_plate = len(plate.frequencies)
        self.frequencies = np.concatenate([plate.frequencies, cart.frequencies])
        self.frequencies.setflags(write=False)
        self.labels = tuple(plate.labels) + tuple(f"cart {s}" for s in cart.labels)
        self.length_x, self.length_y = plate.length_x, plate.length_y

    def __getattr__(self, name):            # margins, mesh data ... of the plate basis
        return getattr(self.plate, name)

    def _pad(self, a: np.ndarray) -> np.ndarray:
        out = np.zeros(a.shape[:-1] + (len(self.frequencies),))
        out[..., :self.n_plate] = a
        return out

    def kernel_table(self, n_cart: int = 0):
        """The plate's table for the compiled step (its ``kernel_table``) with the cart's modes after its own."""
        return self.plate.kernel_table(n_cart + len(self.frequencies) - self.n_plate)

    def evaluate(self, x, y) -> ModalSample:
        s = self.plate.evaluate(x, y)
        return ModalSample(*(self._pad(getattr(s, f.name)) for f in fields(ModalSample)))

    def rotation(self, sample: ModalSample) -> np.ndarray:
        plate_cols = ModalSample(*(getattr(sample, f.name)[..., :self.n_plate] for f in fields(ModalSample)))
        return self._pad(self.plate.rotation(plate_cols))
