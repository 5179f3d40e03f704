"""The display geometry: the water mesh holds the model's water, on the low side, in FLU."""

import math

from herald_sim.display.scene import deck_height_above_g_m, mesh_volume_m3, water_triangles
from herald_sim.model.particulars import ShipParticulars
import numpy as np
import pytest

SHIP = ShipParticulars()


@pytest.mark.parametrize('tonnes', [50.0, 200.0, 415.0, 700.0])
@pytest.mark.parametrize('heel_deg', [-40.0, -10.0, 0.0, 5.0, 25.0])
def test_water_mesh_volume_equals_model_volume(tonnes, heel_deg):
    """The right-handed FLU mesh encloses the model's volume, m_w / rho (within 1e-9)."""
    mesh = water_triangles(SHIP, tonnes * 1000.0, math.radians(heel_deg))
    volume = tonnes * 1000.0 / SHIP.water_density_kg_m3
    assert mesh_volume_m3(mesh) == pytest.approx(volume, rel=1e-9)


def test_water_slides_to_the_low_side():
    """A port heel (phi < 0) puts the water on the port side, y > 0 in FLU, and vice versa."""
    port = water_triangles(SHIP, 300e3, math.radians(-20.0)).reshape(-1, 3)
    starboard = water_triangles(SHIP, 300e3, math.radians(20.0)).reshape(-1, 3)
    assert port[:, 1].mean() > 5.0
    assert starboard[:, 1].mean() < -5.0


def test_water_sits_on_g_deck_inside_the_hull():
    """Every vertex lies on or above G deck (2.92 m below G) and within the deck walls."""
    points = water_triangles(SHIP, 400e3, math.radians(-30.0)).reshape(-1, 3)
    assert deck_height_above_g_m(SHIP) == pytest.approx(5.7 + 1.11 - 9.73)
    assert points[:, 2].min() == pytest.approx(deck_height_above_g_m(SHIP), abs=1e-9)
    assert np.all(np.abs(points[:, 0]) <= SHIP.deck_length_m / 2 + 1e-9)
    assert np.all(np.abs(points[:, 1]) <= SHIP.breadth_m / 2 + 1e-9)


def test_no_water_no_mesh():
    """No water gives an empty mesh of volume 0."""
    mesh = water_triangles(SHIP, 0.0, 0.3)
    assert mesh.shape == (0, 3, 3) and mesh_volume_m3(mesh) == 0.0


@pytest.mark.parametrize('heel_deg', [-36.0, -5.0, 20.0])
def test_open_water_mesh_holds_the_volume_about_the_deck(heel_deg):
    """Without its floor the mesh has fewer faces and, about the deck plane, the same volume."""
    closed = water_triangles(SHIP, 470e3, math.radians(heel_deg))
    open_mesh = water_triangles(SHIP, 470e3, math.radians(heel_deg), floor=False)
    assert len(open_mesh) < len(closed)
    deck = (0.0, 0.0, deck_height_above_g_m(SHIP))
    volume = 470e3 / SHIP.water_density_kg_m3
    assert mesh_volume_m3(open_mesh, about=deck) == pytest.approx(volume, rel=1e-9)
    assert mesh_volume_m3(closed, about=(3.0, -2.0, 7.0)) == pytest.approx(volume, rel=1e-9)
