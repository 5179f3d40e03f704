"""
Time series of one run, filled alike by the offline runner and by a bag reader.

Summaries, figures and reports work on a ``RunSeries``, so that those of a bag and
those of an offline run come from the same code.  SI units and the model's signs
(MODEL.md §1.1: heel > 0 starboard down, yaw rate > 0 bow to starboard, rudder > 0
starboard helm); ``paper_sense`` converts to the paper's.
"""

from dataclasses import dataclass, field
from typing import Any, Dict, Optional

from herald_sim.config import scenario_setup
from herald_sim.runtime.offline import Trajectory
import numpy as np


@dataclass
class RunSeries:
    """Arrays of equal length, one sample per recorded time, and the run's outcome."""

    name: str
    time_s: np.ndarray
    u_m_s: np.ndarray
    v_m_s: np.ndarray
    yaw_rate_rad_s: np.ndarray
    heel_rad: np.ndarray
    heading_rad: np.ndarray
    """Unwrapped, so that the turned angle is heading - heading[0]."""
    north_m: np.ndarray
    east_m: np.ndarray
    water_kg: np.ndarray
    roll_water_n_m: np.ndarray
    roll_turning_n_m: np.ndarray
    roll_restoring_n_m: np.ndarray
    rudder_rad: np.ndarray
    """The actual rudder angle, > 0 starboard helm."""
    restoring_scale_n_m: float
    """W GM (N m/rad): the divisor of the equivalent heel K' = K / (W GM) (§3.7)."""
    capsized: bool
    capsize_time_s: Optional[float]
    ingress_stop_s: Optional[float]
    setup: Dict[str, Any] = field(default_factory=dict)
    """The resolved scenario setup in file units (``config.scenario_setup``)."""
    error: str = ''

    @property
    def speed_m_s(self) -> np.ndarray:
        """Return the speed through the water V = hypot(u, v)."""
        return np.hypot(self.u_m_s, self.v_m_s)

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> 'RunSeries':
        """Take the series of an offline run."""
        ship = traj.scenario.config.ship
        return cls(traj.scenario.name, traj.time_s, traj.column('u'), traj.column('v'),
                   traj.column('r'), traj.column('phi'), traj.column('psi'),
                   traj.column('x0'), traj.column('y0'), traj.column('m_w'),
                   traj.column('roll_water'), traj.column('roll_turning'),
                   traj.column('roll_restoring'), traj.column('delta'),
                   ship.weight_n * ship.gm_m, traj.capsized, traj.capsize_time_s,
                   traj.ingress_stop_s, scenario_setup(traj.scenario), traj.error)
