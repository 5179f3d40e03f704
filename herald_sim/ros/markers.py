"""
3-D markers of the ship for Foxglove's 3D panel: hull, deckhouse, deck water, sea, track.

``ShipMarkers.fill`` builds a visualization_msgs/MarkerArray from the simulator's state
with the geometry of ``herald_sim.display`` (sizes in m, colours set, unit quaternions).
The hull and the water are drawn in ``base_link`` (frame-locked, so they heel and turn
with the ship's transform); the sea surface (the waterline, OG below G) and the track
are drawn in ``odom``.  No node is needed, so bags can be written offline too.
"""

import math
from typing import List, Sequence

from geometry_msgs.msg import Point
from herald_sim.display.scene import hull_blocks, water_triangles
from herald_sim.model.dynamics import MW, PHI, X0, Y0
from herald_sim.model.particulars import ShipParticulars
from herald_sim.ros import frames
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

TRACK_SPACING_M = 5.0
"""A track point is added each time the ship has moved this far."""
MAX_TRACK_POINTS = 5000
LINE_WIDTH_M = 2.0
SEA_SIZE_M = 4000.0
HULL, DECKHOUSE, WATER, SEA, TRACK = range(5)


def _color(r: float, g: float, b: float, a: float) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _marker(marker_id: int, namespace: str, kind: int, frame: str, color: ColorRGBA,
            frame_locked: bool) -> Marker:
    marker = Marker()
    marker.header.frame_id = frame
    marker.ns = namespace
    marker.id = marker_id
    marker.type = kind
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = 1.0
    marker.color = color
    marker.frame_locked = frame_locked
    return marker


class ShipMarkers:
    """The ship's markers, allocated once and refilled by ``fill``."""

    def __init__(self, ship: ShipParticulars, odom_frame: str = 'odom',
                 base_frame: str = 'base_link') -> None:
        self.ship = ship
        hull = _marker(HULL, 'hull', Marker.CUBE, base_frame, _color(0.85, 0.85, 0.82, 1.0),
                       True)
        house = _marker(DECKHOUSE, 'hull', Marker.CUBE, base_frame,
                        _color(0.2, 0.3, 0.55, 1.0), True)
        for marker, block in zip((hull, house), hull_blocks(ship)):
            marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = \
                block.center_m
            marker.scale.x, marker.scale.y, marker.scale.z = block.size_m
        self.water = _marker(WATER, 'deck water', Marker.TRIANGLE_LIST, base_frame,
                             _color(0.1, 0.45, 0.95, 0.85), True)
        self.sea = _marker(SEA, 'sea', Marker.CUBE, odom_frame, _color(0.1, 0.3, 0.45, 0.35),
                           False)
        self.sea.scale.x = self.sea.scale.y = SEA_SIZE_M
        self.sea.scale.z = 0.05
        self.sea.pose.position.z = -ship.og_m
        self.track = _marker(TRACK, 'track', Marker.LINE_STRIP, odom_frame,
                             _color(1.0, 0.55, 0.1, 1.0), False)
        self.track.scale.x = LINE_WIDTH_M
        self.array = MarkerArray(markers=[hull, house, self.water, self.sea, self.track])
        self._track_points: List[Point] = []

    def fill(self, state: Sequence[float], stamp) -> MarkerArray:
        """Fill the markers for a model state at ``stamp`` (builtin_interfaces/Time)."""
        for marker in self.array.markers:
            marker.header.stamp = stamp
        triangles = water_triangles(self.ship, state[MW], state[PHI])
        self.water.action = Marker.ADD if len(triangles) else Marker.DELETE
        self.water.points = [Point(x=float(x), y=float(y), z=float(z))
                             for x, y, z in triangles.reshape(-1, 3)]
        east, north, _ = frames.enu_position(state[X0], state[Y0])
        self.sea.pose.position.x, self.sea.pose.position.y = east, north
        points = self._track_points
        if not points or math.hypot(east - points[-1].x, north - points[-1].y) >= TRACK_SPACING_M:
            points.append(Point(x=east, y=north, z=-self.ship.og_m))
            del points[:-MAX_TRACK_POINTS]
        current = Point(x=east, y=north, z=-self.ship.og_m)
        self.track.points = points + [current]
        return self.array
