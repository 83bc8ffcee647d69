"""The cart mesh for a scene: the packaged asset when its legs match, else generated.

The mesh is in the cart frame b2 (mass centre at the origin), metres; its feet are
the scene's ``cart.leg_a``, ``leg_b``, ``leg_c`` (the contact points A2, B2, C2).
"""
from __future__ import annotations

import json

import numpy as np
import trimesh

from assets import CART_LEGS, CART_MESH, asset
from assets.make_cart import build_cart
from sim.scene import CartParams

#: Largest leg-coordinate difference, m, at which the packaged mesh still fits a scene's cart.
LEG_MATCH_TOLERANCE = 1e-9


def load_cart_mesh(cart: CartParams) -> trimesh.Trimesh:
    """The cart mesh of ``cart``: loaded with trimesh from ``assets/`` if built from the
    same legs, otherwise built from ``cart``'s legs with :func:`assets.make_cart.build_cart`."""
    legs = np.array([cart.leg_a, cart.leg_b, cart.leg_c], dtype=float)
    try:
        recorded = json.loads(asset(CART_LEGS).read_text())
        packaged = np.array([recorded["leg_a"], recorded["leg_b"], recorded["leg_c"]], dtype=float)
        if np.max(np.abs(packaged - legs)) <= LEG_MATCH_TOLERANCE:
            with asset(CART_MESH).open("rb") as f:
                return trimesh.load(f, file_type="glb", force="mesh")
    except (OSError, KeyError, ValueError):
        pass
    return build_cart(*legs)
