"""
The simulator's ROS messages, built from a ``Sample`` and a stamp in one place.

``SimMessages`` fills preallocated messages of a tick (``state``), the markers and
the status from samples; it needs no node, so the offline bag writer uses it too.
All values are SI, REP-103 / REP-105 (``herald_sim.ros.frames``): odom ENU, base_link
FLU, heel and roll moments > 0 starboard down, rudder angle > 0 port helm.
"""

import math
from typing import Dict, Mapping, Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from herald_sim.analysis.channel import analysis_values, FIELDS
from herald_sim.model.dynamics import DELTA, MW, P, PHI, PSI, R, U, V, X0, Y0
from herald_sim.model.simulation import Sample, Scenario
from herald_sim.ros import frames
from herald_sim.ros.interface import ANALYSIS_TOPIC, FLOAT_TOPICS, StatusKey
from herald_sim.ros.markers import ShipMarkers
from herald_sim.runtime.loop import CAPSIZED, ERROR, FINISHED, run_state
from herald_sim.runtime.timeline import NANOSECONDS
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import MarkerArray

EXACT_VARIANCE = 1e-12
"""Variance of the published state: it is the model's own, exact to rounding (REP-145
reads an all-zero covariance as unknown)."""


def _diagonal(size: int, variance: float) -> list:
    """Return a size x size diagonal covariance, row-major."""
    return [variance if i % (size + 1) == 0 else 0.0 for i in range(size * size)]


def stamp(stamp_ns: int) -> Time:
    """Return a builtin_interfaces/Time of a stamp in ns."""
    sec, nanosec = divmod(stamp_ns, NANOSECONDS)
    return Time(sec=sec, nanosec=nanosec)


class SimMessages:
    """The messages of a run, allocated once and refilled in place."""

    def __init__(self, scenario: Scenario, odom_frame: str = 'odom',
                 base_frame: str = 'base_link', footprint_frame: str = 'base_footprint') -> None:
        self.stamp = Time()
        """Shared by every header of a tick and its clock: set once per tick."""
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
        self.by_topic = {'odom': self.odom, 'imu': self.imu, **self.floats,
                         ANALYSIS_TOPIC: self.analysis}
        """The state messages of a tick by topic, in publishing order (``STATE_TOPICS``)."""
        self.odom.header.frame_id = odom_frame
        self.odom.child_frame_id = base_frame
        self.imu.header.frame_id = base_frame
        self.scenario = scenario
        ship = scenario.config.ship
        self._restoring_scale_n_m = ship.weight_n * ship.gm_m
        self._pitch_rad = frames.trim_pitch_rad(ship.trim_by_head_m, ship.length_m)
        self._markers = ShipMarkers(scenario.config, odom_frame, base_frame, footprint_frame)

    def fill_clock(self, stamp_ns: int) -> Clock:
        """Set the tick's stamp (shared by every header of the tick); return the clock."""
        self.stamp.sec, self.stamp.nanosec = divmod(stamp_ns, NANOSECONDS)
        return self.clock

    def fill_state(self, sample: Sample) -> Dict[str, object]:
        """
        Fill the state messages from a sample, at the stamp of the last ``fill_clock``.

        Returns them keyed by topic in publishing order; they are the same objects on
        every call.  The sample must be finite (``runtime.loop`` checks).
        """
        y = sample.state
        ship = self.scenario.config.ship
        phi = y[PHI]
        du, dv = sample.derivatives[U], sample.derivatives[V]
        specific_force = frames.specific_force(du, dv, y[U], y[V], y[R], phi,
                                               ship.gravity_m_s2)
        pose = self.odom.pose.pose
        pose.position.x, pose.position.y, pose.position.z = frames.enu_position(y[X0], y[Y0])
        quaternion = frames.orientation(phi, y[PSI], self._pitch_rad)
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
        loads = sample.loads
        floats = self.floats
        floats['heel'].data = frames.roll_from_heel(phi)
        floats['water_on_deck'].data = y[MW]
        floats['moments/water'].data = loads.roll_water
        floats['moments/turning'].data = loads.roll_turning
        floats['moments/restoring'].data = loads.roll_restoring
        floats['rudder_angle'].data = frames.ros_rudder_from_model(y[DELTA])
        self.analysis.data = analysis_values(sample, self._restoring_scale_n_m,
                                             self.scenario.initial.heading_rad)
        return self.by_topic

    def fill_markers(self, stamp_ns: int, sample: Sample) -> MarkerArray:
        """Fill the ``markers`` of a marker tick at ``stamp_ns`` (deck water, text)."""
        return self._markers.fill(sample.state, sample.time_s, stamp_ns, stamp(stamp_ns))

    def fill_scene(self, stamp_ns: int, sample: Sample) -> Optional[MarkerArray]:
        """
        Return the ``markers/scene`` of a marker tick if one is due, else None.

        Call it after ``fill_markers`` at every marker tick: the scene (ship, sea, track)
        is due at the first marker tick of every ``markers.SCENE_PERIOD_S`` of sim time.
        """
        return self._markers.scene(sample.time_s, stamp(stamp_ns))

    def status(self, stamp_ns: int, sample: Sample, counts: Mapping[str, int], *,
               paused: bool = False, error: str = '', node_name: str = 'sim_node',
               real_time_factor: Optional[float] = None) -> DiagnosticArray:
        """
        Return the run's diagnostics at ``stamp_ns`` for the state of ``sample``.

        Times, water and heel are printed with ``repr`` (full precision); ``counts`` maps
        each topic to the number of messages published on it so far in this run.
        """
        return status_message(self.scenario, stamp_ns, sample, counts, paused=paused,
                              error=error, node_name=node_name,
                              real_time_factor=real_time_factor)


def _flag(value: bool) -> str:
    return 'true' if value else 'false'


def _seconds(value: Optional[float]) -> str:
    return '' if value is None else repr(float(value))


def status_message(scenario: Scenario, stamp_ns: int, sample: Sample,
                   counts: Mapping[str, int], *, paused: bool = False, error: str = '',
                   node_name: str = 'sim_node',
                   real_time_factor: Optional[float] = None) -> DiagnosticArray:
    """Return the diagnostics of a run (see ``SimMessages.status``)."""
    state = run_state(sample, error)
    t_s = sample.time_s
    if state == ERROR:
        level, text = DiagnosticStatus.ERROR, f'stopped: {error}'
    elif state == CAPSIZED:
        level = DiagnosticStatus.WARN
        text = (f'capsized at {sample.capsize_time_s:.2f} s '
                f'(|heel| {math.degrees(scenario.stop_heel_rad):.0f} deg)')
    elif state == FINISHED:
        level, text = DiagnosticStatus.OK, f'finished at {t_s:.2f} s'
    else:
        level, text = DiagnosticStatus.OK, f'running, t = {t_s:.2f} s'
    if paused:
        text += ', paused'
    heel = sample.state[PHI]
    key = StatusKey
    values = {
        key.SCENARIO: scenario.name,
        key.STATE: state,
        key.ERROR: error,
        key.PAUSED: _flag(paused),
        key.SIM_TIME: repr(stamp_ns / NANOSECONDS),
        key.MODEL_TIME: repr(t_s),
        key.CAPSIZED: _flag(sample.capsized),
        key.CAPSIZE_TIME: _seconds(sample.capsize_time_s),
        key.FINISHED: _flag(sample.finished),
        key.INGRESS_ACTIVE: _flag(sample.ingress_active),
        key.INGRESS_STOP_TIME: _seconds(sample.ingress_stop_s),
        key.WATER: repr(sample.state[MW]),
        key.HEEL_RAD: repr(heel),
        key.HEEL_DEG: f'{math.degrees(heel):.2f}',
        key.REAL_TIME_FACTOR: ('n/a' if real_time_factor is None
                               else f'{real_time_factor:.2f}'),
        **{f'{key.PUBLISHED_PREFIX}{topic}': str(count) for topic, count in counts.items()},
    }
    array = DiagnosticArray()
    array.header.stamp = stamp(stamp_ns)
    array.status = [DiagnosticStatus(
        level=level, name=node_name, message=text, hardware_id=scenario.name,
        values=[KeyValue(key=k, value=v) for k, v in values.items()])]
    return array


def status_values(array: DiagnosticArray) -> Dict[str, str]:
    """Return the key-value pairs of a status message built by ``status_message``."""
    return {pair.key: pair.value for pair in array.status[0].values} if array.status else {}
