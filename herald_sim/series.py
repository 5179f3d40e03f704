"""
Time series of one run in a form both the offline runner and a bag reader can fill.

Figures and reports draw from a ``RunSeries``, so a figure from a bag and one from
an offline run come from the same code.  SI units, model sign conventions
(MODEL.md §1.1: heel > 0 starboard down, yaw rate > 0 bow to starboard).
"""

from dataclasses import dataclass

from herald_sim.analysis import equivalent_heel_deg
from herald_sim.model.trajectory import Trajectory
import numpy as np


@dataclass
class RunSeries:
    """Arrays of equal length, one sample per recorded time."""

    name: str
    time_s: np.ndarray
    heel_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray
    speed_m_s: np.ndarray
    water_kg: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    roll_water_n_m: np.ndarray
    roll_turning_n_m: np.ndarray
    roll_restoring_n_m: np.ndarray
    rudder_rad: np.ndarray
    restoring_scale_n_m: float
    """W GM (N m/rad): the divisor of the equivalent heel K' = K / (W GM) (§3.7)."""

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> 'RunSeries':
        """Take the series from an offline run."""
        ship = traj.scenario.config.ship
        return cls(traj.scenario.name, traj.time_s, traj.column('phi'), traj.column('r'),
                   traj.speed_m_s, traj.column('m_w'), traj.column('x0'), traj.column('y0'),
                   traj.column('roll_water'), traj.column('roll_turning'),
                   traj.column('roll_restoring'), traj.column('delta'),
                   ship.weight_n * ship.gm_m)

    def equivalent_heel_deg(self, moment_n_m: np.ndarray) -> np.ndarray:
        """Return a roll moment as equivalent heel K' = K/(W GM) in degrees, heel to port > 0."""
        return equivalent_heel_deg(moment_n_m, self.restoring_scale_n_m)
