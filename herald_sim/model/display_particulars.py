"""
The display dimensions of the ship: what the 3-D view needs and the equations do not.

The ``display`` section of the model file (``config/herald.yaml``).  The hull drawn in
Foxglove is generated from these and the main particulars (``ShipParticulars``: L, B,
d, KG and the G-deck freeboard), so that no dimension is placed by hand in the drawing
code (``herald_sim.display.ship``).  The equations of motion never read them, and any
ship the model admits can be drawn: lengths along the ship are fractions of the drawn
length, and the bow doors are drawn at most as wide as the bow front and as high as the
upper deck.  Sources as in ``particulars.py``: the bow opening is Hua's text (MODEL.md
§5.1); [C] marks a drawing choice where the material gives no figure.
"""

from dataclasses import dataclass

from herald_sim.model.fields import quantity
from herald_sim.model.units import DEGREE_RAD


@dataclass(frozen=True)
class DisplayParticulars:
    """Dimensions of the drawn ship beyond the main particulars (display only)."""

    bow_overhang_m: float = quantity(
        'How far the bow front at G deck lies forward of L/2 before G: L + this is the '
        'length overall, about 132 m for the Spirit class [C]', 'm', 0.0, 100.0, 5.8)
    bow_entrance_fraction: float = quantity(
        'Length over which the deck outline narrows from the full breadth to the bow '
        'front, as a fraction of the length overall [C]', '1', 0.05, 0.5, 0.22)
    stem_rake_rad: float = quantity(
        'Rake of the stem from the vertical, the keel ending aft of the bow front '
        '[C]', 'rad', 0.0, 60.0 * DEGREE_RAD, 35.0 * DEGREE_RAD)
    transom_breadth_fraction: float = quantity(
        'Breadth of the transom as a fraction of B [C]', '1', 0.1, 1.0, 0.85)
    bow_door_width_m: float = quantity(
        'Width of the bow door opening, the drawn bow front (Hua: 6.0 m x 4.9 m); at most '
        '0.9 B is drawn', 'm', 0.5, 50.0, 6.0)
    bow_door_height_m: float = quantity(
        'Height of the bow door opening above G deck (Hua: 6.0 m x 4.9 m); at most the '
        'upper deck height is drawn', 'm', 0.5, 20.0, 4.9)
    upper_deck_height_m: float = quantity(
        'Height of the upper vehicle deck (E deck) above G deck, the top of the enclosed '
        'G deck [C: over the 4.9 m bow opening]', 'm', 0.5, 20.0, 5.3)
    superstructure_height_m: float = quantity(
        'Height of the passenger superstructure above the upper vehicle deck [C]',
        'm', 0.5, 40.0, 9.0)
    superstructure_length_fraction: float = quantity(
        'Length of the passenger superstructure as a fraction of the length overall [C]',
        '1', 0.05, 1.0, 0.6)
    superstructure_aft_fraction: float = quantity(
        'Distance of its aft end forward of the transom, as a fraction of the length '
        'overall [C]', '1', 0.0, 0.95, 0.17)
