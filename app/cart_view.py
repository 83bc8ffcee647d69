"""The drawn cart: its rigid pose under the view-only exaggeration and a flexible cart's deformed legs.

Pure numpy; no viser.  Positions in the body frame b1, metres; cart-frame
coordinates in b2 with the origin at the undeformed mass centre (the cart mesh's frame).

A flexible cart (``cart.modes > 0``, :mod:`tricontact.sim.bodies.flexible_cart`) is a rigid deck on three
legs whose lumped points move elastically by ``cart_phi @ eta`` in b2
(:func:`tricontact.sim.contact.kinematics.cart_offsets`).  It is drawn as the deck mesh at a rigid pose
plus each leg as a polyline from its hip (clamped to the deck, ``cart.leg_length``
above the undeformed foot) through its lumped points to the foot.  The exaggeration
k multiplies every elastic displacement, the plate's and the legs' alike: the legs'
shape in b2 is ``d + k cart_phi @ eta``, and the rigid pose is the least-squares map
of those exaggerated feet onto the drawn contact points
(:func:`tricontact.app.plate_view.exaggerated_cart_pose`), so the drawn legs end on the drawn
plate.  At k = 1 the pose is the simulated one and every drawn leg point is its
exact position (:func:`tricontact.sim.contact.kinematics.cart_points_exact`).  In its mean axes (``cart.frame =
"mean"``) b2 is the mean axes, the modes are free-free and the deck with its hips moves in them too
(``FlexibleCart.deck_modes``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tricontact.sim import MODAL, Model

from .plate_view import exaggerated_cart_pose

#: Rows of ``Model.d_points`` before a flexible cart's lumped leg points: A2, B2, C2, the mass
#: centre, the deck centre (:func:`tricontact.sim.model.build_model`).
FIRST_LEG_ROW = 5


@dataclass(frozen=True, eq=False)
class CartFigure:
    """What is drawn of the cart in one frame.

    rotation : (3, 3) and position : (3,) -- the pose of the cart mesh's frame b2 in b1.
    legs : (3 n, 2, 3) line segments of the deformed legs in b1, m (n elements per leg:
        hip to first node, ..., to the foot), or None for a rigid cart.
    """

    rotation: np.ndarray
    position: np.ndarray
    legs: np.ndarray | None


def cart_shape(model: Model, eta: np.ndarray, exaggeration: float = 1.0) -> np.ndarray:
    """Cart points in b2 from the undeformed mass centre, (P, 3) m, elastic offsets times the exaggeration.

    Rows as ``Model.d_points`` (A2, B2, C2, mass centre, then a flexible cart's deck centre
    and lumped leg points); the rigid cart's four points do not move.
    """
    shape = model.d_points + model.r_q
    if model.cart_phi is not None:
        shape = shape + exaggeration * (model.cart_phi @ eta)
    return shape


def cart_figure(model: Model, q: np.ndarray, points: np.ndarray, rotation: np.ndarray,
                drawn_feet: np.ndarray, exaggeration: float) -> CartFigure:
    """The drawn cart of a state (see the module docstring).

    q : (6 + NM,) generalised coordinates; points : (>= 4, 3) the simulated A, B, C and
    mass centre (b2 origin) in b1 (:func:`tricontact.sim.contact.kinematics.cart_points_exact`), m;
    rotation : (3, 3) b2 in b1; drawn_feet : (3, 3) the drawn contact points, m.
    """
    shape = cart_shape(model, q[MODAL], exaggeration)
    R, pos = exaggerated_cart_pose(shape[:3], points[:3], rotation, points[3], exaggeration, drawn_feet)
    legs = None
    cart = model.cart
    if cart is not None:
        n = len(cart.masses) // 3                                  # lumped points per leg
        hips = model.d_points[:3] + model.r_q + np.array([0.0, 0.0, model.scene.cart.leg_length])
        if cart.deck_modes is not None:                            # mean axes: the deck (and its hips) moves too
            zeta = q[MODAL][model.n_plate_modes:]
            a, alpha = cart.deck_modes @ zeta
            hips = hips + exaggeration * (a + np.cross(alpha, hips))
        nodes = shape[FIRST_LEG_ROW:FIRST_LEG_ROW + 3 * n].reshape(3, n, 3)
        lines = np.concatenate([hips[:, None, :], nodes], axis=1) @ R.T + pos   # (3, n + 1, 3) in b1
        legs = np.stack([lines[:, :-1], lines[:, 1:]], axis=2).reshape(-1, 2, 3)
    return CartFigure(R, pos, legs)


__all__ = ["CartFigure", "cart_figure", "cart_shape"]
