"""
Unit conversions used at the edges of the model (config files, reports).

The model itself works in SI units only; knots, degrees and tonnes appear only
where a user reads or writes them.
"""

import math

KNOT_M_S = 1852.0 / 3600.0
"""One knot in m/s."""

TONNE_KG = 1000.0
"""One tonne in kg."""

DEGREE_RAD = math.pi / 180.0
"""One degree in rad; ``x * DEGREE_RAD`` equals ``math.radians(x)`` to the bit."""


def knots_to_m_s(speed_kn: float) -> float:
    """Convert a speed in knots to m/s."""
    return speed_kn * KNOT_M_S


def m_s_to_knots(speed_m_s: float) -> float:
    """Convert a speed in m/s to knots."""
    return speed_m_s / KNOT_M_S


def deg_to_rad(angle_deg: float) -> float:
    """Convert an angle in degrees to radians."""
    return math.radians(angle_deg)


def rad_to_deg(angle_rad: float) -> float:
    """Convert an angle in radians to degrees."""
    return math.degrees(angle_rad)
