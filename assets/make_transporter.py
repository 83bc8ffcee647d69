"""Build the Mobile Transporter mesh from a scene's leg coordinates, and write the packaged asset.

The Space Station's Mobile Transporter (the paper's Sec. VII; scene ``mt-truss``) drawn from trimesh
primitives in its own frame b2, mass centre at the origin, z up (away from the truss face),
metres: a flat ladder frame of box beams (two side rails along x over the feet, cross beams at the
feet's stations) carrying an orange deck plate; under the frame, at each of the three contact legs
A2, B2, C2, a roller truck -- a strut down to a bogie, two wheels in a row along the rail (x),
their axles across it (y), and between them a thin contact shoe whose underside centre is the
contact point itself --; beside truck A, the linear drive unit (LDU: A is the drive's leg,
:mod:`tricontact.sim.bodies.drive`), a housing and its motor; on the deck, a short mast with a grapple
fixture on top, where the Mobile Base System and the arm would ride.  The sizes follow the
public description of the MT (about 2.7 m long, 2.4 m wide, 0.9 m high, :file:`sim/scenes/mt-truss.toml`)
scaled to the legs; details are a likeness, not the flight hardware.

Each part has one colour (:func:`tricontact.app.cart_mesh.mesh_parts` splits the mesh by colour); the
shoes have the paper cart's pad colour, so the contact points read the same in every scene.

Run ``python -m tricontact.assets.make_transporter [--scene mt-truss]`` to regenerate
``assets/transporter.glb`` and ``assets/transporter.json`` (the legs it was built from).  The build is
deterministic: the same legs give the same mesh.
"""
from __future__ import annotations


import numpy as np
import trimesh

from .make_cart import DECK_COLOUR, LEG_COLOUR, PAD_COLOUR, coloured, write_asset

#: Frame: box-beam section (width and height), m; how far it reaches past the feet along x, m;
#: its underside above the highest foot (room for the trucks), m.
BEAM_SECTION = 0.14
FRAME_OVERHANG = 0.15
TRUCK_HEIGHT = 0.3
#: Deck plate thickness and its inset from the frame's outer edge, m.
DECK_THICKNESS = 0.04
DECK_INSET = 0.05
#: Roller truck: wheel radius and width, their spacing along the rail (centre to centre), m; bogie
#: length (x), width (y) and height (z), m; strut section, m; contact shoe length, width, thickness, m.
WHEEL_RADIUS = 0.09
WHEEL_WIDTH = 0.1
WHEEL_SPACING = 0.42
BOGIE_SIZE = (0.64, 0.2, 0.08)
STRUT_SECTION = 0.1
SHOE_SIZE = (0.2, 0.14, 0.03)
#: Linear drive unit beside truck A: housing size (x, y, z), its gap to the bogie (y), motor radius, m.
LDU_SIZE = (0.5, 0.26, 0.2)
LDU_GAP = 0.04
LDU_MOTOR_RADIUS = 0.08
#: Mast on the deck: radius and height, m; grapple fixture disc radius and thickness, m.
MAST_RADIUS = 0.11
MAST_HEIGHT = 0.55
FIXTURE_RADIUS = 0.3
FIXTURE_THICKNESS = 0.06
#: Polygon sections of the round parts (wheels, motor, mast, fixture).
ROUND_SECTIONS = 20
#: Colours (RGBA): frame, deck, trucks (struts and bogies), wheels, contact shoes, LDU, mast and fixture.
FRAME_COLOUR = (185, 190, 200, 255)
TRUCK_COLOUR = LEG_COLOUR                     # the paper cart's legs' grey; its deck's orange (DECK_COLOUR)
WHEEL_COLOUR = (25, 25, 30, 255)
SHOE_COLOUR = PAD_COLOUR
LDU_COLOUR = (50, 90, 170, 255)
MAST_COLOUR = (235, 235, 240, 255)
#: The colours of the rigid body above the legs (what a flexible cart's deck keeps,
#: :func:`tricontact.app.cart_mesh.deck_mesh`): frame, deck, mast.
BODY_COLOURS = (FRAME_COLOUR, DECK_COLOUR, MAST_COLOUR)


def build_transporter(leg_a, leg_b, leg_c) -> trimesh.Trimesh:
    """The Mobile Transporter mesh in its frame b2 from the three feet (3,) each, m; coloured per part."""
    feet = np.array([leg_a, leg_b, leg_c], dtype=float)
    parts: list[trimesh.Trimesh] = []
    frame_bottom = feet[:, 2].max() + TRUCK_HEIGHT
    frame_top = frame_bottom + BEAM_SECTION
    x0, x1 = feet[:, 0].min() - FRAME_OVERHANG, feet[:, 0].max() + FRAME_OVERHANG
    y0, y1 = feet[:, 1].min(), feet[:, 1].max()
    h = BEAM_SECTION / 2
    # Ladder frame: side rails along x at the feet's outermost y, cross beams along y at each foot's x.
    for y in np.unique([y0, y1]):
        parts.append(_box(FRAME_COLOUR, (x0, y - h, frame_bottom), (x1, y + h, frame_top)))
    for x in np.unique(np.r_[x0 + h, feet[:, 0], x1 - h]):
        parts.append(_box(FRAME_COLOUR, (x - h, y0 + h, frame_bottom), (x + h, y1 - h, frame_top)))
    parts.append(_box(DECK_COLOUR, (x0 + DECK_INSET, y0 - h + DECK_INSET, frame_top),
                      (x1 - DECK_INSET, y1 + h - DECK_INSET, frame_top + DECK_THICKNESS)))
    centre = feet[:, :2].mean(axis=0)
    for k, foot in enumerate(feet):
        parts += _truck(foot, frame_bottom)
        if k == 0:
            parts += _drive_unit(foot, centre)
    deck_top = frame_top + DECK_THICKNESS
    mast_top = deck_top + MAST_HEIGHT
    parts.append(_cylinder(MAST_COLOUR, MAST_RADIUS, (centre[0], centre[1], deck_top), (centre[0], centre[1], mast_top)))
    parts.append(_cylinder(MAST_COLOUR, FIXTURE_RADIUS, (centre[0], centre[1], mast_top),
                           (centre[0], centre[1], mast_top + FIXTURE_THICKNESS)))
    return trimesh.util.concatenate(parts)


def _truck(foot: np.ndarray, frame_bottom: float) -> list[trimesh.Trimesh]:
    """A roller truck under the frame at ``foot`` (3,): shoe (underside centre at the foot), wheels, bogie, strut."""
    fx, fy, fz = foot
    sx, sy, sz = SHOE_SIZE
    bx, by, bz = BOGIE_SIZE
    out = [_box(SHOE_COLOUR, (fx - sx / 2, fy - sy / 2, fz), (fx + sx / 2, fy + sy / 2, fz + sz))]
    axle = fz + WHEEL_RADIUS                       # wheels resting on the rail beside the shoe
    for dx in (-WHEEL_SPACING / 2, WHEEL_SPACING / 2):
        out.append(_cylinder(WHEEL_COLOUR, WHEEL_RADIUS, (fx + dx, fy - WHEEL_WIDTH / 2, axle),
                             (fx + dx, fy + WHEEL_WIDTH / 2, axle)))
    bogie_bottom = axle + WHEEL_RADIUS / 2
    out.append(_box(TRUCK_COLOUR, (fx - bx / 2, fy - by / 2, bogie_bottom), (fx + bx / 2, fy + by / 2, bogie_bottom + bz)))
    s = STRUT_SECTION / 2
    out.append(_box(TRUCK_COLOUR, (fx - s, fy - s, bogie_bottom + bz), (fx + s, fy + s, frame_bottom)))
    return out


def _drive_unit(foot: np.ndarray, centre: np.ndarray) -> list[trimesh.Trimesh]:
    """The LDU housing beside the truck at ``foot`` (3,), on the side toward the frame's ``centre`` (2,),
    and its motor along x on top."""
    fx, fy, fz = foot
    side = 1.0 if centre[1] >= fy else -1.0
    lx, ly, lz = LDU_SIZE
    y_near = fy + side * (BOGIE_SIZE[1] / 2 + LDU_GAP)
    ya, yb = sorted((y_near, y_near + side * ly))
    z0 = fz + WHEEL_RADIUS / 2
    housing = _box(LDU_COLOUR, (fx - lx / 2, ya, z0), (fx + lx / 2, yb, z0 + lz))
    yc, zc = (ya + yb) / 2, z0 + lz + LDU_MOTOR_RADIUS
    motor = _cylinder(LDU_COLOUR, LDU_MOTOR_RADIUS, (fx - lx / 2, yc, zc), (fx + lx / 2, yc, zc))
    return [housing, motor]


def _box(rgba, lo, hi) -> trimesh.Trimesh:
    return coloured(trimesh.creation.box(bounds=np.array([lo, hi], dtype=float)), rgba)


def _cylinder(rgba, radius: float, start, end) -> trimesh.Trimesh:
    return coloured(trimesh.creation.cylinder(radius=radius, segment=np.array([start, end], dtype=float),
                                               sections=ROUND_SECTIONS), rgba)


def main(argv: list[str] | None = None) -> int:
    """Write ``transporter.glb`` and ``transporter.json`` beside this file from a scene's legs."""
    return write_asset("transporter", build_transporter, "mt-truss", __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
