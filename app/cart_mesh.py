"""The cart mesh for a scene: the packaged asset when its legs match, else generated.

The mesh is in the cart frame b2 (mass centre at the origin), metres; its feet are
the scene's ``cart.leg_a``, ``leg_b``, ``leg_c`` (the contact points A2, B2, C2).
A flexible cart (``cart.modes > 0``) gets the deck only: its legs bend, and the
render loop draws them as polylines (:mod:`tricontact.app.cart_view`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import trimesh

from tricontact.assets import CART_LEGS, CART_MESH, asset
from tricontact.assets.make_cart import DECK_COLOUR, build_cart
from tricontact.sim import CartParams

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


@dataclass(frozen=True, eq=False)
class MeshPart:
    """One colour of a mesh: vertices (V, 3) in the mesh's frame (m), faces (F, 3), colour (r, g, b)."""

    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[int, int, int]


def mesh_parts(mesh: trimesh.Trimesh) -> list[MeshPart]:
    """``mesh`` split by face colour, one part per colour (viser's simple meshes take one colour each).

    The scene writer streams each part's vertices, posed in b1, as one property update per frame,
    so that the cart reaches the browser in the same update as the plate (a pose message would be
    applied a frame apart from the vertices: the cart would be drawn off the plate while a run plays).
    """
    colours = np.asarray(mesh.visual.face_colors)[:, :3]
    parts = []
    for colour in np.unique(colours, axis=0):
        faces = np.flatnonzero((colours == colour).all(axis=1))
        sub = mesh.submesh([faces], append=True)
        parts.append(MeshPart(np.asarray(sub.vertices, dtype=float), np.asarray(sub.faces, dtype=np.uint32),
                              tuple(int(c) for c in colour)))
    return parts


def deck_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The deck of a cart mesh from :func:`tricontact.assets.make_cart.build_cart`: its faces of the deck colour."""
    deck = np.flatnonzero((mesh.visual.face_colors == np.array(DECK_COLOUR, dtype=np.uint8)).all(axis=1))
    return mesh.submesh([deck], append=True)
