"""The 3-D markers: each message complete on its own, the scene at a low rate, small."""

import math
import re

from geometry_msgs.msg import Point
from herald_sim.config import load_scenario
from herald_sim.display.scene import deck_height_above_g_m, mesh_volume_m3
from herald_sim.model.dynamics import MW, PHI, U, V, X0, Y0
from herald_sim.model.simulation import Simulator
from herald_sim.ros.markers import (
    MAX_SCENE_TRACK_POINTS, SCENE_PERIOD_S, ShipMarkers, status_text, thinned)
from herald_sim.ros.messages import stamp
from herald_sim.runtime.timeline import NANOSECONDS
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import MarkerArray

SCENARIO = load_scenario('accident1987')
ORIGIN_NS = 541967040 * NANOSECONDS  # 1987-03-06T18:24:00Z
MARKER_DT_S = 0.1


def marker_ticks(seconds: float):
    """Yield (time_s, state) of accident1987 at the marker ticks (10 Hz) up to ``seconds``."""
    sim = Simulator(SCENARIO, 0.02)
    while sim.time_s <= seconds + 1e-9 and not sim.finished():
        yield sim.time_s, sim.state
        for _ in range(5):
            sim.step()


def copy(array: MarkerArray):
    """Return (a copy of the message, its size in bytes)."""
    data = serialize_message(array)
    return deserialize_message(data, MarkerArray), len(data)


def run_markers(seconds: float, origin_ns: int = 0):
    """Return [(time_s, state, markers, markers bytes, (scene, bytes) or None)]."""
    markers = ShipMarkers(SCENARIO.config)
    out = []
    for time_s, state in marker_ticks(seconds):
        stamp_ns = origin_ns + round(time_s * NANOSECONDS)
        array, size = copy(markers.fill(state, time_s, stamp_ns, stamp(stamp_ns)))
        scene = markers.scene(time_s, stamp(stamp_ns))
        out.append((time_s, state, array, size, None if scene is None else copy(scene)))
    return out


@pytest.fixture(scope='module')
def run():
    """Return the markers of the first 60 s of accident1987."""
    return run_markers(60.0)


def test_the_scene_comes_every_period_from_the_start(run):
    """A scene at 0, 10, 20 ... s, at the first marker tick of each period, and not between."""
    times = [time_s for time_s, _, _, _, scene in run if scene is not None]
    assert times == pytest.approx([k * SCENE_PERIOD_S for k in range(len(times))], abs=1e-6)
    assert len(times) == 7


def test_every_scene_holds_the_whole_ship_sea_and_track(run):
    """Each scene alone draws the ship, the sea, the grid and the track to the ship."""
    for _, state, _, _, scene in run:
        if scene is None:
            continue
        array, _ = scene
        by_ns = {}
        for marker in array.markers:
            by_ns.setdefault(marker.ns, []).append(marker)
        assert {'ship', 'sea', 'sea grid', 'track'} <= set(by_ns)
        assert all(len(m.points) > 0 and len(m.points) % 3 == 0 for m in by_ns['ship'])
        track = by_ns['track'][0].points
        assert 2 <= len(track) <= MAX_SCENE_TRACK_POINTS
        assert (track[-1].x, track[-1].y) == (state[Y0], state[X0])  # ENU of the ship


def test_every_markers_message_holds_the_water_and_the_text(run):
    """Each markers message: the deck water of the state (its volume) and the text line."""
    deck = (0.0, 0.0, deck_height_above_g_m(SCENARIO.config.ship))
    density = SCENARIO.config.ship.water_density_kg_m3
    wet = 0
    for time_s, state, array, _, _ in run:
        water, text = array.markers
        if state[MW] > 0.0:
            triangles = np.array([[p.x, p.y, p.z] for p in water.points]).reshape(-1, 3, 3)
            assert mesh_volume_m3(triangles, deck) == pytest.approx(state[MW] / density,
                                                                    rel=1e-6)
            wet += 1
        else:
            assert water.action == water.DELETE and not water.points
        numbers = [float(x) for x in re.findall(r'-?\d+(?:\.\d+)?', text.text)]
        assert numbers[0] == pytest.approx(time_s, abs=0.05)
        assert numbers[1] == pytest.approx(abs(math.degrees(state[PHI])), abs=0.05)
        assert numbers[2] == pytest.approx(state[MW] / 1000.0, abs=0.5)
        assert numbers[3] == pytest.approx(math.hypot(state[U], state[V]) / 0.514444, abs=0.05)
    assert wet > 100


def test_the_text_shows_the_clock_of_a_dated_origin():
    """With the accident's origin the text starts with its UTC clock: 18:26:30 at 150 s."""
    text = status_text(150.0, ORIGIN_NS, math.radians(-36.5), 470e3, 7.46)
    assert re.match(r'18:26:30 UTC \| t 150\.0 s \| heel 36\.5° port', text)
    assert not re.match(r'\d\d:', status_text(150.0, 0, 0.1, 0.0, 1.0))


def test_markers_are_a_function_of_the_ticks_only():
    """Two runs of the same ticks give the same bytes (live and offline bags agree)."""
    first, second = run_markers(12.0), run_markers(12.0)
    assert [m for _, _, m, _, _ in first] == [m for _, _, m, _, _ in second]
    assert [s and s[0] for *_, s in first] == [s and s[0] for *_, s in second]


def test_markers_are_small_and_the_scene_rare(run):
    """Under 1.2 kB per markers message; the scene under 2 kB per second of sim time."""
    assert max(size for _, _, _, size, _ in run) < 1200
    scene_bytes = sum(s[1] for *_, s in run if s is not None)
    assert scene_bytes / run[-1][0] < 2000


def test_thinned_keeps_the_ends_and_at_most_the_limit():
    """Thinning keeps the first and the last point, evenly spaced, at most ``most``."""
    track = [Point(x=float(i)) for i in range(1001)]
    kept = thinned(track, 250)
    assert len(kept) <= 250 and kept[0] is track[0] and kept[-1] is track[-1]
    assert thinned(track[:10], 250) == track[:10]
