"""
The deck water as a closed triangle mesh, for display (the 3-D markers of the bags).

The body is the exact box-deck solution of ``herald_sim.model.box_deck`` (its level
from ``water_body``); here it is only clipped into polygons and triangulated, in the
deck coordinates of that module (xi forward, eta starboard, zeta up).
"""

import math
from typing import Tuple

from herald_sim.model.box_deck import BoxDeck, DEFAULT_DECK, DEFAULT_TAN_TRIM, water_body
import numpy as np


def _wet_polygon(
    mid: float, tan_trim: float, q: float, length: float, breadth: float
) -> Tuple[np.ndarray, np.ndarray]:
    """
    Clip the deck rectangle to the wet half-plane (depth >= 0).

    Return the vertices (K, 2), counter-clockwise in the numeric (xi, eta) plane, and the
    depth at each vertex. The depth is exactly 0 at points on the waterline.
    """
    hl, hb = 0.5 * length, 0.5 * breadth
    corners = ((-hl, -hb), (hl, -hb), (hl, hb), (-hl, hb))
    depths = [mid + tan_trim * x + q * y for x, y in corners]
    points = []
    values = []
    for i in range(4):
        (x0, y0), d0 = corners[i], depths[i]
        (x1, y1), d1 = corners[(i + 1) % 4], depths[(i + 1) % 4]
        if d0 >= 0.0:
            points.append((x0, y0))
            values.append(max(d0, 0.0))
        if (d0 > 0.0 > d1) or (d0 < 0.0 < d1):
            w = d0 / (d0 - d1)
            points.append((x0 + w * (x1 - x0), y0 + w * (y1 - y0)))
            values.append(0.0)
    # Remove consecutive duplicates (the waterline through a corner).
    kept_p = []
    kept_v = []
    for k, (pt, val) in enumerate(zip(points, values)):
        nxt = points[(k + 1) % len(points)]
        if len(points) > 1 and pt == nxt:
            continue
        kept_p.append(pt)
        kept_v.append(val)
    return np.asarray(kept_p, dtype=float).reshape(-1, 2), np.asarray(kept_v, dtype=float)


def water_polyhedron_triangles(
    volume_m3: float,
    heel_rad: float,
    tan_trim: float = DEFAULT_TAN_TRIM,
    deck: BoxDeck = DEFAULT_DECK,
    floor: bool = True,
) -> np.ndarray:
    """
    Return a closed triangle mesh of the water body in deck coordinates, shape (N, 3, 3).

    Each triangle holds three vertices (xi, eta, zeta) in m. The faces are the wetted
    deck, the free surface and the wetted parts of the walls. The vertices are ordered
    counter-clockwise as seen from outside when the numeric triple is read as a
    right-handed (x, y, z). The divergence-theorem volume,
    sum(a . (b x c)) / 6, is then +V. The deck frame (forward, starboard, up) is
    physically left-handed. To display the mesh in a right-handed frame such as ROS FLU,
    map (xi, eta, zeta) -> (xi, -eta, zeta) and reverse the vertex order of each
    triangle. For V = 0 the result has shape (0, 3, 3). Without ``floor`` the wetted
    deck is left out (it lies on the deck, which a drawing shows anyway): the mesh is then
    open there, and its divergence-theorem volume about a point of the deck plane is
    still +V.

    :raises ValueError: for inadmissible inputs, as ``box_deck.water_body``.
    """
    body = water_body(volume_m3, heel_rad, tan_trim, deck)  # validates the inputs
    if body.volume_m3 == 0.0:
        return np.zeros((0, 3, 3))
    length, breadth = deck.length_m, deck.breadth_m
    sec_alpha = math.sqrt(1.0 + tan_trim * tan_trim)
    mid = body.level_m * sec_alpha / math.cos(heel_rad)  # the depth over the deck centre
    q = math.tan(heel_rad) * sec_alpha
    poly, depth = _wet_polygon(mid, tan_trim, q, length, breadth)
    count = len(poly)
    bottom = np.column_stack([poly, np.zeros(count)])
    top = np.column_stack([poly, depth])
    triangles = []
    for i in range(1, count - 1):
        if floor:
            triangles.append((bottom[0], bottom[i + 1], bottom[i]))
        triangles.append((top[0], top[i], top[i + 1]))
    for i in range(count):
        j = (i + 1) % count
        if depth[i] > 0.0 and depth[j] > 0.0:
            triangles.append((bottom[i], bottom[j], top[j]))
            triangles.append((bottom[i], top[j], top[i]))
        elif depth[j] > 0.0:
            triangles.append((bottom[i], bottom[j], top[j]))
        elif depth[i] > 0.0:
            triangles.append((bottom[i], bottom[j], top[i]))
    return np.asarray(triangles, dtype=float).reshape(-1, 3, 3)
