"""
Scenario definition and the fixed-step simulator with ingress latch and capsize stop.

Per step (MODEL.md §7): update the ingress latch, apply the inputs, integrate with
RK4 or the (1,1) Pade step, and stop when |phi| crosses the stop angle, with the
state interpolated linearly to the crossing.  ``Simulator.sample`` is the state at
one instant with everything derived from it (derivatives, loads, flags): what every
driver (offline runs, the ROS node, bags) records or publishes.
"""

import calendar
from dataclasses import dataclass
from datetime import datetime
import math
from typing import List, Optional, Sequence, Tuple

from herald_sim.model.dynamics import (
    Current, Inputs, Loads, PHI, ShipDynamics, U, V)
from herald_sim.model.fields import entries, flag, quantity, section, text, texts
from herald_sim.model.integrators import INTEGRATORS, pade_step, rk4_step
from herald_sim.model.particulars import ModelConfig
from herald_sim.model.units import DEGREE_RAD, knots_to_m_s, TONNE_KG

# Per-state floors of the finite-difference steps of the Pade Jacobian.
JACOBIAN_SCALE = (1.0, 0.1, 1e-3, 1e-3, 1e-3, 1e-2, 1.0, 1.0, 1e3, 1e-3)

TIME_TOLERANCE_S = 1e-6
"""Two times closer than this are the same instant: timeline entries, ingress phase starts
and ends, the end time.  Far below any step, far above the rounding of step sums."""
MAX_STEPS = 4_000_000
"""Integration steps one run may take (t_end / dt): a bound that keeps every run finite
(an hour at the smallest step of the command line, 1 ms, is 3.6 million)."""


MAX_TIME_S = 3600.0
"""Longest scenario (and latest event) in s: keeps a run finite (issue 9)."""
MAX_INGRESS_PHASES = 100
MAX_TIMELINE_ENTRIES = 1000
SCENARIO_NAME_PATTERN = r'[A-Za-z0-9_-]{1,64}'
"""Scenario names are simple identifiers: output directories are built from them."""
TIME_ORIGIN_PATTERN = (r'((19[7-9][0-9]|20[0-2][0-9]|203[0-7])-[0-9]{2}-[0-9]{2}'
                       r'T[0-9]{2}:[0-9]{2}:[0-9]{2}(\.[0-9]{1,9})?Z)?')
"""A UTC instant in ISO 8601 (1970 to 2037: ROS stamps hold int32 seconds), or ''."""


@dataclass(frozen=True)
class InitialState:
    """Initial conditions (MODEL.md §4.2); u = V cos(beta), v = -V sin(beta)."""

    speed_m_s: float = quantity('Speed through the water V0', 'm/s', 0.0, knots_to_m_s(30.0))
    drift_rad: float = quantity(
        'Drift angle beta = atan2(-v, u), > 0 with the velocity to port of the heading',
        'rad', -45.0 * DEGREE_RAD, 45.0 * DEGREE_RAD, 0.0)
    heel_rad: float = quantity('Heel phi0, > 0 to starboard; |heel| below the stop angle',
                               'rad', -45.0 * DEGREE_RAD, 45.0 * DEGREE_RAD, 0.0)
    roll_rate_rad_s: float = quantity('Roll rate p0', 'rad/s', -20.0 * DEGREE_RAD,
                                      20.0 * DEGREE_RAD, 0.0)
    yaw_rate_rad_s: float = quantity('Yaw rate r0, > 0 turning to starboard', 'rad/s',
                                     -10.0 * DEGREE_RAD, 10.0 * DEGREE_RAD, 0.0)
    heading_rad: float = quantity('Heading psi0 from north, clockwise', 'rad',
                                  -360.0 * DEGREE_RAD, 360.0 * DEGREE_RAD, 0.0)
    north_m: float = quantity('Position north of the origin', 'm', -1e6, 1e6, 0.0)
    east_m: float = quantity('Position east of the origin', 'm', -1e6, 1e6, 0.0)
    water_kg: float = quantity('Water on G deck at t = 0', 'kg', 0.0, 2000.0 * TONNE_KG, 0.0)
    rudder_rad: float = quantity(
        'Rudder angle at t = 0, starboard helm > 0; within the rudder angle limit',
        'rad', -45.0 * DEGREE_RAD, 45.0 * DEGREE_RAD, 0.0)

    def vector(self) -> List[float]:
        """Return the state vector of ``dynamics.STATE_NAMES``."""
        return [self.speed_m_s * math.cos(self.drift_rad),
                -self.speed_m_s * math.sin(self.drift_rad),
                self.yaw_rate_rad_s, self.heel_rad, self.roll_rate_rad_s, self.heading_rad,
                self.north_m, self.east_m, self.water_kg, self.rudder_rad]


@dataclass(frozen=True)
class IngressPhase:
    """
    Constant-rate flooding of G deck through the bow doors (MODEL.md §4.1).

    It starts at ``start_s`` and stops for good at the first step where the speed
    is below ``stop_speed_fraction`` times the speed at its start (Hua: 'until the
    ship speed was down to 90 percent of the speed when the capsize started'), or
    once ``duration_s`` has elapsed (Run 1).  None disables a criterion.
    """

    rate_kg_s: float = quantity('Ingress rate q', 'kg/s', 0.0, 100.0 * TONNE_KG)
    start_s: float = quantity('Start of the phase; phases start in order', 's',
                              0.0, MAX_TIME_S, 0.0)
    duration_s: Optional[float] = quantity('Longest duration of the phase; null: no limit',
                                           's', 0.0, MAX_TIME_S, None, optional=True)
    stop_speed_fraction: Optional[float] = quantity(
        'Stop once the speed is below this fraction of the speed at the start; null: never',
        '1', 0.0, 1.0, 0.9, optional=True)


@dataclass(frozen=True)
class Command:
    """A timeline entry: set the rudder command and/or the throttle at ``time_s``."""

    time_s: float = quantity('Sim time of the entry, at most t_end_s', 's', 0.0, MAX_TIME_S)
    rudder_rad: Optional[float] = quantity(
        'Commanded rudder angle, starboard helm > 0 (model convention); null: unchanged',
        'rad', -45.0 * DEGREE_RAD, 45.0 * DEGREE_RAD, None, optional=True)
    throttle: Optional[float] = quantity(
        'Throttle, fraction of the service-speed thrust; null: unchanged', '1',
        -1.0, 1.0, None, optional=True)
    label: str = text('What happens at this time (for logs and reports)', 200, '')


@dataclass(frozen=True)
class Scenario:
    """A complete run: model configuration, initial state, flooding and timeline."""

    name: str = text('Scenario name, a simple identifier (default: the file name)', 64,
                     pattern=SCENARIO_NAME_PATTERN)
    config: ModelConfig = section('Model: ship, hull, rudder and options on top of the '
                                  'model file', ModelConfig, required=True, key='model')
    initial: InitialState = section('Initial state', InitialState, required=True)
    ingress: Tuple[IngressPhase, ...] = entries('Flooding phases, in order of start',
                                                IngressPhase, MAX_INGRESS_PHASES)
    throttle: Optional[float] = quantity(
        'Initial throttle; null holds the initial speed, (V0 / V_service)^2 = eq. (6)',
        '1', -1.0, 1.0, None, optional=True)
    t_end_s: float = quantity('End of the run (unless capsized before)', 's',
                              0.0, MAX_TIME_S, 60.0)
    stop_heel_rad: float = quantity('The run stops (capsize) when |heel| reaches it',
                                    'rad', 1.0 * DEGREE_RAD, 80.0 * DEGREE_RAD, 50.0 * DEGREE_RAD)
    freeze_turning: bool = flag('Run 1: turning not considered, u, v, r held (roll equation '
                                'only)', False)
    track_current: bool = flag('Add the current V0 sin(beta0) to the ground track only '
                               '(MODEL.md §4.3)', False)
    timeline: Tuple[Command, ...] = entries('Rudder and throttle commands in time order',
                                            Command, MAX_TIMELINE_ENTRIES)
    description: str = text('One-paragraph description', 2000, '')
    time_origin: str = text('Sim-time origin: the UTC instant of t = 0, ISO 8601 '
                            "(1987-03-06T18:24:00Z); '' is the Unix epoch. Stamps only: "
                            'times in files and results stay in s from the start',
                            30, '', pattern=TIME_ORIGIN_PATTERN)
    notes: Tuple[str, ...] = texts('Sources, then notes (file keys sources and notes)',
                                   100, 2000, keys=('sources', 'notes'))

    def initial_throttle(self) -> float:
        """Return the throttle at t = 0."""
        if self.throttle is not None:
            return self.throttle
        return (self.initial.speed_m_s / self.config.ship.service_speed_m_s) ** 2

    @property
    def origin_ns(self) -> int:
        """
        Return ``time_origin`` in ns since the Unix epoch (0 if unset), exactly.

        :raises ValueError: if it is not a calendar date and time.
        """
        if not self.time_origin:
            return 0
        whole, _, fraction = self.time_origin[:-1].partition('.')
        instant = datetime.strptime(whole, '%Y-%m-%dT%H:%M:%S')
        return (calendar.timegm(instant.timetuple()) * 1_000_000_000
                + int(fraction.ljust(9, '0') or 0))

    def current(self) -> Current:
        """Return the track-only current: V0 sin(beta0) to starboard of psi0."""
        if not self.track_current:
            return Current()
        init = self.initial
        drift_speed = init.speed_m_s * math.sin(init.drift_rad)
        return Current(-drift_speed * math.sin(init.heading_rad),
                       drift_speed * math.cos(init.heading_rad))


@dataclass(frozen=True)
class Sample:
    """The simulator at one instant: state, inputs and what follows from them."""

    time_s: float
    state: Tuple[float, ...]
    """``dynamics.STATE_NAMES``, SI."""
    inputs: Inputs
    """The inputs in force from this instant (commands given at it included)."""
    derivatives: Tuple[float, ...]
    loads: Loads
    ingress_active: bool
    ingress_stop_s: Optional[float]
    """When the last ingress phase to stop stopped, if one has."""
    capsized: bool
    capsize_time_s: Optional[float]
    finished: bool
    """Capsized or at the end time: nothing follows this sample."""


class Simulator:
    """
    Stateful fixed-step simulation of one scenario.

    Commands (``apply``, ``set_rudder_command``, ``set_throttle``) take effect from the
    current instant.  After capsize (|phi| >= stop angle) ``step`` does nothing and the
    state stays at the interpolated crossing.
    """

    def __init__(self, scenario: Scenario, dt_s: float = 0.05, integrator: str = 'rk4') -> None:
        if integrator not in INTEGRATORS:
            raise ValueError(f'integrator {integrator!r}: expected one of {INTEGRATORS}')
        if not (math.isfinite(dt_s) and 0.0 < dt_s <= 0.5):
            raise ValueError(f'dt_s = {dt_s!r}: expected a step in (0, 0.5] s')
        if scenario.t_end_s / dt_s > MAX_STEPS:
            raise ValueError(f'{scenario.t_end_s:g} s at dt = {dt_s:g} s would take more than '
                             f'{MAX_STEPS} steps: use a larger step or a shorter run')
        self.scenario = scenario
        self.dt_s = dt_s
        self.integrator = integrator
        self.dynamics = ShipDynamics(scenario.config, scenario.freeze_turning,
                                     scenario.current())
        self.reset()

    def reset(self) -> None:
        """Return to the scenario's initial state."""
        self.state = self.scenario.initial.vector()
        self.steps = 0
        self.time_s = 0.0
        self.capsized = False
        self.capsize_time_s: Optional[float] = None
        self.ingress_stop_s: Optional[float] = None
        self.inputs = Inputs(self.scenario.initial.rudder_rad, self.scenario.initial_throttle(),
                             0.0)
        self._phase_index = -1
        self._phase_reference_speed = 0.0
        self._ingress_on = False
        self._update_ingress()

    def apply(self, command: Command) -> None:
        """Apply a timeline entry's rudder and throttle commands (those it sets)."""
        if command.rudder_rad is not None:
            self.set_rudder_command(command.rudder_rad)
        if command.throttle is not None:
            self.set_throttle(command.throttle)

    def set_rudder_command(self, rudder_rad: float) -> None:
        """Command the rudder angle (rad, starboard helm > 0); saturated at the limit."""
        self.inputs = self.inputs._replace(rudder_cmd_rad=_finite('rudder command', rudder_rad))

    def set_throttle(self, throttle: float) -> None:
        """Set the throttle, clamped to [-1, 1] (fraction of the 22 kn thrust)."""
        value = _finite('throttle', throttle)
        self.inputs = self.inputs._replace(throttle=max(-1.0, min(1.0, value)))

    @property
    def ingress_active(self) -> bool:
        """Whether water is flowing onto G deck now."""
        return self._ingress_on

    def speed_m_s(self) -> float:
        """Return the speed through the water V = sqrt(u^2 + v^2)."""
        return math.hypot(self.state[U], self.state[V])

    def loads(self) -> Loads:
        """Return the force and roll-moment breakdown at the current state."""
        return self.dynamics.loads(self.state, self.inputs)

    def sample(self) -> Sample:
        """Return the current instant: state, inputs, derivatives, loads and flags."""
        derivatives, loads = self.dynamics.evaluate(self.state, self.inputs)
        return Sample(self.time_s, tuple(self.state), self.inputs, tuple(derivatives),
                      Loads(*loads), self._ingress_on, self.ingress_stop_s, self.capsized,
                      self.capsize_time_s, self.finished())

    def _latch_speed(self) -> float:
        if self.scenario.config.options.ingress_latch_speed == 'u':
            return self.state[U]
        return self.speed_m_s()

    def _update_ingress(self) -> None:
        """Start due phases and latch the running one off (checked once per step)."""
        phases = self.scenario.ingress
        t = self.time_s + TIME_TOLERANCE_S
        while self._phase_index + 1 < len(phases) and phases[self._phase_index + 1].start_s <= t:
            self._phase_index += 1
            self._ingress_on = phases[self._phase_index].rate_kg_s > 0.0
            self._phase_reference_speed = self._latch_speed()
        if self._ingress_on:
            phase = phases[self._phase_index]
            expired = phase.duration_s is not None and t >= phase.start_s + phase.duration_s
            slowed = (phase.stop_speed_fraction is not None and self._latch_speed()
                      < phase.stop_speed_fraction * self._phase_reference_speed)
            if expired or slowed:
                self._ingress_on = False
                self.ingress_stop_s = self.time_s
        rate = phases[self._phase_index].rate_kg_s if self._ingress_on else 0.0
        self.inputs = self.inputs._replace(ingress_kg_s=rate)

    def step(self) -> bool:
        """Advance one step of dt_s; return False once capsized (nothing done)."""
        if self.capsized:
            return False
        self._update_ingress()
        inputs = self.inputs

        def rhs(y: Sequence[float]) -> List[float]:
            return self.dynamics.derivatives(y, inputs)

        old = self.state
        if self.integrator == 'rk4':
            new = rk4_step(rhs, old, self.dt_s)
        else:
            new = pade_step(rhs, old, self.dt_s, JACOBIAN_SCALE)
        self.steps += 1
        new_time = self.steps * self.dt_s
        stop = self.scenario.stop_heel_rad
        if abs(new[PHI]) >= stop:
            fraction = (stop - abs(old[PHI])) / (abs(new[PHI]) - abs(old[PHI]))
            new = [a + fraction * (b - a) for a, b in zip(old, new)]
            new_time = self.time_s + fraction * self.dt_s
            self.capsized = True
            self.capsize_time_s = new_time
        self.state = new
        self.time_s = new_time
        return True

    def finished(self) -> bool:
        """Whether the scenario is over: capsized or past its end time."""
        return self.capsized or self.time_s >= self.scenario.t_end_s - TIME_TOLERANCE_S


def _finite(what: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{what} must be finite, got {value!r}')
    return value
