"""
The deck water in ``base_link`` (REP-103 FLU at G), for the 3-D markers (numpy only).

The water is the exact box-deck body (``herald_sim.model.box_deck``, meshed by
``water_mesh``) holding the model's water volume at its heel and trim on G deck, so it
grows and slides to the low side (the ship itself: ``herald_sim.display.ship``).  For
the wedge formulas (eqs. 15/16) this is the real shape of that much water on the 113 m
deck: their wedge would be longer than the deck at HOFE's small trim (MODEL.md §3.6).
"""

from typing import Sequence

from herald_sim.display.water_mesh import water_polyhedron_triangles
from herald_sim.model import box_deck
from herald_sim.model.particulars import ShipParticulars
import numpy as np


def deck_height_above_g_m(ship: ShipParticulars) -> float:
    """Return the height of G deck above G, d + freeboard - KG (negative: below G)."""
    return ship.draught_m + ship.deck_freeboard_m - ship.kg_m


def water_triangles(ship: ShipParticulars, water_kg: float, heel_rad: float,
                    floor: bool = True) -> np.ndarray:
    """
    Return the deck water as an outward-oriented triangle list in base_link.

    Shape (N, 3, 3) in m; empty for no water.  Closed, or without ``floor`` open on the
    deck (see ``water_mesh``).  Deck coordinates (fwd, stbd, up) map to FLU by flipping
    the transverse axis, which also reverses each triangle's winding.
    """
    volume = max(water_kg, 0.0) / ship.water_density_kg_m3
    deck = box_deck.BoxDeck(ship.deck_length_m, ship.breadth_m)
    triangles = water_polyhedron_triangles(volume, heel_rad, ship.tan_trim, deck, floor)
    flu = triangles[:, ::-1, :] * np.array([1.0, -1.0, 1.0])
    flu[:, :, 2] += deck_height_above_g_m(ship)
    return flu


def mesh_volume_m3(triangles: np.ndarray,
                   about: Sequence[float] = (0.0, 0.0, 0.0)) -> float:
    """
    Return the volume of an outward-oriented triangle list (divergence theorem).

    Taken about the point ``about``: faces missing from a mesh in a plane through it
    (the open floor of the deck water) add nothing, so an open mesh gives its volume too.
    """
    if len(triangles) == 0:
        return 0.0
    shifted = triangles - np.asarray(about, dtype=float)
    a, b, c = shifted[:, 0], shifted[:, 1], shifted[:, 2]
    return float(np.einsum('ij,ij->i', a, np.cross(b, c)).sum() / 6.0)
