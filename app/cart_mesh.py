"""The cart mesh for a scene: the packaged asset when its legs match, else generated.

The mesh is in the cart frame b2 (mass centre at the origin), metres; its feet are
the scene's ``cart.leg_a``, ``leg_b``, ``leg_c`` (the contact points A2, B2, C2).
A flexible cart (``cart.modes > 0``) gets the deck only: its legs bend, and the
render loop draws them as polylines (:mod:`tricontact.app.cart_view`).
"""
from __future__ import annotations

import json

import numpy as np
import trimesh

from tricontact.assets import CART_LEGS, CART_MESH, asset
from tricontact.assets.make_cart import DECK_COLOUR, build_cart
from tricontact.sim.scenes.scene import CartParams

#: Largest leg-coordinate difference, m, at which the packaged mesh still fits a scene's cart.
LEG_MATCH_TOLERANCE = 1e-9


def load_cart_mesh(cart: CartParams) -> trimesh.Trimesh:
    """The cart mesh of ``cart``: loaded with trimesh from ``assets/`` if built from the
    same legs, otherwise built from ``cart``'s legs with :func:`tricontact.assets.make_cart.build_cart`;
    for a flexible cart (``cart.modes > 0``) the deck alone (:func:`deck_mesh`)."""
    legs = np.array([cart.leg_a, cart.leg_b, cart.leg_c], dtype=float)
    if cart.modes > 0:
        return deck_mesh(build_cart(*legs))
    try:
        recorded = json.loads(asset(CART_LEGS).read_text())
        packaged = np.array([recorded["leg_a"], recorded["leg_b"], recorded["leg_c"]], dtype=float)
        if np.max(np.abs(packaged - legs)) <= LEG_MATCH_TOLERANCE:
            with asset(CART_MESH).open("rb") as f:
                return trimesh.load(f, file_type="glb", force="mesh")
    except (OSError, KeyError, ValueError):
        pass
    return build_cart(*legs)


def deck_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The deck of a cart mesh from :func:`tricontact.assets.make_cart.build_cart`: its faces of the deck colour."""
    deck = np.flatnonzero((mesh.visual.face_colors == np.array(DECK_COLOUR, dtype=np.uint8)).all(axis=1))
    return mesh.submesh([deck], append=True)
