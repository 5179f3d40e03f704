"""
Exact quasi-static water body on a flat, walled car deck (the ``box`` water option).

This is the exact alternative to the wedge formulas, eqs. (15) and (16) of Hua (1996),
described in MODEL.md section 3.6. Those formulas assume that the water is a wedge in the
low forward corner of G deck. Here the water is the part of the real deck rectangle that
lies below a flat horizontal surface, whatever shape that part has.

Geometry
--------
Deck-fixed coordinates (xi, eta, zeta), in metres:

* xi is longitudinal, positive forward. The deck spans xi in [-L_D/2, +L_D/2]. It is
  centred on the ship's mass centre G, which lies amidships (x_G = 0).
* eta is transverse, positive to starboard. The deck spans eta in [-B/2, +B/2].
* zeta is the height above the flat deck plane, positive up.

As a numeric (x, y, z) triple this frame is left-handed: forward, starboard, up.
The deck has walls of unlimited height at all four edges. There is no deckhead, so no
water spills. The defaults are L_D = 113.0 m and B = 22.7 m.

Attitude
--------
The ship is trimmed by the head with tan(alpha) = ``tan_trim`` >= 0 (bow down; the default
is 0.8 / 126.1). Heel phi (rad, positive with the starboard side down) is a rotation about
the *horizontal* longitudinal axis, applied after the trim. The model's x axis is horizontal
(MODEL.md section 1.1). The unit vector "up" expressed in deck coordinates is therefore::

    n = (-sin(alpha) cos(phi), -sin(phi), cos(alpha) cos(phi)).

The water is {p in deck box : n . p <= h}. The level h is chosen so that the body holds the
requested volume V. Above a deck point, the water depth is linear in (xi, eta)::

    depth(xi, eta) = max(0, h / n_3 + tan(alpha) xi + tan(phi) / cos(alpha) eta).

So the water is deeper forward and on the low side. A wedge in the low forward corner has
side height c = a tan(phi) / cos(alpha) and length b = a tan(phi) / sin(alpha), where a is
its width on the deck. Eq. (15)'s c = a tan(phi) and b = a tan(phi) / tan(alpha) are the
same to O(alpha^2).

Method
------
All results are exact, in closed form. Measure each corner-based coordinate from the low
forward corner and scale it by the deck size, so that u, v lie in [0, 1] x [0, 1]. The
depth is then D - s u - t v. Here D is the depth in the low forward corner, and
s <= t are the two depth drops across the deck: L_D tan(alpha) along it and
B tan(phi) / cos(alpha) across it. The volume per unit deck area is a piecewise
polynomial g(D) with four regimes:

1. ``D <= s``: a tetrahedron in the low corner, g = D^3 / (6 s t).
2. ``s <= D <= t``: a prism-like body against the steep wall, spanning the gentle
   direction, g = (D^2 - D s + s^2 / 3) / (2 t).
3. ``t <= D <= s + t``: the whole deck is wet except a dry tetrahedron in the high corner.
4. ``D >= s + t``: the whole deck is wet, g = D - (s + t) / 2.

g is inverted in closed form in regimes 1, 2 and 4. Regime 3 is a cubic; it is solved by
Newton's method, which converges monotonically here (the function is convex with slope in
[-1, -1/2]). The first moments come from the same closed-form pieces. The formulas never
divide by a vanishing drop, so heel exactly 0 and/or trim exactly 0 are handled exactly and
continuously (s = 0 just removes regimes 1 and 3). The free-surface area is dV/dh, which
is the wetted deck area divided by n_3. The solver is compiled (``kernel.box_body``, with
the lever in ``kernel.box_lever``), so that the equations of motion use this very code.

Lever
-----
:func:`heeling_lever_m` uses the convention of eq. (16)::

    lever = eta_c cos(phi) + (zeta_c - G_g) sin(phi),   K_w = rho g V lever.

It is in metres and positive when it heels the ship to starboard. As in eq. (16), the trim
is ignored in this rotation. The ``-xi_c sin(alpha)`` drop of the centroid, which comes from
the trim, is left out unless ``include_trim_in_rotation=True``. For the tetrahedron of
eq. (15) (eta_c = B/2 - a/4, zeta_c = c/4 with c = a tan(phi)), the lever is exactly
cos(phi) [B/2 - (a/4)(1 - tan^2 phi) - G_g tan phi].
"""

from dataclasses import dataclass
import math
from typing import Tuple

from herald_sim.model import kernel


__all__ = [
    'BoxDeck',
    'DEFAULT_DECK',
    'DEFAULT_G_G_M',
    'DEFAULT_TAN_TRIM',
    'WALLS',
    'WaterBody',
    'heeling_lever_m',
    'water_body',
]

DEFAULT_TAN_TRIM: float = 0.8 / 126.1
"""Default trim by the head, tan(alpha) = 0.8 m / 126.1 m (MODEL.md Table 1)."""

DEFAULT_G_G_M: float = -1.11
"""Reference G_g of eq. (16): minus the G-deck freeboard, in m (MODEL.md section 3.6)."""

WALLS: Tuple[str, str, str, str] = ('fwd', 'aft', 'stbd', 'port')
"""Names of the deck walls, in the order in which :attr:`WaterBody.touches` lists them."""

_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class BoxDeck:
    """Flat rectangular car deck with walls of unlimited height on all four edges."""

    length_m: float = 113.0
    breadth_m: float = 22.7

    def __post_init__(self) -> None:
        """Check that both dimensions are positive and finite, and store them as floats."""
        for name in ('length_m', 'breadth_m'):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f'BoxDeck.{name} must be a number, got {value!r}') from None
            if not math.isfinite(number) or number <= 0.0:
                raise ValueError(f'BoxDeck.{name} must be positive and finite, got {value!r}')
            object.__setattr__(self, name, number)

    @property
    def area_m2(self) -> float:
        """Return the deck area L_D * B in m^2."""
        return self.length_m * self.breadth_m


DEFAULT_DECK = BoxDeck()
"""G deck of the Herald, 113.0 m x 22.7 m (MODEL.md Table 1)."""


@dataclass(frozen=True)
class WaterBody:
    """
    Quasi-static water body on the deck, in deck coordinates (see the module docstring).

    ``level_m`` is h in {n . p <= h}. It is the height of the free surface above the deck
    centre (xi = eta = zeta = 0), measured along the true vertical; it is negative while
    the water does not reach the deck centre. ``depth_max_m`` is the depth of water in
    the lowest deck corner (the lowest edge or the whole deck when a drop is zero).
    ``free_surface_area_m2`` is the true area of the horizontal free surface, which is
    dV/dh. ``wetted_deck_area_m2`` is the deck area under water. ``touches`` names
    the walls that the water wets over a finite area, in the order of :data:`WALLS`.
    For zero volume the centroid is the lowest point of the deck (the limit as V -> 0),
    both areas are 0 and ``touches`` is empty.
    """

    volume_m3: float
    level_m: float
    centroid_xi_m: float
    centroid_eta_m: float
    centroid_zeta_m: float
    free_surface_area_m2: float
    wetted_deck_area_m2: float
    depth_max_m: float
    touches: Tuple[str, ...]

    @property
    def centroid_m(self) -> Tuple[float, float, float]:
        """Return the centroid (xi, eta, zeta) in m."""
        return (self.centroid_xi_m, self.centroid_eta_m, self.centroid_zeta_m)

    @property
    def spans_breadth(self) -> bool:
        """Return True if the water wets both side walls."""
        return 'stbd' in self.touches and 'port' in self.touches

    @property
    def spans_length(self) -> bool:
        """Return True if the water wets both the forward and the aft wall."""
        return 'fwd' in self.touches and 'aft' in self.touches


def _check_inputs(volume_m3: float, heel_rad: float, tan_trim: float) -> None:
    """Raise ValueError unless the volume, heel and trim are admissible."""
    if not math.isfinite(volume_m3) or volume_m3 < 0.0:
        raise ValueError(f'volume_m3 must be finite and >= 0, got {volume_m3!r}')
    if not math.isfinite(heel_rad) or abs(heel_rad) >= _HALF_PI:
        raise ValueError(f'heel_rad must be finite with |heel| < pi/2 (90 deg), got {heel_rad!r}')
    if not math.isfinite(tan_trim) or tan_trim < 0.0:
        raise ValueError(f'tan_trim must be finite and >= 0 (trim by the head), got {tan_trim!r}')


def _touches(depth: float, drop_long: float, drop_tran: float, heel_rad: float) -> Tuple[str, ...]:
    """Return the walls wetted over a finite area, in the order of WALLS."""
    if depth <= 0.0:
        return ()
    low_side, high_side = ('port', 'stbd') if heel_rad < 0.0 else ('stbd', 'port')
    wetted = {'fwd', low_side}
    if depth > drop_long:
        wetted.add('aft')
    if depth > drop_tran:
        wetted.add(high_side)
    return tuple(w for w in WALLS if w in wetted)


def water_body(
    volume_m3: float,
    heel_rad: float,
    tan_trim: float = DEFAULT_TAN_TRIM,
    deck: BoxDeck = DEFAULT_DECK,
) -> WaterBody:
    """
    Compute the quasi-static water body of a given volume on the heeled, trimmed deck.

    :param volume_m3: water volume V >= 0 in m^3.
    :param heel_rad: heel phi in rad, positive with the starboard side down, |phi| < pi/2.
    :param tan_trim: tan(alpha) >= 0 of the trim by the head.
    :param deck: deck dimensions.
    :returns: the water body, in deck coordinates.
    :raises ValueError: for a non-finite or negative volume, |heel| >= 90 deg or a
        negative or non-finite trim.
    """
    volume_m3, heel_rad, tan_trim = float(volume_m3), float(heel_rad), float(tan_trim)
    _check_inputs(volume_m3, heel_rad, tan_trim)
    length, breadth = deck.length_m, deck.breadth_m
    depth, mid, xi_c, eta_c, zeta_c, wet, n3, drop_long, drop_tran = kernel.box_body(
        volume_m3, heel_rad, tan_trim, length, breadth)
    wetted_area = wet * length * breadth
    return WaterBody(
        volume_m3=volume_m3,
        level_m=mid * n3,
        centroid_xi_m=xi_c,
        centroid_eta_m=eta_c,
        centroid_zeta_m=zeta_c,
        free_surface_area_m2=wetted_area / n3,
        wetted_deck_area_m2=wetted_area,
        depth_max_m=depth,
        touches=_touches(depth, drop_long, drop_tran, heel_rad),
    )


def heeling_lever_m(
    volume_m3: float,
    heel_rad: float,
    tan_trim: float = DEFAULT_TAN_TRIM,
    deck: BoxDeck = DEFAULT_DECK,
    g_g_m: float = DEFAULT_G_G_M,
    *,
    include_trim_in_rotation: bool = False,
) -> float:
    """
    Return the heeling lever of the deck water in m, with the convention of eq. (16).

    lever = eta_c cos(phi) + (zeta_c - G_g) sin(phi), positive when it heels the ship to
    starboard. The heeling moment is K_w = rho g V lever. The lever is odd in phi. It is 0
    at phi = 0, and it is 0 when V = 0. As in eq. (16), the trim is ignored in the
    rotation. With ``include_trim_in_rotation=True``, zeta_c is replaced by its exact
    height zeta_c cos(alpha) - xi_c sin(alpha) in the trimmed, unheeled frame.

    :param volume_m3: water volume V >= 0 in m^3.
    :param heel_rad: heel phi in rad, positive with the starboard side down, |phi| < pi/2.
    :param tan_trim: tan(alpha) >= 0 of the trim by the head.
    :param deck: deck dimensions.
    :param g_g_m: G_g of eq. (16) in m (reference -1.11 m, MODEL.md section 3.6).
    :param include_trim_in_rotation: include the trim in the rotation of the centroid.
    :raises ValueError: for inadmissible inputs, as :func:`water_body`, or a non-finite
        g_g_m.
    """
    volume_m3, heel_rad, tan_trim = float(volume_m3), float(heel_rad), float(tan_trim)
    _check_inputs(volume_m3, heel_rad, tan_trim)
    if not math.isfinite(g_g_m):
        raise ValueError(f'g_g_m must be finite, got {g_g_m!r}')
    return float(kernel.box_lever(volume_m3, heel_rad, tan_trim, deck.length_m,
                                  deck.breadth_m, float(g_g_m), include_trim_in_rotation))
