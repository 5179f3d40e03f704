"""
The drawn ship in ``base_link``, as triangle lists generated from the configuration.

Hull, G deck, topsides, superstructure and the open bow doors, in REP-103 FLU at G
(numpy only).

Every dimension comes from the main particulars (L, B, d, KG and the G-deck freeboard of
``ShipParticulars``) and the display section (``DisplayParticulars``):

- the hull runs from the keel (KG below G) to G deck (d + freeboard above the keel), from
  the transom at L/2 aft of G to the bow front ``bow_overhang_m`` forward of L/2; its deck
  outline narrows from the transom breadth to B over the stern run and from B to the bow
  front (the bow door width) over the entrance; the stem is raked, the sides are vertical
  (the model's wall-sided hull);
- the topsides, the hull's sides from G deck up to the upper vehicle deck, enclose the G
  deck all round except at the bow front, which is the open bow door;
- the passenger superstructure stands on the upper deck;
- the two leaves of the bow door, hinged at the sides of the opening, stand open, swung
  forward through 90 degrees.

Each part is a (N, 3, 3) array of triangles, counter-clockwise seen from outside; the
markers draw the topsides and superstructure translucent, so that the deck water inside
them stays in view.
"""

from dataclasses import dataclass
import math
from typing import List, NamedTuple

from herald_sim.display.scene import deck_height_above_g_m
from herald_sim.model.display_particulars import DisplayParticulars
from herald_sim.model.particulars import ShipParticulars
import numpy as np

ENTRANCE_POINTS = 6
"""Points of the deck outline along each side of the bow entrance (its smoothness)."""
STERN_RUN_FRACTION = 0.5
"""The stern run (transom breadth to B) as a fraction of the bow entrance's length."""
DOOR_THICKNESS_FRACTION = 0.05
"""Thickness of a bow-door leaf as a fraction of its width (a drawn slab, not a plane)."""


class Heights(NamedTuple):
    """Heights in base_link (m above G) of the drawn decks."""

    keel: float
    deck: float
    """G deck."""
    upper_deck: float
    top: float
    """Top of the superstructure."""


@dataclass(frozen=True)
class ShipGeometry:
    """The drawn ship's parts as triangle lists (N, 3, 3) in base_link, m."""

    hull: np.ndarray
    """Keel to G deck: bottom, sides, transom, stem (opaque)."""
    deck: np.ndarray
    """The G deck surface."""
    topsides: np.ndarray
    """The sides from G deck to the upper deck, open at the bow front."""
    superstructure: np.ndarray
    bow_doors: np.ndarray
    heights: Heights
    outline: np.ndarray
    """The deck outline (K, 2), x forward, y port, counter-clockwise from above."""


def heights(ship: ShipParticulars, display: DisplayParticulars) -> Heights:
    """Return the heights of the keel, the decks and the superstructure top above G."""
    deck = deck_height_above_g_m(ship)
    upper = deck + display.upper_deck_height_m
    return Heights(-ship.kg_m, deck, upper, upper + display.superstructure_height_m)


def bow_front_half_width_m(ship: ShipParticulars, display: DisplayParticulars) -> float:
    """Return half the width of the drawn bow front (the door opening, at most 0.9 B)."""
    return 0.5 * min(display.bow_door_width_m, 0.9 * ship.breadth_m)


def _half_breadths(ship: ShipParticulars, display: DisplayParticulars,
                   bow_x_m: float) -> np.ndarray:
    """Return the starboard deck outline (x, half-breadth) from the transom to the bow."""
    aft = -0.5 * ship.length_m
    overall = bow_x_m - aft
    entrance = display.bow_entrance_fraction * overall
    half = 0.5 * ship.breadth_m
    front = bow_front_half_width_m(ship, display)
    run = min(STERN_RUN_FRACTION * entrance, overall - entrance)
    points = [(aft, display.transom_breadth_fraction * half), (aft + run, half)]
    for t in np.linspace(0.0, 1.0, ENTRANCE_POINTS):
        x = bow_x_m - entrance + t * entrance
        points.append((x, front + (half - front) * (1.0 - t * t)))
    return np.asarray(points)


def _outline(half_breadths: np.ndarray) -> np.ndarray:
    """Return the closed deck outline, counter-clockwise from above (starboard first)."""
    starboard = np.column_stack([half_breadths[:, 0], -half_breadths[:, 1]])
    port = half_breadths[::-1]
    return np.vstack([starboard, port])


def _fan(polygon: np.ndarray, z: float, up: bool) -> List[np.ndarray]:
    """Triangulate a convex polygon (K, 2) at height z, facing up or down."""
    centre = np.append(polygon.mean(axis=0), z)
    ring = np.column_stack([polygon, np.full(len(polygon), z)])
    triangles = []
    for i in range(len(ring)):
        a, b = ring[i], ring[(i + 1) % len(ring)]
        triangles.append(np.array([centre, a, b] if up else [centre, b, a]))
    return triangles


def _walls(lower: np.ndarray, upper: np.ndarray, skip: int = -1) -> List[np.ndarray]:
    """Return the quads between two rings (K, 3) of a counter-clockwise outline."""
    triangles = []
    for i in range(len(lower)):
        if i == skip:
            continue
        j = (i + 1) % len(lower)
        triangles.append(np.array([lower[i], lower[j], upper[j]]))
        triangles.append(np.array([lower[i], upper[j], upper[i]]))
    return triangles


def _box_faces(outline: np.ndarray, z0: float, z1: float) -> List[np.ndarray]:
    """Return the faces of a prism over a 4-point outline: two triangles per face."""
    lower = np.column_stack([outline, np.full(4, z0)])
    upper = np.column_stack([outline, np.full(4, z1)])
    bottom = [np.array([lower[0], lower[2], lower[1]]), np.array([lower[0], lower[3], lower[2]])]
    top = [np.array([upper[0], upper[1], upper[2]]), np.array([upper[0], upper[2], upper[3]])]
    return bottom + _walls(lower, upper) + top


def ship_geometry(ship: ShipParticulars, display: DisplayParticulars) -> ShipGeometry:
    """Return the drawn ship of the particulars (see the module docstring)."""
    levels = heights(ship, display)
    bow_x = 0.5 * ship.length_m + display.bow_overhang_m
    half_breadths = _half_breadths(ship, display, bow_x)
    outline = _outline(half_breadths)
    # The keel outline: the same sides, the bow part drawn aft by the stem rake.
    rake = math.tan(display.stem_rake_rad) * (levels.deck - levels.keel)
    entrance_start = half_breadths[2, 0]
    keel_outline = outline.copy()
    forward = keel_outline[:, 0] > entrance_start
    squeeze = max(0.0, 1.0 - rake / max(bow_x - entrance_start, 1e-9))
    keel_outline[forward, 0] = entrance_start + (keel_outline[forward, 0]
                                                 - entrance_start) * squeeze
    keel_ring = np.column_stack([keel_outline, np.full(len(outline), levels.keel)])
    deck_ring = np.column_stack([outline, np.full(len(outline), levels.deck)])
    hull = _fan(keel_outline, levels.keel, up=False) + _walls(keel_ring, deck_ring)
    deck = _fan(outline, levels.deck, up=True)
    # Topsides: every side of the outline but the bow front (the door opening).
    front_edge = len(half_breadths) - 1  # starboard bow point -> port bow point
    upper_ring = np.column_stack([outline, np.full(len(outline), levels.upper_deck)])
    topsides = _walls(deck_ring, upper_ring, skip=front_edge)
    overall = bow_x + 0.5 * ship.length_m
    aft = -0.5 * ship.length_m + display.superstructure_aft_fraction * overall
    fore = aft + display.superstructure_length_fraction * overall
    half = 0.5 * ship.breadth_m
    house = _box_faces(np.array([(aft, -half), (fore, -half), (fore, half), (aft, half)]),
                       levels.upper_deck, levels.top)
    doors = []
    front = bow_front_half_width_m(ship, display)
    door_top = levels.deck + min(display.bow_door_height_m, display.upper_deck_height_m)
    thickness = DOOR_THICKNESS_FRACTION * front
    for side in (-1.0, 1.0):  # each leaf hinged at its side of the opening, swung forward
        y_outer, y_inner = side * front, side * (front - thickness)
        leaf = np.array([(bow_x, y_outer), (bow_x + front, y_outer),
                         (bow_x + front, y_inner), (bow_x, y_inner)])
        if side > 0:
            leaf = leaf[::-1]
        doors += _box_faces(leaf, levels.deck, door_top)
    return ShipGeometry(np.array(hull), np.array(deck), np.array(topsides), np.array(house),
                        np.array(doors), levels, outline)
