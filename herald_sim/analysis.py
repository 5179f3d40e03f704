"""
The ``analysis`` channel: a run's figures in the paper's units, for plotting in Foxglove.

One std_msgs/Float64MultiArray per tick whose dimension label lists ``FIELDS``, so a
plot path is ``/analysis.data[i]``.  Angles are in HOFE's sense (heel to port, turn
to starboard positive, as Hua's figures), moments as equivalent heel K' = K/(W GM)
in degrees (MODEL.md §3.7), the rudder with port helm positive (as ``rudder_angle``).
"""

import math
from typing import List, Sequence

from herald_sim.model.dynamics import DELTA, Loads, MW, PHI, PSI, R, U, V
from herald_sim.model.particulars import ShipParticulars
from herald_sim.model.units import m_s_to_knots, TONNE_KG
import numpy as np

FIELDS = (
    'heel_to_port_deg', 'water_t', 'k_water_equivalent_heel_deg',
    'k_turning_equivalent_heel_deg', 'k_resultant_equivalent_heel_deg',
    'turning_rate_to_starboard_deg_s', 'speed_kn', 'rudder_port_deg', 'drift_deg',
    'turned_deg')


def equivalent_heel_deg(moment_n_m, restoring_scale_n_m: float):
    """
    Return roll moments (N m, float or array) as equivalent heel K' = K/(W GM), deg.

    ``restoring_scale_n_m`` is W GM; heel to port is positive, as in Hua's B panels.
    """
    return -np.degrees(moment_n_m / restoring_scale_n_m)


def analysis_values(ship: ShipParticulars, state: Sequence[float], loads: Loads,
                    initial_heading_rad: float) -> List[float]:
    """Return the values of ``FIELDS`` for a state and its loads."""
    scale = ship.weight_n * ship.gm_m
    water, turning, restoring = (float(equivalent_heel_deg(k, scale)) for k in (
        loads.roll_water, loads.roll_turning, loads.roll_restoring))
    return [-math.degrees(state[PHI]), state[MW] / TONNE_KG, water, turning,
            water + turning + restoring, math.degrees(state[R]),
            m_s_to_knots(math.hypot(state[U], state[V])), -math.degrees(state[DELTA]),
            math.degrees(math.atan2(-state[V], state[U])),
            math.degrees(state[PSI] - initial_heading_rad)]
