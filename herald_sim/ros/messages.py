"""
The simulator's ROS messages, built from a ``Simulator`` and a stamp in one place.

``SimMessages.fill`` writes the state of a simulator into preallocated messages, one
per per-tick topic, and returns them keyed by topic; ``status_message`` builds the
diagnostics.  Neither needs a node, so bags can also be written offline.  All values
are SI, REP-103 / REP-105 (``herald_sim.frames``): odom ENU, base_link FLU, heel and
roll moments > 0 starboard down, rudder angle > 0 port helm.
"""

import math
from typing import Dict, Mapping, Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from herald_sim import frames
from herald_sim.analysis import analysis_values, FIELDS
from herald_sim.model.dynamics import DELTA, Loads, MW, P, PHI, PSI, R, U, V, X0, Y0
from herald_sim.model.simulation import Simulator
from herald_sim.ros.names import (
    ANALYSIS_TOPIC, CAPSIZED, CLOCK_TOPIC, ERROR, FINISHED, FLOAT_TOPICS, RUNNING, TICK_TOPICS)
from herald_sim.ros.visuals import ShipMarkers
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import MarkerArray

TICK_TYPES = dict(zip(TICK_TOPICS, (Clock, Odometry, Imu, *(Float64,) * len(FLOAT_TOPICS),
                                    Float64MultiArray)))
"""The message type of each per-tick topic, in publishing order."""

EXACT_VARIANCE = 1e-12
"""Variance of the published state: it is the model's own, exact to rounding (REP-145
reads an all-zero covariance as unknown)."""
NANOSECONDS = 1_000_000_000


class NonFiniteState(ValueError):
    """The model produced a value that is not finite; nothing may be published."""


def _diagonal(size: int, variance: float) -> list:
    """Return a size x size diagonal covariance, row-major."""
    return [variance if i % (size + 1) == 0 else 0.0 for i in range(size * size)]


class SimMessages:
    """The per-tick messages, allocated once and refilled in place by ``fill``."""

    def __init__(self, odom_frame: str = 'odom', base_frame: str = 'base_link') -> None:
        self.stamp = Time()
        """Shared by every header (and the clock): set once per fill."""
        self.clock = Clock(clock=self.stamp)
        self.odom = Odometry()
        self.odom.header.stamp = self.stamp
        self.odom.pose.covariance = _diagonal(6, EXACT_VARIANCE)
        self.odom.twist.covariance = _diagonal(6, EXACT_VARIANCE)
        self.imu = Imu()
        self.imu.header.stamp = self.stamp
        self.imu.orientation_covariance = _diagonal(3, EXACT_VARIANCE)
        self.imu.angular_velocity_covariance = _diagonal(3, EXACT_VARIANCE)
        self.imu.linear_acceleration_covariance = _diagonal(3, EXACT_VARIANCE)
        self.floats = {topic: Float64() for topic in FLOAT_TOPICS}
        self.analysis = Float64MultiArray()
        self.analysis.layout.dim = [MultiArrayDimension(
            label=','.join(FIELDS), size=len(FIELDS), stride=len(FIELDS))]
        self.by_topic = {CLOCK_TOPIC: self.clock, 'odom': self.odom, 'imu': self.imu,
                         **self.floats, ANALYSIS_TOPIC: self.analysis}
        self._markers: Optional[ShipMarkers] = None
        self._markers_stamp_ns = -1
        self.set_frames(odom_frame, base_frame)

    def set_frames(self, odom_frame: str, base_frame: str) -> None:
        """Set the frame ids: odom (ENU, fixed) and base_link (FLU, heeled)."""
        if (odom_frame, base_frame) != (self.odom.header.frame_id, self.imu.header.frame_id):
            self._markers = None  # rebuilt in the new frames
        self.odom.header.frame_id = odom_frame
        self.odom.child_frame_id = base_frame
        self.imu.header.frame_id = base_frame

    def fill_markers(self, sim: Simulator, stamp_ns: int) -> MarkerArray:
        """Fill the ship's markers at ``stamp_ns`` (the track restarts when time goes back)."""
        ship = sim.scenario.config.ship
        if self._markers is None or self._markers.ship != ship:
            self._markers = ShipMarkers(ship, self.odom.header.frame_id, self.imu.header.frame_id)
        if stamp_ns < self._markers_stamp_ns:
            self._markers.reset()
        self._markers_stamp_ns = stamp_ns
        stamp = Time()
        stamp.sec, stamp.nanosec = divmod(stamp_ns, NANOSECONDS)
        return self._markers.fill(sim.state, stamp)

    def fill(self, sim: Simulator, stamp_ns: int) -> Dict[str, object]:
        """
        Fill every per-tick message from the simulator's state at ``stamp_ns``.

        Returns the messages keyed by topic in publishing order (``TICK_TYPES``); they
        are the same objects on every call.

        :raises NonFiniteState: if any value to be published is not finite.
        """
        y = sim.state
        derivatives, load_values = sim.dynamics.evaluate(y, sim.inputs)
        loads = Loads(*load_values)
        ship = sim.scenario.config.ship
        phi = y[PHI]
        specific_force = frames.specific_force(derivatives[U], derivatives[V], y[U], y[V], y[R],
                                               phi, ship.gravity_m_s2)
        values = (*y, *specific_force, loads.roll_water, loads.roll_turning,
                  loads.roll_restoring)
        if not all(map(math.isfinite, values)):
            raise NonFiniteState(f'non-finite model output at t = {sim.time_s:.3f} s: '
                                 f'state {list(y)}, loads {tuple(loads)}')
        self.stamp.sec, self.stamp.nanosec = divmod(stamp_ns, NANOSECONDS)
        pose = self.odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = frames.enu_position(y[X0], y[Y0])
        quaternion = frames.orientation(phi, y[PSI],
                                        frames.trim_pitch_rad(ship.trim_by_head_m, ship.length_m))
        for target in (pose.orientation, self.imu.orientation):
            target.x, target.y, target.z, target.w = quaternion
        linear, angular = frames.body_twist(y[U], y[V], y[R], y[P], phi)
        twist = self.odom.twist.twist
        twist.linear.x, twist.linear.y, twist.linear.z = linear
        twist.angular.x, twist.angular.y, twist.angular.z = angular
        rate = self.imu.angular_velocity
        rate.x, rate.y, rate.z = angular
        acceleration = self.imu.linear_acceleration
        acceleration.x, acceleration.y, acceleration.z = specific_force
        floats = self.floats
        floats['heel'].data = frames.roll_from_heel(phi)
        floats['water_on_deck'].data = y[MW]
        floats['moments/water'].data = loads.roll_water
        floats['moments/turning'].data = loads.roll_turning
        floats['moments/restoring'].data = loads.roll_restoring
        floats['rudder_angle'].data = frames.ros_rudder_from_model(y[DELTA])
        self.analysis.data = analysis_values(ship, y, loads, sim.scenario.initial.heading_rad)
        return self.by_topic


def tick_messages(sim: Simulator, stamp_ns: int, odom_frame: str = 'odom',
                  base_frame: str = 'base_link') -> Dict[str, object]:
    """Return new per-tick messages of the simulator's state (offline use)."""
    return SimMessages(odom_frame, base_frame).fill(sim, stamp_ns)


def sim_state(sim: Simulator, error: str = '') -> str:
    """Return the simulator's state for the status: running, capsized, finished or error."""
    if error:
        return ERROR
    if sim.capsized:
        return CAPSIZED
    return FINISHED if sim.finished() else RUNNING


def _flag(value: bool) -> str:
    return 'true' if value else 'false'


def _seconds(value: Optional[float]) -> str:
    return '' if value is None else repr(float(value))


def status_message(sim: Simulator, stamp_ns: int, counts: Mapping[str, int], *,
                   paused: bool = False, error: str = '', node_name: str = 'sim_node',
                   real_time_factor: Optional[float] = None) -> DiagnosticArray:
    """
    Return the simulator's diagnostics at ``stamp_ns``.

    Times, water and heel are printed with ``repr`` (full precision); ``counts`` maps each
    topic to the number of messages published on it so far.
    """
    state = sim_state(sim, error)
    t_s = sim.time_s
    if state == ERROR:
        level, text = DiagnosticStatus.ERROR, f'stopped: {error}'
    elif state == CAPSIZED:
        level = DiagnosticStatus.WARN
        text = (f'capsized at {sim.capsize_time_s:.2f} s '
                f'(|heel| {math.degrees(sim.scenario.stop_heel_rad):.0f} deg)')
    elif state == FINISHED:
        level, text = DiagnosticStatus.OK, f'finished at {t_s:.2f} s'
    else:
        level, text = DiagnosticStatus.OK, f'running, t = {t_s:.2f} s'
    if paused:
        text += ', paused'
    heel = sim.state[PHI]
    values = {
        'scenario': sim.scenario.name,
        'state': state,
        'error': error,
        'paused': _flag(paused),
        'sim time s': repr(stamp_ns / NANOSECONDS),
        'model time s': repr(t_s),
        'capsized': _flag(sim.capsized),
        'capsize time s': _seconds(sim.capsize_time_s),
        'finished': _flag(sim.finished()),
        'ingress active': _flag(sim.ingress_active),
        'ingress stop time s': _seconds(sim.ingress_stop_s),
        'water on deck kg': repr(sim.state[MW]),
        'heel rad': repr(heel),
        'heel deg': f'{math.degrees(heel):.2f}',
        'real-time factor': 'n/a' if real_time_factor is None else f'{real_time_factor:.2f}',
        **{f'published {topic}': str(count) for topic, count in counts.items()},
    }
    array = DiagnosticArray()
    array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, NANOSECONDS)
    array.status = [DiagnosticStatus(
        level=level, name=node_name, message=text, hardware_id=sim.scenario.name,
        values=[KeyValue(key=key, value=value) for key, value in values.items()])]
    return array


def status_values(array: DiagnosticArray) -> Dict[str, str]:
    """Return the key-value pairs of a status message built by ``status_message``."""
    return {pair.key: pair.value for pair in array.status[0].values} if array.status else {}
