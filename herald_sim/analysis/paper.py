"""
Published figures to compare against: Hua's printed final states and MODEL.md §9.

Only Runs 1, 2 and 4 are given in the project material (MODEL.md §6.2); the paper's
figures for the other runs are deliberately withheld as an independent check.
"""

from typing import Any, Dict

PAPER_FINAL: Dict[str, Dict[str, Any]] = {
    # Hua (1996) final conditions as printed (MODEL.md §6.2); speed may be u or V.
    'run01': {'capsized': False, 'speed_kn': 18.0, 'turned_deg': 0.0,
              'turning_rate_deg_s': 0.0, 'drift_deg': 0.0, 'water_t': 600.0,
              'ingress_stop_s': 20.0},
    'run02': {'capsized': True, 'speed_kn': 11.1, 'turned_deg': 129.3,
              'turning_rate_deg_s': 3.53, 'drift_deg': 18.0, 'water_t': 416.0,
              'ingress_stop_s': 27.0},
    'run04': {'capsized': False, 'speed_kn': 10.7, 'turned_deg': 129.2,
              'turning_rate_deg_s': 2.34, 'drift_deg': 14.3, 'water_t': 448.0,
              'ingress_stop_s': 31.0},
}

REFERENCE_FINAL: Dict[str, Dict[str, Any]] = {
    # The founders' check of the reference reading (MODEL.md §9, RK4, dt = 0.05 s).
    'run01': {'capsized': False, 'time_to_capsize_s': None, 'speed_kn': 18.0,
              'turned_deg': 0.0, 'turning_rate_deg_s': 0.0, 'drift_deg': 0.0,
              'water_t': 600.0, 'ingress_stop_s': 20.0},
    'run02': {'capsized': True, 'time_to_capsize_s': 39.1, 'speed_kn': 12.6,
              'surge_speed_kn': 11.8, 'turned_deg': 80.5, 'turning_rate_deg_s': 3.79,
              'drift_deg': 20.5, 'water_t': 415.0, 'ingress_stop_s': 26.9},
    'run04': {'capsized': False, 'time_to_capsize_s': None, 'speed_kn': 8.1,
              'surge_speed_kn': 7.3, 'turned_deg': 121.5, 'turning_rate_deg_s': 2.39,
              'drift_deg': 25.7, 'water_t': 448.0, 'ingress_stop_s': 31.1},
}
