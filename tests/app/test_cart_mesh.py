"""The drawn carts: the Mobile Transporter over the truss, the paper's cart over a plate, both packaged
assets regenerated deterministically from their scenes' legs (:mod:`tricontact.assets`).

Each tolerance is a named constant with its reason.
"""
import json

import numpy as np

from tricontact.app.cart_mesh import PAPER_CART, TRANSPORTER, cart_asset, deck_mesh, load_cart_mesh, mesh_parts
from tricontact.assets import TRANSPORTER_LEGS, TRANSPORTER_MESH, asset
from tricontact.assets.make_cart import PAD_COLOUR
from tricontact.assets.make_transporter import BODY_COLOURS, LDU_COLOUR, SHOE_COLOUR, build_transporter
from tricontact.sim import load_scene

#: The packaged GLB stores float32 vertices: metre-sized coordinates to ~1e-7 m.
FLOAT32_TOL = 1e-6
#: Largest packaged mesh, bytes (the task's "a few hundred kB at most"; it is ~20 kB).
ASSET_MAX_BYTES = 300_000


def _legs(cart):
    return np.array([cart.leg_a, cart.leg_b, cart.leg_c], dtype=float)


def test_the_truss_scene_gets_the_transporter_and_the_paper_its_cart():
    truss, paper = load_scene("mt-truss"), load_scene("paper")
    assert cart_asset(truss) is TRANSPORTER and cart_asset(paper) is PAPER_CART
    colours = {p.colour for p in mesh_parts(load_cart_mesh(truss.cart, cart_asset(truss)))}
    assert tuple(LDU_COLOUR[:3]) in colours and len(colours) == 7          # frame, deck, trucks, wheels, shoes, LDU, mast
    assert tuple(LDU_COLOUR[:3]) not in {p.colour for p in mesh_parts(load_cart_mesh(paper.cart, cart_asset(paper)))}


def test_the_packaged_transporter_is_the_build_of_the_truss_scenes_legs():
    cart = load_scene("mt-truss").cart
    recorded = json.loads(asset(TRANSPORTER_LEGS).read_text())
    assert recorded["scene"] == "mt-truss"
    np.testing.assert_array_equal(np.array([recorded[k] for k in ("leg_a", "leg_b", "leg_c")]), _legs(cart))
    data = asset(TRANSPORTER_MESH).read_bytes()
    assert len(data) <= ASSET_MAX_BYTES
    built = mesh_parts(build_transporter(*_legs(cart)))
    packaged = mesh_parts(load_cart_mesh(cart, TRANSPORTER))
    assert [p.colour for p in packaged] == [p.colour for p in built]
    for p, b in zip(packaged, built):
        np.testing.assert_array_equal(p.faces, b.faces)
        np.testing.assert_allclose(p.vertices, b.vertices, rtol=0, atol=FLOAT32_TOL)
    # deterministic: the same legs give the same mesh, and the same file
    again = build_transporter(*_legs(cart))
    np.testing.assert_array_equal(again.vertices, build_transporter(*_legs(cart)).vertices)
    assert again.export(file_type="glb") == build_transporter(*_legs(cart)).export(file_type="glb")


def test_the_transporters_shoes_sit_on_its_contact_points_below_the_frame():
    cart = load_scene("mt-truss").cart
    legs = _legs(cart)
    assert SHOE_COLOUR == PAD_COLOUR                                         # the feet look alike in every scene
    mesh = build_transporter(*legs)
    parts = {p.colour: p for p in mesh_parts(mesh)}
    shoes = parts[tuple(SHOE_COLOUR[:3])].vertices
    for foot in legs:
        d = shoes - foot
        under = np.flatnonzero((np.abs(d[:, 2]) < FLOAT32_TOL) & (np.hypot(d[:, 0], d[:, 1]) < 0.5))
        assert len(under) == 4
        np.testing.assert_allclose(shoes[under].mean(axis=0), foot, rtol=0, atol=FLOAT32_TOL)   # the contact point
    assert mesh.vertices[:, 2].min() >= legs[:, 2].min() - FLOAT32_TOL      # nothing below the rails
    lo, hi = mesh.bounds
    assert 2.4 <= hi[0] - lo[0] <= 3.2 and 2.4 <= hi[1] - lo[1] <= 2.8    # about the MT's 2.7 m x 2.4 m footprint


def test_a_flexible_transporter_keeps_its_body_above_the_legs():
    cart = load_scene("mt-truss", {"cart.modes": 2}).cart
    deck = load_cart_mesh(cart, TRANSPORTER)
    assert {p.colour for p in mesh_parts(deck)} == {tuple(c[:3]) for c in BODY_COLOURS}
    assert len(deck_mesh(build_transporter(*_legs(cart)), BODY_COLOURS).faces) == len(deck.faces)
