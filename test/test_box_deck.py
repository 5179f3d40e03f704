"""Tests of the exact flat-deck box water model, herald_sim.model.box_deck."""

import math
from typing import Callable, Dict, List, Tuple

from herald_sim.display.water_mesh import water_polyhedron_triangles
from herald_sim.model.box_deck import (
    BoxDeck,
    DEFAULT_DECK,
    DEFAULT_TAN_TRIM,
    heeling_lever_m,
    water_body,
    WaterBody,
)
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

L_D = 113.0
B = 22.7
G_G = -1.11
TAN_ALPHA = 0.8 / 126.1
RAD = math.pi / 180.0


def eq15(volume: float, heel: float, tan_trim: float, g_g: float) -> Tuple[float, float, float]:
    """Return the width a, length b and lever of the eq. (15) tetrahedron."""
    tan_phi = math.tan(heel)
    a = (6.0 * volume * tan_trim / tan_phi ** 2) ** (1.0 / 3.0)
    b = a * tan_phi / tan_trim
    lever = math.cos(heel) * (B / 2.0 - a / 4.0 * (1.0 - tan_phi ** 2) - g_g * tan_phi)
    return a, b, lever


def mesh_volume_centroid(tris: np.ndarray) -> Tuple[float, np.ndarray]:
    """Return the divergence-theorem volume and centroid of a closed triangle mesh."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    six_v = np.einsum('ij,ij->i', a, np.cross(b, c))
    volume = six_v.sum() / 6.0
    centroid = (six_v[:, None] * (a + b + c)).sum(axis=0) / (24.0 * volume)
    return float(volume), centroid


def up_vector(heel: float, tan_trim: float) -> np.ndarray:
    """Return the unit up vector n in deck coordinates."""
    alpha = math.atan(tan_trim)
    return np.array([-math.sin(alpha) * math.cos(heel), -math.sin(heel),
                     math.cos(alpha) * math.cos(heel)])


def body_vector(body: WaterBody) -> np.ndarray:
    """Return the numeric fields of a water body as an array."""
    return np.array([body.level_m, body.centroid_xi_m, body.centroid_eta_m,
                     body.centroid_zeta_m, body.free_surface_area_m2,
                     body.wetted_deck_area_m2, body.depth_max_m])


# ------------------------------------------------------------------------------ validation

@pytest.mark.parametrize('length, breadth', [
    (0.0, 22.7), (113.0, -1.0), (math.nan, 22.7), (113.0, math.inf), ('x', 22.7)])
def test_deck_rejects_bad_dimensions(length: float, breadth: float) -> None:
    with pytest.raises(ValueError, match='BoxDeck'):
        BoxDeck(length, breadth)


def test_deck_defaults() -> None:
    assert DEFAULT_DECK == BoxDeck(113.0, 22.7)
    assert DEFAULT_DECK.area_m2 == pytest.approx(113.0 * 22.7)
    with pytest.raises(AttributeError):
        DEFAULT_DECK.length_m = 100.0  # type: ignore[misc]


@pytest.mark.parametrize('func', [water_body, heeling_lever_m, water_polyhedron_triangles])
@pytest.mark.parametrize('volume, heel, tan_trim, match', [
    (math.nan, 0.1, TAN_ALPHA, 'volume'),
    (math.inf, 0.1, TAN_ALPHA, 'volume'),
    (-1.0, 0.1, TAN_ALPHA, 'volume'),
    (10.0, math.pi / 2.0, TAN_ALPHA, 'heel'),
    (10.0, -math.pi / 2.0, TAN_ALPHA, 'heel'),
    (10.0, 2.0, TAN_ALPHA, 'heel'),
    (10.0, math.nan, TAN_ALPHA, 'heel'),
    (10.0, 0.1, -1e-6, 'tan_trim'),
    (10.0, 0.1, math.nan, 'tan_trim'),
])
def test_rejects_bad_inputs(func: Callable, volume: float, heel: float, tan_trim: float,
                            match: str) -> None:
    with pytest.raises(ValueError, match=match):
        func(volume, heel, tan_trim, DEFAULT_DECK)


def test_lever_rejects_bad_g_g() -> None:
    with pytest.raises(ValueError, match='g_g_m'):
        heeling_lever_m(10.0, 0.1, TAN_ALPHA, DEFAULT_DECK, math.nan)


@pytest.mark.parametrize('heel, tan_trim, xi, eta', [
    (0.2, TAN_ALPHA, L_D / 2, B / 2),
    (-0.2, TAN_ALPHA, L_D / 2, -B / 2),
    (0.0, TAN_ALPHA, L_D / 2, 0.0),
    (0.2, 0.0, 0.0, B / 2),
    (0.0, 0.0, 0.0, 0.0),
])
def test_zero_volume(heel: float, tan_trim: float, xi: float, eta: float) -> None:
    body = water_body(0.0, heel, tan_trim)
    assert body.volume_m3 == 0.0
    assert (body.centroid_xi_m, body.centroid_eta_m, body.centroid_zeta_m) == (xi, eta, 0.0)
    assert body.free_surface_area_m2 == 0.0
    assert body.touches == ()
    # The level is n . p at the lowest deck point.
    n = up_vector(heel, tan_trim)
    assert body.level_m == pytest.approx(float(n @ [xi, eta, 0.0]), abs=1e-12)
    assert heeling_lever_m(0.0, heel, tan_trim, DEFAULT_DECK, G_G) == 0.0
    assert water_polyhedron_triangles(0.0, heel, tan_trim).shape == (0, 3, 3)
    # The centroid is the limit of small volumes.
    tiny = water_body(1e-15, heel, tan_trim)
    assert tiny.centroid_xi_m == pytest.approx(xi, abs=1e-3)
    assert tiny.centroid_eta_m == pytest.approx(eta, abs=1e-3)


# ------------------------------------------------------------------------- eq. (15)

FITTING_CASES = [(v, h, TAN_ALPHA) for v in (5.0, 10.0, 20.0) for h in (10.0, 15.0, 20.0, 25.0)]
FITTING_CASES += [(v, h, 0.05) for v in (5.0, 50.0, 200.0) for h in (10.0, 20.0, 30.0, 40.0)]


@pytest.mark.parametrize('volume, heel_deg, tan_trim', FITTING_CASES)
def test_agrees_with_eq15_where_wedge_fits(volume: float, heel_deg: float,
                                           tan_trim: float) -> None:
    heel = heel_deg * RAD
    a, b, lever15 = eq15(volume, heel, tan_trim, G_G)
    assert a < B and b < L_D  # the premise: the wedge fits inside the deck
    body = water_body(volume, heel, tan_trim)
    assert body.touches == ('fwd', 'stbd')
    lever = heeling_lever_m(volume, heel, tan_trim, DEFAULT_DECK, G_G)
    assert lever == pytest.approx(lever15, rel=0.01)
    # Much closer than 1 % in fact: only O(alpha^2) differs.
    assert lever == pytest.approx(lever15, rel=0.2 * tan_trim ** 2)
    assert body.centroid_eta_m == pytest.approx(B / 2 - a / 4, rel=1e-3)
    assert body.centroid_zeta_m == pytest.approx(a * math.tan(heel) / 4, rel=1e-3)
    assert body.centroid_xi_m == pytest.approx(L_D / 2 - b / 4, rel=1e-3)
    # Negative heel mirrors.
    assert heeling_lever_m(volume, -heel, tan_trim, DEFAULT_DECK, G_G) == -lever


def test_departs_from_eq15_when_wedge_longer_than_deck() -> None:
    volume, heel = 600.0 / 1.025, 23.0 * RAD
    a, b, lever15 = eq15(volume, heel, TAN_ALPHA, G_G)
    assert b > 290.0  # the "tetrahedron" would be about 300 m long
    body = water_body(volume, heel, TAN_ALPHA)
    assert body.touches == ('fwd', 'aft', 'stbd')  # a prism along the whole deck
    lever = heeling_lever_m(volume, heel, TAN_ALPHA, DEFAULT_DECK, G_G)
    assert abs(lever / lever15 - 1.0) > 0.02
    # The prism is wider than the wedge at the forward wall would be at mid-length,
    # so its centroid lies further inboard: a smaller lever.
    assert lever < lever15


# --------------------------------------------------------------- hand-computed regimes

def test_regime_a_prism_no_trim() -> None:
    volume, heel = 195.1, 10.0 * RAD
    body = water_body(volume, heel, 0.0)
    a = math.sqrt(2.0 * volume / (L_D * math.tan(heel)))
    c = a * math.tan(heel)
    assert a < B
    assert L_D * a * a * math.tan(heel) / 2.0 == pytest.approx(volume, rel=1e-12)
    assert body.centroid_xi_m == 0.0
    assert body.centroid_eta_m == pytest.approx(B / 2 - a / 3, rel=1e-12)
    assert body.centroid_zeta_m == pytest.approx(c / 3, rel=1e-12)
    assert body.depth_max_m == pytest.approx(c, rel=1e-12)
    assert body.wetted_deck_area_m2 == pytest.approx(L_D * a, rel=1e-12)
    assert body.free_surface_area_m2 == pytest.approx(L_D * a / math.cos(heel), rel=1e-12)
    assert body.touches == ('fwd', 'aft', 'stbd')
    lever = heeling_lever_m(volume, heel, 0.0, DEFAULT_DECK, G_G)
    expected = (B / 2 - a / 3) * math.cos(heel) + (c / 3 - G_G) * math.sin(heel)
    assert lever == pytest.approx(expected, rel=1e-12)


def test_regime_b_tapering_layer_no_heel() -> None:
    volume = 195.1
    body = water_body(volume, 0.0, TAN_ALPHA)
    length = math.sqrt(2.0 * volume / (B * TAN_ALPHA))
    assert length == pytest.approx(52.05, abs=0.01) and length < L_D
    depth = length * TAN_ALPHA
    assert body.centroid_xi_m == pytest.approx(L_D / 2 - length / 3, rel=1e-12)
    assert body.centroid_eta_m == 0.0
    assert body.centroid_zeta_m == pytest.approx(depth / 3, rel=1e-12)
    assert body.depth_max_m == pytest.approx(depth, rel=1e-12)
    assert body.wetted_deck_area_m2 == pytest.approx(length * B, rel=1e-12)
    # The waterline is at xi = L/2 - length, so h = n . (L/2 - length, 0, 0).
    n = up_vector(0.0, TAN_ALPHA)
    assert body.level_m == pytest.approx(n[0] * (L_D / 2 - length), rel=1e-12)
    assert body.touches == ('fwd', 'stbd', 'port')
    assert heeling_lever_m(volume, 0.0, TAN_ALPHA, DEFAULT_DECK, G_G) == 0.0


def test_regime_c_uniform_layer() -> None:
    volume = 400.0
    body = water_body(volume, 0.0, 0.0)
    depth = volume / (L_D * B)
    assert body.depth_max_m == pytest.approx(depth, rel=1e-14)
    assert body.level_m == pytest.approx(depth, rel=1e-14)
    assert body.centroid_m == (0.0, 0.0, pytest.approx(depth / 2, rel=1e-14))
    assert body.free_surface_area_m2 == pytest.approx(L_D * B, rel=1e-14)
    assert body.touches == ('fwd', 'aft', 'stbd', 'port')
    assert body.spans_breadth and body.spans_length


def test_regime_d_trapezoid_across_breadth() -> None:
    volume, heel = 585.4, 0.5 * RAD
    body = water_body(volume, heel, 0.0)
    rise = B * math.tan(heel)
    mean = volume / (L_D * B)
    high = mean - rise / 2  # depth at the high (port) side
    assert high > 0.0
    # Rectangle of height `high` plus a triangle of height `rise` at the low side.
    a_rect, a_tri = B * high, B * rise / 2
    eta = a_tri * (B / 2 - B / 3) / (a_rect + a_tri)
    zeta = (a_rect * high / 2 + a_tri * (high + rise / 3)) / (a_rect + a_tri)
    assert L_D * (a_rect + a_tri) == pytest.approx(volume, rel=1e-12)
    assert body.centroid_eta_m == pytest.approx(eta, rel=1e-10)
    assert body.centroid_zeta_m == pytest.approx(zeta, rel=1e-10)
    assert body.depth_max_m == pytest.approx(high + rise, rel=1e-12)
    assert body.touches == ('fwd', 'aft', 'stbd', 'port')
    assert body.free_surface_area_m2 == pytest.approx(L_D * B / math.cos(heel), rel=1e-12)


@pytest.mark.parametrize('volume, heel_deg, tan_trim', [
    (20.0, 20.0, TAN_ALPHA), (150.0, 12.0, 0.05), (5.0, 70.0, 0.02)])
def test_regime_e_exact_tetrahedron(volume: float, heel_deg: float, tan_trim: float) -> None:
    heel = heel_deg * RAD
    alpha = math.atan(tan_trim)
    tan_phi = math.tan(heel)
    # V = a b c / 6 with b = a tan(phi) / sin(alpha), c = a tan(phi) / cos(alpha).
    a = (6.0 * volume * math.sin(alpha) * math.cos(alpha) / tan_phi ** 2) ** (1.0 / 3.0)
    b = a * tan_phi / math.sin(alpha)
    c = a * tan_phi / math.cos(alpha)
    assert a < B and b < L_D
    corner = np.array([L_D / 2, B / 2, 0.0])
    vertices = np.array([corner, corner - [b, 0, 0], corner - [0, a, 0], corner + [0, 0, c]])
    centroid = vertices.mean(axis=0)
    assert a * b * c / 6.0 == pytest.approx(volume, rel=1e-12)
    body = water_body(volume, heel, tan_trim)
    assert body.touches == ('fwd', 'stbd')
    assert np.allclose(body.centroid_m, centroid, rtol=1e-12, atol=1e-12)
    assert body.depth_max_m == pytest.approx(c, rel=1e-12)
    n = up_vector(heel, tan_trim)
    # The three wetted edges end on the free surface: n . p = h there.
    for vertex in vertices[1:]:
        assert float(n @ vertex) == pytest.approx(body.level_m, rel=1e-12)
    # Free surface: the triangle with those three vertices.
    area = 0.5 * np.linalg.norm(np.cross(vertices[2] - vertices[1], vertices[3] - vertices[1]))
    assert body.free_surface_area_m2 == pytest.approx(area, rel=1e-12)
    lever = heeling_lever_m(volume, heel, tan_trim, DEFAULT_DECK, G_G)
    expected = centroid[1] * math.cos(heel) + (centroid[2] - G_G) * math.sin(heel)
    assert lever == pytest.approx(expected, rel=1e-12)


def test_whole_deck_wet_except_high_corner() -> None:
    # Regime 3: all four walls wet, with a dry corner aft on the high side.
    body = water_body(600.0 / 1.025, 2.0 * RAD, TAN_ALPHA)
    assert body.touches == ('fwd', 'aft', 'stbd', 'port')
    assert body.wetted_deck_area_m2 < L_D * B
    tris = water_polyhedron_triangles(600.0 / 1.025, 2.0 * RAD, TAN_ALPHA)
    assert not np.any(np.all(np.isclose(tris[..., :2], [-L_D / 2, -B / 2]), axis=-1))


def test_free_surface_area_is_dv_dh() -> None:
    for volume, heel_deg, tan_trim in [(5.0, 10.0, TAN_ALPHA), (195.1, 10.0, TAN_ALPHA),
                                       (585.4, 2.0, TAN_ALPHA), (3000.0, 1.0, 0.01),
                                       (100.0, 0.0, TAN_ALPHA), (100.0, 5.0, 0.0)]:
        heel, dv = heel_deg * RAD, volume * 1e-5
        lower = water_body(volume - dv, heel, tan_trim)
        upper = water_body(volume + dv, heel, tan_trim)
        area = water_body(volume, heel, tan_trim).free_surface_area_m2
        assert (upper.level_m - lower.level_m) / (2 * dv) == pytest.approx(1 / area, rel=1e-6)


def test_include_trim_in_rotation() -> None:
    volume, heel = 50.0, 15.0 * RAD
    body = water_body(volume, heel, TAN_ALPHA)
    alpha = math.atan(TAN_ALPHA)
    height = body.centroid_zeta_m * math.cos(alpha) - body.centroid_xi_m * math.sin(alpha)
    expected = body.centroid_eta_m * math.cos(heel) + (height - G_G) * math.sin(heel)
    lever = heeling_lever_m(volume, heel, TAN_ALPHA, DEFAULT_DECK, G_G,
                            include_trim_in_rotation=True)
    assert lever == pytest.approx(expected, rel=1e-13)
    plain = heeling_lever_m(volume, heel, TAN_ALPHA, DEFAULT_DECK, G_G)
    assert plain - lever == pytest.approx(body.centroid_xi_m * math.sin(alpha)
                                          * math.sin(heel), rel=1e-3)


def test_other_deck() -> None:
    deck = BoxDeck(length_m=50.0, breadth_m=10.0)
    body = water_body(100.0, 0.0, 0.0, deck)
    assert body.depth_max_m == pytest.approx(0.2)
    tris = water_polyhedron_triangles(100.0, 0.3, 0.02, deck)
    assert np.abs(tris[..., 0]).max() <= 25.0 and np.abs(tris[..., 1]).max() <= 5.0
    assert mesh_volume_centroid(tris)[0] == pytest.approx(100.0, rel=1e-12)


# ---------------------------------------------------------------------------- continuity

def lipschitz_bound(volume: float, heel_max: float, depth_max: float) -> float:
    """Return a bound on |d lever / d phi| in m/rad."""
    # Liquid in a container: the centroid moves by (I / V) d(phi) along the surface, plus
    # the rigid rotation of a point at most B/2 + depth_max from the axis, plus G_g.
    inertia = L_D * (B / math.cos(heel_max)) ** 3 / 12.0
    return inertia / volume + B / 2 + depth_max + abs(G_G)


@pytest.mark.parametrize('tan_trim', [TAN_ALPHA, 0.0, 0.05])
@pytest.mark.parametrize('volume', [5.0, 195.1, 585.4, 3000.0])
def test_lever_continuous_in_heel(volume: float, tan_trim: float) -> None:
    heels = np.arange(-12000, 12001) * (0.005 * RAD)  # exactly symmetric, 0 in the middle
    levers = np.array([heeling_lever_m(volume, h, tan_trim, DEFAULT_DECK, G_G) for h in heels])
    depth = max(water_body(volume, h, tan_trim).depth_max_m for h in heels[::100])
    bound = lipschitz_bound(volume, 60.0 * RAD, depth)
    step = heels[1] - heels[0]
    assert np.max(np.abs(np.diff(levers))) <= bound * step
    # The lever is odd, vanishes upright and heels towards the low side.
    assert np.allclose(levers, -levers[::-1], rtol=0, atol=1e-12)
    assert levers[12000] == 0.0
    assert np.all(levers[12001:] > 0.0)


@pytest.mark.parametrize('heel_deg', [0.0, 0.5, 2.0, 10.0, 23.0, 60.0])
@pytest.mark.parametrize('tan_trim', [TAN_ALPHA, 0.0])
def test_body_continuous_in_volume(heel_deg: float, tan_trim: float) -> None:
    heel = heel_deg * RAD
    volumes = np.linspace(0.0, 6000.0, 30001)
    bodies = np.array([body_vector(water_body(v, heel, tan_trim)) for v in volumes])
    # Bounds on the derivatives with respect to V. dh/dV = 1 / (free-surface area), which
    # only falls as V grows; the corner depth rises by dV / (wetted deck area); adding dV
    # at the surface moves the centroid by at most (box diagonal) dV / V.
    jumps = np.abs(np.diff(bodies[1:], axis=0))  # skip V = 0 (the level is not C1 there)
    step = volumes[1] - volumes[0]
    surface = bodies[1:-1, 4]
    wetted = bodies[1:-1, 5]
    assert np.all(jumps[:, 0] <= step / surface * (1 + 1e-9))  # level
    assert np.all(jumps[:, 6] <= step / wetted * (1 + 1e-9))  # depth in the low corner
    diagonal = math.hypot(L_D, B)
    assert np.all(jumps[:, 1:4] <= diagonal * step / volumes[1:-1, None])  # centroid


def transitions(values: np.ndarray, func: Callable[[float], WaterBody]) -> List[float]:
    """Return the points where the wetted-wall set changes, located by bisection."""
    found = []
    keys = [func(v).touches for v in values]
    for i in range(len(values) - 1):
        if keys[i] != keys[i + 1]:
            lo, hi = float(values[i]), float(values[i + 1])
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if mid in (lo, hi):
                    break
                if func(mid).touches == keys[i]:
                    lo = mid
                else:
                    hi = mid
            found.append(lo)
    return found


def assert_on_wall_boundary(body: WaterBody, heel: float, tan_trim: float) -> None:
    """Assert that the waterline passes through the aft or the high-side end of the deck."""
    # The aft wall starts to wet when the corner depth equals the drop along the deck, the
    # high side when it equals the drop across it.
    drop_long = L_D * tan_trim
    drop_tran = B * abs(math.tan(heel)) * math.sqrt(1.0 + tan_trim ** 2)
    depth = body.depth_max_m
    assert min(abs(depth - drop_long), abs(depth - drop_tran)) <= 1e-9 * depth


@pytest.mark.parametrize('volume, tan_trim', [
    (20.0, TAN_ALPHA), (195.1, TAN_ALPHA), (585.4, TAN_ALPHA), (3000.0, TAN_ALPHA),
    (195.1, 0.0), (300.0, 0.05)])
def test_continuous_across_regime_changes_in_heel(volume: float, tan_trim: float) -> None:
    def func(heel: float) -> WaterBody:
        return water_body(volume, heel, tan_trim)

    points = transitions(np.linspace(1e-6, 80.0 * RAD, 801), func)
    assert len(points) >= 1
    for heel in points:
        below, above = func(heel), func(np.nextafter(heel, np.inf))
        assert below.touches != above.touches
        jump = np.abs(body_vector(below) - body_vector(above))
        assert np.all(jump <= 1e-9 * (1.0 + np.abs(body_vector(below))))
        assert_on_wall_boundary(below, heel, tan_trim)
        lever_jump = abs(heeling_lever_m(volume, heel, tan_trim)
                         - heeling_lever_m(volume, np.nextafter(heel, np.inf), tan_trim))
        assert lever_jump < 1e-9


@pytest.mark.parametrize('heel_deg, tan_trim', [
    (1.0, TAN_ALPHA), (2.0, TAN_ALPHA), (10.0, TAN_ALPHA), (23.0, TAN_ALPHA),
    (0.0, TAN_ALPHA), (5.0, 0.0), (10.0, 0.05)])
def test_continuous_across_regime_changes_in_volume(heel_deg: float, tan_trim: float) -> None:
    heel = heel_deg * RAD

    def func(volume: float) -> WaterBody:
        return water_body(volume, heel, tan_trim)

    points = transitions(np.geomspace(0.01, 20000.0, 801), func)
    assert len(points) >= 1
    for volume in points:
        below, above = func(volume), func(np.nextafter(volume, np.inf))
        assert below.touches != above.touches
        assert_on_wall_boundary(below, heel, tan_trim)
        jump = np.abs(body_vector(below) - body_vector(above))
        assert np.all(jump <= 1e-9 * (1.0 + np.abs(body_vector(below))))


@pytest.mark.parametrize('volume', [1.0, 195.1, 585.4, 3000.0])
@pytest.mark.parametrize('heel_deg', [0.0, 1.0, 10.0, 40.0])
def test_limits_at_zero_trim(volume: float, heel_deg: float) -> None:
    heel = heel_deg * RAD
    exact = body_vector(water_body(volume, heel, 0.0))
    for tiny in (1e-9, 1e-12):
        near = body_vector(water_body(volume, heel, tiny))
        # The centroid moves at most by (longitudinal inertia / V + L) * trim angle.
        atol = (B * L_D ** 3 / 12 / volume + L_D) * tiny + 1e-9
        assert np.allclose(near, exact, rtol=1e-6, atol=atol)
        assert heeling_lever_m(volume, heel, tiny) == pytest.approx(
            heeling_lever_m(volume, heel, 0.0), rel=1e-6, abs=1e-12)


@pytest.mark.parametrize('volume', [1.0, 195.1, 585.4, 3000.0])
@pytest.mark.parametrize('tan_trim', [0.0, TAN_ALPHA, 0.05])
def test_limits_at_zero_heel(volume: float, tan_trim: float) -> None:
    exact = body_vector(water_body(volume, 0.0, tan_trim))
    for tiny in (1e-9, -1e-9, 1e-12):
        near = body_vector(water_body(volume, tiny, tan_trim))
        # The centroid moves at most by (transverse inertia / V + B) * heel.
        atol = (L_D * B ** 3 / 12 / volume + B) * abs(tiny) + 1e-9
        assert np.allclose(near, exact, rtol=1e-6, atol=atol)
        # The lever vanishes linearly: slope = free-surface inertia / V + ...
        assert abs(heeling_lever_m(volume, tiny, tan_trim)) <= (
            L_D * B ** 3 / 12 / volume + B) * abs(tiny)


def test_lever_slope_at_zero_heel_is_free_surface_inertia() -> None:
    # Trim 0, full deck wet: d(lever)/d(phi) = i_T / V + zeta_c - G_g at phi = 0.
    volume, heel = 1000.0, 1e-7
    slope = heeling_lever_m(volume, heel, 0.0, DEFAULT_DECK, G_G) / heel
    depth = volume / (L_D * B)
    assert slope == pytest.approx(L_D * B ** 3 / 12 / volume + depth / 2 - G_G, rel=1e-5)


# -------------------------------------------------------------------------------- mesh

@pytest.mark.parametrize('volume, heel_deg, tan_trim', [
    (5.0, 10.0, TAN_ALPHA), (195.1, 10.0, TAN_ALPHA), (585.4, 2.0, TAN_ALPHA),
    (585.4, 23.0, TAN_ALPHA), (3000.0, -5.0, TAN_ALPHA), (400.0, 0.0, 0.0),
    (195.1, 0.0, TAN_ALPHA), (195.1, 10.0, 0.0), (1e5, 40.0, 0.05)])
def test_mesh_closed_and_consistent(volume: float, heel_deg: float, tan_trim: float) -> None:
    heel = heel_deg * RAD
    tris = water_polyhedron_triangles(volume, heel, tan_trim)
    body = water_body(volume, heel, tan_trim)
    mesh_v, mesh_c = mesh_volume_centroid(tris)
    assert mesh_v == pytest.approx(volume, rel=1e-9)
    assert np.allclose(mesh_c, body.centroid_m, rtol=1e-9, atol=1e-9 * L_D)
    # Watertight with consistent orientation: each directed edge has its reverse.
    edges: Dict[Tuple[Tuple[float, ...], Tuple[float, ...]], int] = {}
    for tri in tris:
        for i in range(3):
            key = (tuple(tri[i]), tuple(tri[(i + 1) % 3]))
            edges[key] = edges.get(key, 0) + 1
    for (p, q), count in edges.items():
        assert edges.get((q, p), 0) == count
    # No degenerate triangles.
    areas = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                                 axis=1)
    assert np.all(areas > 0.0)
    # Inside the box, on or below the free surface.
    n = up_vector(heel, tan_trim)
    points = tris.reshape(-1, 3)
    assert np.all(np.abs(points[:, 0]) <= L_D / 2 + 1e-12)
    assert np.all(np.abs(points[:, 1]) <= B / 2 + 1e-12)
    assert np.all(points[:, 2] >= 0.0)
    assert np.all(points @ n <= body.level_m + 1e-9)
    # The horizontal faces add up to the free-surface and wetted-deck areas.
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    unit = normals / np.linalg.norm(normals, axis=1)[:, None]
    surface = np.isclose(unit @ n, 1.0, atol=1e-9)
    floor = np.isclose(unit[:, 2], -1.0)
    assert areas[surface].sum() == pytest.approx(body.free_surface_area_m2, rel=1e-9)
    assert areas[floor].sum() == pytest.approx(body.wetted_deck_area_m2, rel=1e-9)


# ---------------------------------------------------------------------------- properties

@pytest.mark.parametrize('volume', [5.0, 195.1, 585.4, 3000.0])
@pytest.mark.parametrize('tan_trim', [0.0, TAN_ALPHA, 0.05])
def test_mirror(volume: float, tan_trim: float) -> None:
    for heel_deg in (0.01, 0.5, 2.0, 10.0, 23.0, 45.0, 89.0):
        heel = heel_deg * RAD
        stbd, port = water_body(volume, heel, tan_trim), water_body(volume, -heel, tan_trim)
        assert port.centroid_eta_m == -stbd.centroid_eta_m
        assert port.centroid_xi_m == stbd.centroid_xi_m
        assert port.centroid_zeta_m == stbd.centroid_zeta_m
        assert heeling_lever_m(volume, -heel, tan_trim) == -heeling_lever_m(
            volume, heel, tan_trim)
        swap = {'stbd': 'port', 'port': 'stbd'}
        assert set(port.touches) == {swap.get(w, w) for w in stbd.touches}


@settings(max_examples=400, deadline=None)
@given(volume=st.floats(min_value=1e-6, max_value=2000.0),
       heel_deg=st.floats(min_value=-80.0, max_value=80.0),
       tan_trim=st.floats(min_value=0.0, max_value=0.05))
def test_properties(volume: float, heel_deg: float, tan_trim: float) -> None:
    heel = heel_deg * RAD
    body = water_body(volume, heel, tan_trim)
    values = body_vector(body)
    assert np.all(np.isfinite(values))
    assert abs(body.centroid_xi_m) <= L_D / 2
    assert abs(body.centroid_eta_m) <= B / 2
    assert 0.0 < body.centroid_zeta_m <= body.depth_max_m
    assert body.free_surface_area_m2 > 0.0
    assert body.free_surface_area_m2 >= body.wetted_deck_area_m2 > 0.0
    assert 'fwd' in body.touches
    lever = heeling_lever_m(volume, heel, tan_trim, DEFAULT_DECK, G_G)
    assert math.isfinite(lever)
    assert heeling_lever_m(volume, -heel, tan_trim, DEFAULT_DECK, G_G) == -lever
    if heel != 0.0:
        assert math.copysign(1.0, lever) == math.copysign(1.0, heel)
    tris = water_polyhedron_triangles(volume, heel, tan_trim)
    mesh_v, mesh_c = mesh_volume_centroid(tris)
    assert mesh_v == pytest.approx(volume, rel=1e-9)
    assert np.allclose(mesh_c, body.centroid_m, rtol=0.0, atol=1e-6)


def test_default_trim() -> None:
    assert DEFAULT_TAN_TRIM == pytest.approx(0.00634, abs=1e-5)
    assert heeling_lever_m(100.0, 0.2) == heeling_lever_m(100.0, 0.2, TAN_ALPHA,
                                                          DEFAULT_DECK, G_G)
