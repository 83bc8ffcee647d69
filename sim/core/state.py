"""The state vectors: the only module that knows the layouts of the flat arrays.

Three layouts, one per formulation's state (:mod:`tricontact.sim.integrators.formulations`): :class:`Layout`
(approach 1, below), :class:`AugmentedLayout` (approach 2: xi and xi_dot as coordinates,
:mod:`tricontact.sim.dynamics.augmented`) and :class:`InertialLayout` (the cart as a free body,
:mod:`tricontact.sim.dynamics.inertial` and the trigonometric methods).  Vectors of generalised
coordinates, rates or forces of approach 1 (``nu = [y, theta, eta]``) and of the inertial
formulation (``[x, rotation, eta]``) share one order, translation, rotation, modes: slice them
with :data:`TRANSLATION`, :data:`ROTATION`, :data:`RIGID` and :data:`MODAL`.

Approach 1 of the paper's Section IV ("eliminated" formulation): generalised
coordinates ``nu = [y (3), theta (3), eta (NM)]`` of the six-DOF hinge between node
p on the plate and node q on the cart (Eq. 29-30), their rates, and the four contact
coordinates ``xi`` integrated from their first-order equations::

    flat = [ y (3) | theta (3) | eta (NM) | y_dot (3) | theta_dot (3) | eta_dot (NM) | xi (4) ]

Units: y in m (components in the p frame), theta in rad (Euler 1-2-3 of b2
relative to the p frame), eta in sqrt(kg) m, xi in m (material coordinates on the
plate: xi1, xi2 = x of A1, B1 on rail 1; xi3, xi4 = x, y of C1).  In planar mode
(``Layout.n_xi = 6``) the block is xi (6) = x, y of A1, then of B1, then of C1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


#: The parts of a generalised vector [translation (3), rotation (3), modes (NM)]: approach 1's
#: nu = [y, theta, eta], its rates and forces; the inertial formulation's [x, rotation increment, eta].
TRANSLATION = slice(0, 3)
ROTATION = slice(3, 6)
RIGID = slice(0, 6)
MODAL = slice(6, None)


@dataclass(frozen=True)
class Layout:
    """Slices of the flat state for ``n_modes`` modes.

    ``n_xi`` is the number of contact coordinates: 4 on the rails (the paper), 6 in
    planar mode (``rails.mode = "planar"``: x, y of A1, B1, C1; :mod:`tricontact.sim.contact.planar`).
    """

    n_modes: int
    n_xi: int = 4

    @property
    def n_coords(self) -> int:
        """Number of generalised coordinates, 6 + NM."""
        return 6 + self.n_modes

    @property
    def size(self) -> int:
        return 2 * self.n_coords + self.n_xi

    @property
    def q(self) -> slice:
        return slice(0, self.n_coords)

    @property
    def v(self) -> slice:
        return slice(self.n_coords, 2 * self.n_coords)

    @property
    def xi(self) -> slice:
        return slice(2 * self.n_coords, 2 * self.n_coords + self.n_xi)

    def pack(self, q: np.ndarray, v: np.ndarray, xi: np.ndarray) -> np.ndarray:
        """Flat state (size,) from q (n,), v (n,), xi (n_xi,)."""
        return np.concatenate([q, v, xi])

    def unpack(self, flat: np.ndarray) -> "State":
        return State(self, flat)


class State:
    """Named, read-only views on a flat state vector (no copies)."""

    __slots__ = ("layout", "flat")

    def __init__(self, layout: Layout, flat: np.ndarray):
        self.layout = layout
        self.flat = flat

    @property
    def q(self) -> np.ndarray:
        """Generalised coordinates [y, theta, eta], (6 + NM,)."""
        return self.flat[self.layout.q]

    @property
    def v(self) -> np.ndarray:
        """Generalised velocities [y_dot, theta_dot, eta_dot], (6 + NM,)."""
        return self.flat[self.layout.v]

    @property
    def xi(self) -> np.ndarray:
        """Contact coordinates (n_xi,), m."""
        return self.flat[self.layout.xi]

    @property
    def y(self) -> np.ndarray:
        """Hinge translation of q relative to p, in the p frame, (3,) m."""
        return self.flat[0:3]

    @property
    def theta(self) -> np.ndarray:
        """Hinge Euler 1-2-3 angles of b2 relative to the p frame, (3,) rad."""
        return self.flat[3:6]

    @property
    def eta(self) -> np.ndarray:
        """Plate modal amplitudes (NM,), sqrt(kg) m."""
        return self.flat[6:self.layout.n_coords]

    @property
    def eta_dot(self) -> np.ndarray:
        """Plate modal rates (NM,), sqrt(kg) m/s."""
        n = self.layout.n_coords
        return self.flat[n + 6:2 * n]


@dataclass(frozen=True)
class AugmentedLayout:
    """Slices of the augmented flat state for ``n_modes`` modes."""

    n_modes: int

    @property
    def n(self) -> int:
        return 6 + self.n_modes

    @property
    def size(self) -> int:
        return 2 * self.n + 8

    @property
    def q(self) -> slice:
        return slice(0, self.n)

    @property
    def xi(self) -> slice:
        return slice(self.n, self.n + 4)

    @property
    def v(self) -> slice:
        return slice(self.n + 4, 2 * self.n + 4)

    @property
    def xi_dot(self) -> slice:
        return slice(2 * self.n + 4, 2 * self.n + 8)

    def pack(self, q, xi, v, xi_dot) -> np.ndarray:
        return np.concatenate([q, xi, v, xi_dot]).astype(float)

    def to_eliminated(self, model, y: np.ndarray) -> np.ndarray:
        """The approach-1 flat state (:mod:`tricontact.sim.core.state`) with the same q, v, xi (xi_dot dropped)."""
        return model.layout.pack(y[self.q], y[self.v], y[self.xi])


@dataclass(frozen=True)
class InertialLayout:
    """Slices of the inertial flat state for ``n_modes`` plate modes and ``n_xi`` contact coordinates
    (4 on the rails, 6 in planar mode: the x, y of A1, B1, C1)."""

    n_modes: int
    n_xi: int = 4

    @property
    def size(self) -> int:
        return 13 + 2 * self.n_modes + 2 * self.n_xi

    def slices(self):
        nm, nx = self.n_modes, self.n_xi
        edges = np.cumsum([0, 3, 4, nm, 3, 3, nm, nx, nx])
        return {name: slice(int(a), int(b)) for name, a, b in
                zip(("x", "quat", "eta", "v", "omega", "eta_dot", "xi", "xi_dot"), edges[:-1], edges[1:])}

    def pack(self, x, quat, eta, v, omega, eta_dot, xi, xi_dot) -> np.ndarray:
        return np.concatenate([x, quat, eta, v, omega, eta_dot, xi, xi_dot]).astype(float)

    def unpack(self, y: np.ndarray) -> "InertialState":
        """Named views of one state ``y`` (size,) or of K states' (K, size) (their leading axis kept)."""
        return InertialState(**{k: y[..., s] for k, s in self.slices().items()})


@dataclass(frozen=True)
class InertialState:
    """Named views of an inertial flat state (see the module docstring for units)."""

    x: np.ndarray
    quat: np.ndarray
    eta: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    eta_dot: np.ndarray
    xi: np.ndarray
    xi_dot: np.ndarray
