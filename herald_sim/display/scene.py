"""
Display geometry of the ship and its deck water in ``base_link`` (REP-103 FLU at G).

Pure numpy, for the 3-D markers.  The hull is a box of the main dimensions from
the keel to G deck with a deckhouse on top; the water is the exact box-deck body
(``herald_sim.model.box_deck``, meshed by ``water_mesh``) holding the model's water
volume at its heel and trim, so it grows and slides to the low side.  For the wedge formulas
(eqs. 15/16) this is the real shape of that much water on the 113 m deck: their
wedge would be longer than the deck at HOFE's small trim (MODEL.md §3.6).
"""

from dataclasses import dataclass
from typing import Tuple

from herald_sim.display.water_mesh import water_polyhedron_triangles
from herald_sim.model import box_deck
from herald_sim.model.particulars import ShipParticulars
import numpy as np

DECKHOUSE_HEIGHT_M = 12.0
"""Height of the drawn superstructure above G deck (display only) [C]."""
DECKHOUSE_LENGTH_FRACTION = 0.75


@dataclass(frozen=True)
class Block:
    """An axis-aligned box in base_link: centre and full size (m)."""

    center_m: Tuple[float, float, float]
    size_m: Tuple[float, float, float]


def deck_height_above_g_m(ship: ShipParticulars) -> float:
    """Return the height of G deck above G, d + freeboard - KG (negative: below G)."""
    return ship.draught_m + ship.deck_freeboard_m - ship.kg_m


def hull_blocks(ship: ShipParticulars) -> Tuple[Block, Block]:
    """Return the hull (keel to G deck) and the deckhouse as blocks in base_link."""
    deck_z = deck_height_above_g_m(ship)
    keel_z = -ship.kg_m
    hull = Block((0.0, 0.0, 0.5 * (keel_z + deck_z)),
                 (ship.length_m, ship.breadth_m, deck_z - keel_z))
    house = Block((0.0, 0.0, deck_z + 0.5 * DECKHOUSE_HEIGHT_M),
                  (DECKHOUSE_LENGTH_FRACTION * ship.length_m, ship.breadth_m,
                   DECKHOUSE_HEIGHT_M))
    return hull, house


def water_triangles(ship: ShipParticulars, water_kg: float, heel_rad: float) -> np.ndarray:
    """
    Return the deck water as a closed, outward-oriented triangle list in base_link.

    Shape (N, 3, 3) in m; empty for no water.  Deck coordinates (fwd, stbd, up) map to
    FLU by flipping the transverse axis, which also reverses each triangle's winding.
    """
    volume = max(water_kg, 0.0) / ship.water_density_kg_m3
    deck = box_deck.BoxDeck(ship.deck_length_m, ship.breadth_m)
    triangles = water_polyhedron_triangles(volume, heel_rad, ship.tan_trim, deck)
    flu = triangles[:, ::-1, :] * np.array([1.0, -1.0, 1.0])
    flu[:, :, 2] += deck_height_above_g_m(ship)
    return flu


def mesh_volume_m3(triangles: np.ndarray) -> float:
    """Return the volume enclosed by an outward-oriented triangle list (divergence theorem)."""
    if len(triangles) == 0:
        return 0.0
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    return float(np.einsum('ij,ij->i', a, np.cross(b, c)).sum() / 6.0)
