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
is the wetted deck area divided by n_3.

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
_NEWTON_MAX_ITER = 50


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


def _solve(
    volume_m3: float, heel_rad: float, tan_trim: float, length: float, breadth: float
) -> Tuple[float, float, float, float, float, float, float, float, float]:
    """
    Solve the water body for validated inputs.

    Return (D, H, xi_c, eta_c, zeta_c, wet_fraction, n3, drop_long, drop_tran). Here D
    is the depth in the low forward corner, H = h / n3 is the depth the free surface would
    have over the deck centre (negative if the centre is dry) and wet_fraction is the
    wetted fraction of the deck area.
    """
    sec_alpha = math.sqrt(1.0 + tan_trim * tan_trim)
    q = math.tan(heel_rad) * sec_alpha  # d(depth)/d(eta)
    n3 = math.cos(heel_rad) / sec_alpha
    drop_long = tan_trim * length
    drop_tran = abs(q) * breadth
    if drop_long <= drop_tran:
        s, t, u_is_long = drop_long, drop_tran, True
    else:
        s, t, u_is_long = drop_tran, drop_long, False
    g = volume_m3 / (length * breadth)  # mean depth over the deck

    if g <= 0.0:
        # Empty: the centroid is the lowest deck point (limit of V -> 0).
        xi_c = 0.5 * length if drop_long > 0.0 else 0.0
        eta_c = math.copysign(0.5 * breadth, q) if q != 0.0 else 0.0
        return (0.0, -0.5 * (s + t), xi_c, eta_c, 0.0, 0.0, n3, drop_long, drop_tran)

    # m0 = g; mu, mv: first moments of the depth in u and v; mz: integral of depth^2 / 2.
    if t <= 0.0:
        depth = g
        m0 = g
        mu = mv = 0.5 * g
        mz = 0.5 * g * g
        wet = 1.0
    elif g <= s * s / (6.0 * t):
        # Regime 1: tetrahedron in the low corner (only possible for s > 0).
        depth = (6.0 * s * t * g) ** (1.0 / 3.0)
        m0 = depth * depth * depth / (6.0 * s * t)
        mu = m0 * depth / (4.0 * s)
        mv = m0 * depth / (4.0 * t)
        mz = m0 * depth * 0.25
        wet = depth * depth / (2.0 * s * t)
    elif g <= (t * t - t * s + s * s / 3.0) / (2.0 * t):
        # Regime 2: spans the gentle (u) direction, against the steep (v = 0) wall only.
        depth = 0.5 * s + math.sqrt(max(2.0 * t * g - s * s / 12.0, 0.0))
        depth = min(max(depth, s), t)
        d2 = depth * depth
        m0 = (d2 - depth * s + s * s / 3.0) / (2.0 * t)
        mu = (0.5 * d2 - 2.0 * depth * s / 3.0 + 0.25 * s * s) / (2.0 * t)
        cube = d2 * depth - 1.5 * d2 * s + depth * s * s - 0.25 * s * s * s
        mv = cube / (6.0 * t * t)
        mz = cube / (6.0 * t)
        wet = (depth - 0.5 * s) / t
    elif s > 0.0 and g < 0.5 * (s + t):
        # Regime 3: all wet except a tetrahedron of depth deficit e in the high corner.
        # Solve e^3 / (6 s t) - e + k = 0 on [0, s]; convex, slope in [-1, -1/2].
        k = 0.5 * (s + t) - g
        st6 = 6.0 * s * t
        e = k
        for _ in range(_NEWTON_MAX_ITER):
            f = e * e * e / st6 - e + k
            step = f / (1.0 - 3.0 * e * e / st6)
            e += step
            if step <= 1e-15 * s:
                break
        e = min(max(e, 0.0), s)
        depth = s + t - e
        dry = e * e * e / st6
        mean = depth - 0.5 * (s + t)
        m0 = mean + dry
        mu = 0.5 * depth - s / 3.0 - 0.25 * t + dry * (1.0 - e / (4.0 * s))
        mv = 0.5 * depth - 0.25 * s - t / 3.0 + dry * (1.0 - e / (4.0 * t))
        mz = 0.5 * (mean * mean + (s * s + t * t) / 12.0) - dry * e * 0.25
        wet = 1.0 - e * e / (2.0 * s * t)
    else:
        # Regime 4: the whole deck is wet.
        depth = g + 0.5 * (s + t)
        m0 = g
        mu = 0.5 * depth - s / 3.0 - 0.25 * t
        mv = 0.5 * depth - 0.25 * s - t / 3.0
        mz = 0.5 * (g * g + (s * s + t * t) / 12.0)
        wet = 1.0

    if u_is_long:
        frac_aft, frac_side = mu / m0, mv / m0
    else:
        frac_aft, frac_side = mv / m0, mu / m0
    xi_c = length * (0.5 - frac_aft) if drop_long > 0.0 else 0.0
    eta_c = math.copysign(breadth * (0.5 - frac_side), q) if q != 0.0 else 0.0
    zeta_c = mz / m0
    return (depth, depth - 0.5 * (s + t), xi_c, eta_c, zeta_c, wet, n3, drop_long, drop_tran)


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
    depth, mid, xi_c, eta_c, zeta_c, wet, n3, drop_long, drop_tran = _solve(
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
    if volume_m3 == 0.0 or heel_rad == 0.0:
        return 0.0
    _, _, xi_c, eta_c, zeta_c, _, _, _, _ = _solve(
        volume_m3, heel_rad, tan_trim, deck.length_m, deck.breadth_m)
    if include_trim_in_rotation:
        sec_alpha = math.sqrt(1.0 + tan_trim * tan_trim)
        zeta_c = (zeta_c - xi_c * tan_trim) / sec_alpha
    return eta_c * math.cos(heel_rad) + (zeta_c - g_g_m) * math.sin(heel_rad)
