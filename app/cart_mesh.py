"""The cart mesh for a scene: the packaged asset of its body's carried cart when its legs match, else generated.

The mesh is in the cart frame b2 (mass centre at the origin), metres; its feet are
the scene's ``cart.leg_a``, ``leg_b``, ``leg_c`` (the contact points A2, B2, C2).
Which cart is drawn follows the flexible body (:data:`CART_OF_BODY`): the Mobile Transporter
(:mod:`tricontact.assets.make_transporter`) over the truss, the paper's three-legged cart
(:mod:`tricontact.assets.make_cart`) over a plate.
A flexible cart (``cart.modes > 0``) gets the deck only: its legs bend, and the
render loop draws them as polylines (:mod:`tricontact.app.cart_view`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable

import numpy as np
import trimesh

from tricontact.assets import CART_LEGS, CART_MESH, TRANSPORTER_LEGS, TRANSPORTER_MESH, asset
from tricontact.assets.make_cart import DECK_COLOUR, build_cart
from tricontact.assets.make_transporter import BODY_COLOURS, build_transporter
from tricontact.sim import CartParams, body_of

#: Largest leg-coordinate difference, m, at which the packaged mesh still fits a scene's cart.
LEG_MATCH_TOLERANCE = 1e-9


@dataclass(frozen=True)
class CartAsset:
    """One kind of drawn cart: its packaged mesh and provenance files (``assets/``), the builder that
    makes it from three feet (``build(leg_a, leg_b, leg_c) -> Trimesh``, b2, m) and the face colours
    (RGBA) of its rigid body above the legs (what a flexible cart keeps, :func:`deck_mesh`)."""

    mesh_file: str
    legs_file: str
    build: Callable[..., trimesh.Trimesh]
    deck_colours: tuple[tuple[int, int, int, int], ...]


#: The paper's three-legged cart (Sec. V) and the Space Station's Mobile Transporter (Sec. VII).
PAPER_CART = CartAsset(CART_MESH, CART_LEGS, build_cart, (DECK_COLOUR,))
TRANSPORTER = CartAsset(TRANSPORTER_MESH, TRANSPORTER_LEGS, build_transporter, BODY_COLOURS)
#: The cart drawn over each flexible body (``plate.basis``, :data:`tricontact.sim.BODIES`); any other: the paper's.
CART_OF_BODY = {"truss": TRANSPORTER}


def cart_asset(scene) -> CartAsset:
    """The kind of cart drawn in ``scene`` (:data:`CART_OF_BODY` of its flexible body)."""
    return CART_OF_BODY.get(body_of(scene).name, PAPER_CART)


def load_cart_mesh(cart: CartParams, kind: CartAsset = PAPER_CART) -> trimesh.Trimesh:
    """The mesh of ``kind`` for ``cart``: loaded with trimesh from ``assets/`` if built from the
    same legs, otherwise built from ``cart``'s legs with ``kind.build``; for a flexible cart
    (``cart.modes > 0``) the deck alone (:func:`deck_mesh`)."""
    legs = np.array([cart.leg_a, cart.leg_b, cart.leg_c], dtype=float)
    if cart.modes > 0:
        return deck_mesh(kind.build(*legs), kind.deck_colours)
    try:
        recorded = json.loads(asset(kind.legs_file).read_text())
        packaged = np.array([recorded["leg_a"], recorded["leg_b"], recorded["leg_c"]], dtype=float)
        if np.max(np.abs(packaged - legs)) <= LEG_MATCH_TOLERANCE:
            with asset(kind.mesh_file).open("rb") as f:
                return trimesh.load(f, file_type="glb", force="mesh")
    except (OSError, KeyError, ValueError):
        pass
    return kind.build(*legs)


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


def deck_mesh(mesh: trimesh.Trimesh, colours=(DECK_COLOUR,)) -> trimesh.Trimesh:
    """The rigid body of a cart mesh above its legs: its faces of the ``colours`` (RGBA; default the
    paper cart's deck, :func:`tricontact.assets.make_cart.build_cart`)."""
    face = np.asarray(mesh.visual.face_colors)
    keep = np.zeros(len(face), dtype=bool)
    for c in colours:
        keep |= (face == np.array(c, dtype=np.uint8)).all(axis=1)
    return mesh.submesh([np.flatnonzero(keep)], append=True)
