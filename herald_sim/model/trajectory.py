"""
Run a scenario to its end and summarise it in the paper's terms.

The summary figures are those of Hua's result tables, as magnitudes for HOFE's
accident (turned to starboard, heel to port positive): the model's heel is
reported as -phi and the turned angle as psi - psi0.
"""

from dataclasses import dataclass
import math
from typing import List, Optional

from herald_sim.model.dynamics import Inputs, Loads, MW, PHI, PSI, R, STATE_NAMES, U, V
from herald_sim.model.simulation import Scenario, Simulator
from herald_sim.model.units import m_s_to_knots, TONNE_KG
import numpy as np

MODEL_VERSION = '0.1.0'

HEEL_PAUSE_MIN_HEEL_RAD = math.radians(10.0)
HEEL_PAUSE_BAND_RAD = math.radians(3.0)
HEEL_PAUSE_MIN_DURATION_S = 2.0


@dataclass
class Trajectory:
    """Time histories of one run: states, inputs and loads at every step."""

    scenario: Scenario
    time_s: np.ndarray
    states: np.ndarray
    """Shape (N, 10), columns ``dynamics.STATE_NAMES``."""
    inputs: np.ndarray
    """Shape (N, 3), columns ``Inputs._fields``."""
    loads: np.ndarray
    """Shape (N, 8), columns ``Loads._fields``."""
    capsized: bool
    capsize_time_s: Optional[float]
    ingress_stop_s: Optional[float]
    dt_s: float
    integrator: str

    def column(self, name: str) -> np.ndarray:
        """Return a state, input or load column by name."""
        if name in STATE_NAMES:
            return self.states[:, STATE_NAMES.index(name)]
        if name in Inputs._fields:
            return self.inputs[:, Inputs._fields.index(name)]
        return self.loads[:, Loads._fields.index(name)]

    @property
    def speed_m_s(self) -> np.ndarray:
        """Speed through the water V."""
        return np.hypot(self.states[:, U], self.states[:, V])

    @property
    def drift_rad(self) -> np.ndarray:
        """Drift angle beta = atan2(-v, u)."""
        return np.arctan2(-self.states[:, V], self.states[:, U])


def run(scenario: Scenario, dt_s: float = 0.05, integrator: str = 'rk4') -> Trajectory:
    """Integrate a scenario to capsize or its end time, applying its timeline."""
    sim = Simulator(scenario, dt_s, integrator)
    timeline = sorted(scenario.timeline, key=lambda c: c.time_s)
    times: List[float] = []
    states: List[list] = []
    inputs: List[tuple] = []
    loads: List[tuple] = []
    next_event = 0

    def record() -> None:
        times.append(sim.time_s)
        states.append(sim.state)
        inputs.append(tuple(sim.inputs))
        loads.append(tuple(sim.loads()))

    while True:
        while next_event < len(timeline) and timeline[next_event].time_s <= sim.time_s + 1e-9:
            command = timeline[next_event]
            if command.rudder_rad is not None:
                sim.set_rudder_command(command.rudder_rad)
            if command.throttle is not None:
                sim.set_throttle(command.throttle)
            next_event += 1
        record()
        if sim.finished():
            break
        sim.step()
    # The last record holds the inputs of the step that led there.
    return Trajectory(scenario, np.array(times), np.array(states), np.array(inputs),
                      np.array(loads), sim.capsized, sim.capsize_time_s, sim.ingress_stop_s,
                      dt_s, integrator)


def heel_pause(traj: Trajectory) -> Optional[dict]:
    """Return the heel pause of a run, or None (see ``heel_pause_of``)."""
    return heel_pause_of(traj.time_s, traj.states[:, PHI])


def heel_pause_of(time_s: np.ndarray, heel_rad: np.ndarray) -> Optional[dict]:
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


def summary(traj: Trajectory) -> dict:
    """Return the run's summary in the paper's sense (see the module docstring)."""
    final = traj.states[-1]
    heel = traj.states[:, PHI]
    options = traj.scenario.config.options
    return {
        'scenario': traj.scenario.name,
        'capsized': bool(traj.capsized),
        'time_to_capsize_s': traj.capsize_time_s,
        't_end_s': float(traj.time_s[-1]),
        'max_heel_deg': float(np.degrees(np.max(np.abs(heel)))),
        'heel_pause': heel_pause(traj),
        'ingress_stop_s': traj.ingress_stop_s,
        'final': {
            'speed_kn': m_s_to_knots(math.hypot(final[U], final[V])),
            'surge_speed_kn': m_s_to_knots(float(final[U])),
            'turned_deg': math.degrees(final[PSI] - traj.states[0, PSI]),
            'turning_rate_deg_s': math.degrees(final[R]),
            'drift_deg': math.degrees(math.atan2(-final[V], final[U])),
            'water_t': float(final[MW]) / TONNE_KG,
            'heel_deg': -math.degrees(final[PHI]),
        },
        'options': {name: getattr(options, name) for name in options.__dataclass_fields__},
        'model_version': MODEL_VERSION,
    }
