"""
Restoring arm GZ(phi) and point of action Z_h(phi) of the hull lateral force.

GZ: Hua's intact curve, 'linear with GM = 1.7 m up to about 30 deg, then decreasing
to zero at 57 deg' (MODEL.md §3.5), in two odd-in-phi readings.  Z_h: eq. (14).
"""

import math

SMOOTH_KNEE_RAD = math.radians(25.0)
LINEAR_KNEE_RAD = math.radians(30.0)
VANISHING_ANGLE_RAD = math.radians(57.0)


def gz_m(heel_rad: float, gm_m: float, curve: str) -> float:
    """
    Return the righting arm GZ in metres (odd in heel).

    'smooth' (C1): GM*a up to 25 deg, then the parabola GM(a25 + x) - c x^2 that
    peaks at 34 deg and vanishes at 57 deg.  'linear': GM*a up to 30 deg, then a
    straight line to zero at 57 deg (and negative beyond).
    """
    a = abs(heel_rad)
    if curve == 'smooth':
        if a <= SMOOTH_KNEE_RAD:
            arm = gm_m * a
        else:
            span = VANISHING_ANGLE_RAD - SMOOTH_KNEE_RAD
            c = gm_m * (SMOOTH_KNEE_RAD + span) / span ** 2
            x = a - SMOOTH_KNEE_RAD
            arm = gm_m * (SMOOTH_KNEE_RAD + x) - c * x * x
    else:
        if a <= LINEAR_KNEE_RAD:
            arm = gm_m * a
        else:
            peak = gm_m * LINEAR_KNEE_RAD
            arm = peak * (VANISHING_ANGLE_RAD - a) / (VANISHING_ANGLE_RAD - LINEAR_KNEE_RAD)
    return math.copysign(arm, heel_rad)


def lateral_force_depth_m(heel_rad: float, og_m: float, draught_m: float,
                          breadth_m: float, hh_over_de: float) -> float:
    """
    Return Z_h, the depth below G of the hull lateral force, eq. (14).

    Z_h = OG cos|phi| + (H_h/d_e) d_e(phi) with d_e = d cos|phi| + (B/2) sin|phi|,
    the draught of the heeled section's bilge corner.
    """
    c = math.cos(heel_rad)
    s = abs(math.sin(heel_rad))
    return og_m * c + hh_over_de * (draught_m * c + 0.5 * breadth_m * s)
