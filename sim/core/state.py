"""The state vector: the only module that knows the layout of the flat array.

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
