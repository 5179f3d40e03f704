"""
Restoring arm GZ(phi) and point of action Z_h(phi) of the hull lateral force.

GZ: Hua's intact curve, 'linear with GM = 1.7 m up to about 30 deg, then decreasing
to zero at 57 deg' (MODEL.md §3.5), in two odd-in-phi readings.  Z_h: eq. (14).
The formulas are compiled in ``kernel`` (``gz_arm``, ``force_depth``), which the
equations of motion use; these are their Python entry points.
"""

from herald_sim.model import kernel
from herald_sim.model.kernel import LINEAR_KNEE_RAD, SMOOTH_KNEE_RAD, VANISHING_ANGLE_RAD

__all__ = ['gz_m', 'lateral_force_depth_m', 'LINEAR_KNEE_RAD', 'SMOOTH_KNEE_RAD',
           'VANISHING_ANGLE_RAD']


def gz_m(heel_rad: float, gm_m: float, curve: str) -> float:
    """
    Return the righting arm GZ in metres (odd in heel).

    'smooth' (C1): GM*a up to 25 deg, then the parabola GM(a25 + x) - c x^2 that
    peaks at 34 deg and vanishes at 57 deg.  'linear': GM*a up to 30 deg, then a
    straight line to zero at 57 deg (and negative beyond).
    """
    return float(kernel.gz_arm(float(heel_rad), float(gm_m),
                               kernel.CHOICE_CODES['gz_curve'][curve]))


def lateral_force_depth_m(heel_rad: float, og_m: float, draught_m: float,
                          breadth_m: float, hh_over_de: float) -> float:
    """
    Return Z_h, the depth below G of the hull lateral force, eq. (14).

    Z_h = OG cos|phi| + (H_h/d_e) d_e(phi) with d_e = d cos|phi| + (B/2) sin|phi|,
    the draught of the heeled section's bilge corner.
    """
    return float(kernel.force_depth(float(heel_rad), float(og_m), float(draught_m),
                                    float(breadth_m), float(hh_over_de)))
