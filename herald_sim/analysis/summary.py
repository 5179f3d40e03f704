"""
The summary of a run in the paper's terms (Hua's result tables), from its series.

One function, ``summarise``, for every run however it was made: offline or read back
from a bag.  Angles and speeds are magnitudes in the accident's sense
(``paper_sense``): turned to starboard and heel to port positive.
"""

import math
from typing import Any, Dict, Optional

from herald_sim import __version__
from herald_sim.analysis import paper_sense
from herald_sim.analysis.series import RunSeries
import numpy as np

HEEL_PAUSE_MIN_HEEL_RAD = math.radians(10.0)
HEEL_PAUSE_BAND_RAD = math.radians(3.0)
HEEL_PAUSE_MIN_DURATION_S = 2.0


def heel_pause_of(time_s: np.ndarray, heel_rad: np.ndarray) -> Optional[Dict[str, float]]:
    """
    Return the heel pause, or None.

    The pause is the longest interval, ending before the maximum heel, over which
    |heel| stays at or above 10 deg and within a band 3 deg wide, if it lasts at
    least 2 s (Hua §3: 'the heeling motion of the vessel made a pause at about
    20-25 degrees heel').  Reported: the mean |heel| over it, its duration and
    its start time.
    """
    heel = np.abs(heel_rad)
    time = time_s
    end = int(np.argmax(heel))
    best = None
    first = 0
    for last in range(end + 1):
        if heel[last] < HEEL_PAUSE_MIN_HEEL_RAD:
            first = last + 1
            continue
        window = heel[first:last + 1]
        while window.max() - window.min() > HEEL_PAUSE_BAND_RAD:
            first += 1
            window = heel[first:last + 1]
        duration = time[last] - time[first]
        if duration >= HEEL_PAUSE_MIN_DURATION_S and (best is None or duration > best[2]):
            best = (first, last + 1, duration)
    if best is None:
        return None
    first, stop, duration = best
    return {'angle_deg': float(np.degrees(heel[first:stop].mean())),
            'duration_s': float(duration), 'start_s': float(time[first])}


def summarise(series: RunSeries) -> Dict[str, Any]:
    """Return the run's summary (``summary.json``): outcome, final state, setup."""
    u, v = float(series.u_m_s[-1]), float(series.v_m_s[-1])
    heel = series.heel_rad
    setup = series.setup
    return {
        'scenario': series.name,
        'capsized': bool(series.capsized),
        'time_to_capsize_s': series.capsize_time_s,
        't_end_s': float(series.time_s[-1]),
        'max_heel_deg': float(np.degrees(np.max(np.abs(heel)))),
        'heel_pause': heel_pause_of(series.time_s, heel),
        'ingress_stop_s': series.ingress_stop_s,
        'final': {
            'speed_kn': float(paper_sense.speed_kn(u, v)),
            'surge_speed_kn': float(paper_sense.surge_speed_kn(u)),
            'turned_deg': float(paper_sense.turned_to_starboard_deg(
                series.heading_rad[-1], series.heading_rad[0])),
            'turning_rate_deg_s': float(
                paper_sense.turning_rate_to_starboard_deg_s(series.yaw_rate_rad_s[-1])),
            'drift_deg': float(paper_sense.drift_deg(u, v)),
            'water_t': float(paper_sense.water_t(series.water_kg[-1])),
            'heel_deg': float(paper_sense.heel_to_port_deg(heel[-1])),
        },
        'error': series.error or None,
        'options': setup.get('model', {}).get('options', {}),
        'setup': setup,
        'model_version': __version__,
    }
