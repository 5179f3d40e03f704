"""
The model's variables in the paper's sense, written once (MODEL.md §1.1, §3.7).

Hua reports magnitudes in the accident's sense: heel to port, turn and turning rate
to starboard positive, speed in knots, water in tonnes, moments as equivalent heel
K' = K / (W GM) in degrees with heel to port positive.  The rudder is reported with
port helm positive, as on the ROS topics.  Every function takes floats or numpy arrays.
"""

from herald_sim.model.units import KNOT_M_S, TONNE_KG
import numpy as np


def heel_to_port_deg(heel_rad):
    """Return the heel to port in degrees of the model heel (> 0 starboard down)."""
    return -np.degrees(heel_rad)


def turned_to_starboard_deg(heading_rad, initial_heading_rad):
    """Return the angle turned to starboard since the start, in degrees."""
    return np.degrees(heading_rad - initial_heading_rad)


def turning_rate_to_starboard_deg_s(yaw_rate_rad_s):
    """Return the turning rate to starboard in deg/s."""
    return np.degrees(yaw_rate_rad_s)


def drift_deg(u_m_s, v_m_s):
    """Return the drift angle beta = atan2(-v, u) in degrees (> 0 in a starboard turn)."""
    return np.degrees(np.arctan2(-v_m_s, u_m_s))


def speed_kn(u_m_s, v_m_s):
    """Return the speed through the water V = hypot(u, v) in knots."""
    return np.hypot(u_m_s, v_m_s) / KNOT_M_S


def surge_speed_kn(u_m_s):
    """Return the surge speed u in knots."""
    return u_m_s / KNOT_M_S


def water_t(water_kg):
    """Return a water mass in tonnes."""
    return water_kg / TONNE_KG


def rudder_port_deg(rudder_rad):
    """Return the rudder angle in degrees, port helm positive (model: > 0 starboard helm)."""
    return -np.degrees(rudder_rad)


def equivalent_heel_deg(moment_n_m, restoring_scale_n_m: float):
    """
    Return roll moments (N m) as equivalent heel K' = K / (W GM) in degrees (MODEL.md §3.7).

    ``restoring_scale_n_m`` is W GM; heel to port is positive, as in Hua's B panels.
    """
    return -np.degrees(moment_n_m / restoring_scale_n_m)
