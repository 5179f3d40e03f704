"""
The ``analysis`` channel: a run's figures in the paper's units, for plotting in Foxglove.

One std_msgs/Float64MultiArray per tick whose dimension label lists ``FIELDS``, so a
plot path is ``/analysis.data[i]``.  The values are ``paper_sense``'s: heel to port,
turn to starboard positive, moments as equivalent heel K' = K/(W GM) in degrees
(MODEL.md §3.7), the rudder with port helm positive (as ``rudder_angle``).
"""

from typing import List

from herald_sim.analysis import paper_sense
from herald_sim.model.dynamics import DELTA, MW, PHI, PSI, R, U, V
from herald_sim.model.simulation import Sample

FIELDS = (
    'heel_to_port_deg', 'water_t', 'k_water_equivalent_heel_deg',
    'k_turning_equivalent_heel_deg', 'k_resultant_equivalent_heel_deg',
    'turning_rate_to_starboard_deg_s', 'speed_kn', 'rudder_port_deg', 'drift_deg',
    'turned_deg')


def analysis_values(sample: Sample, restoring_scale_n_m: float,
                    initial_heading_rad: float) -> List[float]:
    """Return the values of ``FIELDS`` at a sample; W GM is ``restoring_scale_n_m``."""
    y, loads = sample.state, sample.loads
    water, turning, restoring = (
        float(paper_sense.equivalent_heel_deg(k, restoring_scale_n_m))
        for k in (loads.roll_water, loads.roll_turning, loads.roll_restoring))
    return [float(paper_sense.heel_to_port_deg(y[PHI])), float(paper_sense.water_t(y[MW])),
            water, turning, water + turning + restoring,
            float(paper_sense.turning_rate_to_starboard_deg_s(y[R])),
            float(paper_sense.speed_kn(y[U], y[V])), float(paper_sense.rudder_port_deg(y[DELTA])),
            float(paper_sense.drift_deg(y[U], y[V])),
            float(paper_sense.turned_to_starboard_deg(y[PSI], initial_heading_rad))]
