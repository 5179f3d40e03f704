"""The drawn ship: generated from the configuration's dimensions, closed and outward."""

from dataclasses import replace
import math

from herald_sim.config import load_model_config
from herald_sim.display.scene import mesh_volume_m3
from herald_sim.display.ship import bow_front_half_width_m, ship_geometry
import numpy as np
import pytest

CONFIG = load_model_config()
SHIP, DISPLAY = CONFIG.ship, CONFIG.display
GEOMETRY = ship_geometry(SHIP, DISPLAY)


def points(triangles: np.ndarray) -> np.ndarray:
    """Return the vertices of a triangle list, (3N, 3)."""
    return triangles.reshape(-1, 3)


def normals(triangles: np.ndarray) -> np.ndarray:
    """Return the (unnormalised) normals of a triangle list by its winding."""
    return np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])


def test_the_hull_has_the_main_dimensions_and_the_real_freeboard():
    """Keel KG below G, G deck d + f above the keel, breadth B, transom at L/2 aft of G."""
    hull = points(GEOMETRY.hull)
    assert hull[:, 2].min() == pytest.approx(-SHIP.kg_m)
    deck_z = GEOMETRY.heights.deck
    assert hull[:, 2].max() == pytest.approx(deck_z)
    # The G-deck freeboard: the deck stands f above the waterline (OG below G).
    assert deck_z - (-SHIP.og_m) == pytest.approx(SHIP.deck_freeboard_m)
    assert 2.0 * hull[:, 1].max() == pytest.approx(SHIP.breadth_m)
    assert hull[:, 0].min() == pytest.approx(-0.5 * SHIP.length_m)
    assert hull[:, 0].max() == pytest.approx(0.5 * SHIP.length_m + DISPLAY.bow_overhang_m)


def test_bow_and_stern_have_their_shape():
    """The transom is narrower than B, the bow front is the door opening, the stem raked."""
    outline = GEOMETRY.outline
    aft = outline[np.isclose(outline[:, 0], outline[:, 0].min())]
    assert 2.0 * np.abs(aft[:, 1]).max() == pytest.approx(
        DISPLAY.transom_breadth_fraction * SHIP.breadth_m)
    front = outline[np.isclose(outline[:, 0], outline[:, 0].max())]
    assert 2.0 * np.abs(front[:, 1]).max() == pytest.approx(DISPLAY.bow_door_width_m)
    keel = points(GEOMETRY.hull)
    keel = keel[np.isclose(keel[:, 2], -SHIP.kg_m)]
    rake = math.tan(DISPLAY.stem_rake_rad) * (GEOMETRY.heights.deck + SHIP.kg_m)
    assert outline[:, 0].max() - keel[:, 0].max() == pytest.approx(rake)


@pytest.mark.parametrize('part', ['superstructure', 'bow_doors'])
def test_closed_parts_are_outward(part):
    """Closed parts enclose a positive volume: every triangle is wound outward."""
    assert mesh_volume_m3(getattr(GEOMETRY, part)) > 0.0


def test_hull_and_deck_close_the_hull_outward():
    """Hull and G deck together enclose the hull, the sides facing outward."""
    closed = np.concatenate([GEOMETRY.hull, GEOMETRY.deck])
    volume = mesh_volume_m3(closed)
    box = SHIP.length_m * SHIP.breadth_m * (GEOMETRY.heights.deck + SHIP.kg_m)
    assert 0.8 * box < volume < 1.1 * box
    side = GEOMETRY.hull[np.abs(normals(GEOMETRY.hull)[:, 2]) < 1e-9]
    centres = side.mean(axis=1)
    outward = np.einsum('ij,ij->i', normals(side)[:, :2], centres[:, :2])
    assert np.all(outward > 0.0)


def test_topsides_enclose_g_deck_but_the_open_bow():
    """The topsides rise from G deck to the upper deck all round, except at the bow door."""
    topsides = points(GEOMETRY.topsides)
    assert topsides[:, 2].min() == pytest.approx(GEOMETRY.heights.deck)
    assert topsides[:, 2].max() == pytest.approx(
        GEOMETRY.heights.deck + DISPLAY.upper_deck_height_m)
    front_x = GEOMETRY.outline[:, 0].max()
    centres = GEOMETRY.topsides.mean(axis=1)
    at_front = np.isclose(centres[:, 0], front_x)
    assert not np.any(at_front & (np.abs(centres[:, 1]) < bow_front_half_width_m(SHIP, DISPLAY)))


def test_the_bow_doors_stand_open_forward_of_the_opening():
    """Two leaves, as high as the opening, forward of the bow front at its sides."""
    doors = points(GEOMETRY.bow_doors)
    front_x = GEOMETRY.outline[:, 0].max()
    assert doors[:, 0].min() == pytest.approx(front_x)
    assert doors[:, 2].max() - doors[:, 2].min() == pytest.approx(DISPLAY.bow_door_height_m)
    assert np.abs(doors[:, 1]).max() == pytest.approx(0.5 * DISPLAY.bow_door_width_m)
    assert (doors[:, 1] > 0).any() and (doors[:, 1] < 0).any()


def test_the_drawing_follows_the_configuration():
    """Other dimensions give another drawing: nothing is placed by hand."""
    ship = replace(SHIP, breadth_m=30.0, kg_m=11.0)
    display = replace(DISPLAY, superstructure_height_m=4.0, upper_deck_height_m=7.0)
    other = ship_geometry(ship, display)
    assert 2.0 * points(other.hull)[:, 1].max() == pytest.approx(30.0)
    assert points(other.hull)[:, 2].min() == pytest.approx(-11.0)
    assert other.heights.top - other.heights.upper_deck == pytest.approx(4.0)
    assert points(other.superstructure)[:, 2].min() == pytest.approx(other.heights.deck + 7.0)
