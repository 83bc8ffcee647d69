"""Build the cart mesh from a scene's leg coordinates, and write the packaged asset.

The cart (paper Sec. V) is drawn in its own frame b2, mass centre at the origin:
a flat triangular deck through the mass centre, three legs going down to the
feet A2, B2, C2 (the contact points), a small pad at each foot.  Units: m.

Run ``python -m tricontact.assets.make_cart [--scene paper]`` to regenerate ``assets/cart.glb``
and ``assets/cart.json`` (the legs it was built from).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import trimesh

#: Deck thickness, m.
DECK_THICKNESS = 0.3
#: How far the deck reaches past the legs, m.
DECK_MARGIN = 0.6
#: Leg radius, m.
LEG_RADIUS = 0.12
#: Foot pad radius and height, m (the pad's underside is the contact point).
PAD_RADIUS = 0.3
PAD_HEIGHT = 0.08
#: Colours (RGBA): deck, legs, pads.
DECK_COLOUR = (230, 140, 40, 255)
LEG_COLOUR = (70, 70, 80, 255)
PAD_COLOUR = (200, 40, 40, 255)


def build_cart(leg_a, leg_b, leg_c) -> trimesh.Trimesh:
    """The cart mesh in its frame b2 from the three feet (3,) each, m; coloured per part."""
    feet = np.array([leg_a, leg_b, leg_c], dtype=float)
    parts = []
    # Deck: the feet's triangle pushed outwards by DECK_MARGIN, extruded around z = 0.
    centroid = feet[:, :2].mean(axis=0)
    outline = []
    for p in feet[:, :2]:
        d = p - centroid
        outline.append(p + DECK_MARGIN * d / max(np.linalg.norm(d), 1e-9))
    outline = np.array(outline)
    slab = np.concatenate([np.column_stack([outline, np.full(3, z)]) for z in (-DECK_THICKNESS / 2, DECK_THICKNESS / 2)])
    deck = trimesh.convex.convex_hull(slab)       # a triangular prism
    parts.append(coloured(deck, DECK_COLOUR))
    for foot in feet:
        top = np.array([foot[0], foot[1], -DECK_THICKNESS / 2])
        bottom = foot + np.array([0.0, 0.0, PAD_HEIGHT])
        leg = trimesh.creation.cylinder(radius=LEG_RADIUS, segment=np.array([bottom, top]), sections=16)
        parts.append(coloured(leg, LEG_COLOUR))
        pad = trimesh.creation.cylinder(radius=PAD_RADIUS, segment=np.array([foot, bottom]), sections=24)
        parts.append(coloured(pad, PAD_COLOUR))
    return trimesh.util.concatenate(parts)


def coloured(mesh: trimesh.Trimesh, rgba) -> trimesh.Trimesh:
    """``mesh`` with every face in the colour ``rgba`` (4 ints, 0-255)."""
    mesh.visual.face_colors = np.tile(np.array(rgba, dtype=np.uint8), (len(mesh.faces), 1))
    return mesh


def write_asset(stem: str, build, default_scene: str, description: str, argv: list[str] | None = None) -> int:
    """The command line of an asset script: ``build(leg_a, leg_b, leg_c)`` (b2, m) from a scene's legs,
    written as ``STEM.glb`` and ``STEM.json`` (the legs it was built from) into ``--out``."""
    from tricontact.sim import load_scene

    p = argparse.ArgumentParser(description=description)
    p.add_argument("--scene", default=default_scene,
                   help=f"scene whose cart.leg_a/leg_b/leg_c to use (default: {default_scene})")
    p.add_argument("--out", default=str(Path(__file__).parent), help="directory to write into")
    args = p.parse_args(argv)
    cart = load_scene(args.scene).cart
    mesh = build(cart.leg_a, cart.leg_b, cart.leg_c)
    out = Path(args.out)
    (out / f"{stem}.glb").write_bytes(mesh.export(file_type="glb"))
    legs = {"scene": args.scene, "leg_a": list(cart.leg_a), "leg_b": list(cart.leg_b), "leg_c": list(cart.leg_c)}
    (out / f"{stem}.json").write_text(json.dumps(legs, indent=1) + "\n")
    print(f"wrote {out / f'{stem}.glb'} ({len(mesh.vertices)} vertices, {len(mesh.faces)} faces)")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Write ``cart.glb`` and ``cart.json`` beside this file from a scene's legs."""
    return write_asset("cart", build_cart, "paper", __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
