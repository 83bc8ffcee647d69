"""Applied loads of the ``[load]`` section: a constant force on the cart, uniform gravity on cart and plate.

* ``load.force`` F (3,) N, components in b1, acts on the cart at its mass centre: its generalised
  force is ``J_cm^T F`` with J_cm (3, n) the mass centre's velocity Jacobian
  (:func:`tricontact.sim.contact.kinematics.cart_kinematics`, point 3).
* ``load.gravity`` g (3,) m/s^2, b1, acts on the cart, ``m J_cm^T g`` (a flexible cart: ``m_k J_k^T g``
  summed over its deck and lumped leg masses, :mod:`tricontact.sim.bodies.flexible_cart`), and on the plate's
  own mass: with mass-normalised modes u_k (paper Eq. 26-28) the generalised force of the
  self-weight on mode k is

      Q_k = g . integral(mu h u_k dA)   (N/sqrt(kg))                                     (1)

  in closed form for the analytic simply supported plate (:func:`simply_supported_self_weight`:
  only g_z works on its transverse modes, and only modes with i and k odd have a net weight),
  by Gauss-Legendre quadrature over the elements for a nodal basis (FE plate, mode file;
  :func:`quadrature_self_weight`, exact for the BFS element's bicubic shapes).  The truss has no
  plate mass per area (its mass sits on the beam axis): gravity on it is refused at scene load.

Both loads are constant in b1, which is the inertial frame on the fixed base they are allowed on,
so their power is ``P_load = Q_load . nu_dot`` (W), and the energy balance books their work as
external work (:mod:`tricontact.sim.observables.energy_balance`), as it does the drive's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import SceneError
from .basis import SimplySupportedPlate
from .fe_plate import NodalPlateModes
from ..scenes.methods import has_load

#: Gauss-Legendre nodes per element side in the self-weight quadrature of a nodal basis: the BFS
#: element's shapes are bicubic, which 2 nodes integrate exactly; 4 are exact to degree 7.
SELF_WEIGHT_NODES = 4


@dataclass(frozen=True)
class AppliedLoad:
    """The ``[load]`` of a model.

    force : (3,) N in b1, on the cart at its mass centre
    gravity : (3,) m/s^2 in b1
    modal : (NM,) generalised self-weight of the plate, Eq. (1), N/sqrt(kg); zero in a flexible
        cart's modal columns (their weight is in the cart's lumped masses)
    """

    force: np.ndarray
    gravity: np.ndarray
    modal: np.ndarray


def build_load(scene, plate_basis, n_modes: int) -> AppliedLoad | None:
    """The scene's load on a model whose plate basis is ``plate_basis`` and whose modes number
    ``n_modes`` (plate and cart); None without a load."""
    if not has_load(scene):
        return None
    g = np.array(scene.load.gravity, dtype=float)
    modal = np.zeros(n_modes)
    if np.any(g):
        w = plate_self_weight(plate_basis, g)
        modal[:len(w)] = w
    arrays = (np.array(scene.load.force, dtype=float), g, modal)
    for a in arrays:
        a.setflags(write=False)
    return AppliedLoad(*arrays)


def plate_self_weight(basis, gravity: np.ndarray) -> np.ndarray:
    """Eq. (1) for the plate ``basis`` under ``gravity`` (3,) m/s^2: (NM,) N/sqrt(kg)."""
    if isinstance(basis, SimplySupportedPlate):
        return simply_supported_self_weight(basis, gravity)
    if isinstance(basis, NodalPlateModes):
        return quadrature_self_weight(basis, basis.density * basis.thickness, gravity, basis.xs, basis.ys)
    raise SceneError("load.gravity", list(gravity), f"the plate's self-weight needs its mass per area: "
                     f"{type(basis).__name__} has none (the analytic and FE plates do)")


def simply_supported_self_weight(basis: SimplySupportedPlate, gravity: np.ndarray) -> np.ndarray:
    """Eq. (1) in closed form for ``psi_ik = c sin(i pi x/a) sin(k pi y/b)``, (NM,) N/sqrt(kg):

        Q_ik = g_z mu h c [a (1 - (-1)^i) / (i pi)] [b (1 - (-1)^k) / (k pi)],   mu h = 4 / (a b c^2)

    (c the modal amplitude 2/sqrt(a b mu h); the in-plane components of g do no work on
    transverse modes)."""
    a, b, c = basis.length_x, basis.length_y, basis.amplitude
    ik = np.array(basis.modes, dtype=float)
    i, k = ik[:, 0], ik[:, 1]
    mu_h = 4.0 / (a * b * c * c)
    ix = a * (1.0 - np.cos(i * np.pi)) / (i * np.pi)
    ky = b * (1.0 - np.cos(k * np.pi)) / (k * np.pi)
    return float(gravity[2]) * mu_h * c * ix * ky


def quadrature_self_weight(basis, mass_per_area: float, gravity: np.ndarray, xs: np.ndarray, ys: np.ndarray,
                           nodes: int = SELF_WEIGHT_NODES) -> np.ndarray:
    """Eq. (1) by the ``nodes`` x ``nodes`` Gauss-Legendre rule on each cell of the grid
    ``xs`` x ``ys`` (breakpoints, m), for any basis with ``evaluate``; (NM,) N/sqrt(kg).

    ``mass_per_area`` mu h in kg/m^2.  Exact when u is a polynomial of degree <= 2 nodes - 1 in
    x and in y on every cell (the FE plate's elements); one x column of nodes at a time.
    """
    g_, w_ = np.polynomial.legendre.leggauss(nodes)
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    hx, hy = np.diff(xs), np.diff(ys)
    px = (xs[:-1, None] + 0.5 * hx[:, None] * (g_ + 1.0)).ravel()
    wx = (0.5 * hx[:, None] * w_).ravel()
    py = (ys[:-1, None] + 0.5 * hy[:, None] * (g_ + 1.0)).ravel()
    wy = (0.5 * hy[:, None] * w_).ravel()
    total = 0.0
    for x, wxi in zip(px, wx):
        u = basis.evaluate(np.full_like(py, x), py).u            # (P, 3, NM)
        total = total + wxi * np.einsum("p,pjn,j->n", wy, u, gravity)
    return mass_per_area * total


def generalised_load(model, kin) -> np.ndarray:
    """Generalised force (n,) of the model's load at the cart kinematics ``kin``
    (:class:`~tricontact.sim.contact.kinematics.CartKinematics`): cart force and weight, plate self-weight."""
    ld = model.load
    if model.cart is None:
        Q = kin.J[3].T @ (ld.force + model.mass * ld.gravity)
    else:
        Q = kin.J[3].T @ ld.force + np.einsum("k,kin,i->n", model.point_masses[4:], kin.J[4:], ld.gravity)
    Q[6:] += ld.modal
    return Q
