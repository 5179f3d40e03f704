"""
ROS 2 node ``sim_node``: the Herald of Free Enterprise simulator and the sim-time clock.

    python -m herald_sim.ros.sim_node --ros-args -p scenario:=run02 -p real_time_factor:=0.0

It publishes what the run loop (``herald_sim.runtime.loop.RunLoop``) gives, tick by
tick (``rate_hz`` ticks per sim second, ``substeps`` integration steps each):
``/clock``, then the state at that time on odom, imu, heel, water_on_deck,
moments/{water,turning,restoring}, rudder_angle and analysis
(``herald_sim.ros.messages``), the markers at about 10 Hz and ``status`` once per sim
second and whenever the state changes.  Once the run is over (capsize or the
scenario's end time) sim time stops: nothing more is published until a reset or a
new scenario.  Paused, it publishes nothing; pausing publishes a status.  With
``pause_at_s`` (set by the scenario player) it pauses at the first tick at or after
that time, after its clock and before its state, so that commands sent while paused
act from exactly that tick.

With ``real_time_factor`` > 0 a wall-clock timer drives the ticks (its lateness is
measured); with 0 the node runs ticks back to back in batches of about a millisecond,
spinning the executor between batches so that services and commands are served.
It never runs more than ``PACING_WINDOW_TICKS`` ticks ahead of the sim time reported
on recorder/progress by a recorder (a tick that would is skipped or waits): DDS
drops samples when a receiver falls behind and cannot resend them once the history
has moved on, so the recorder sets the pace and the real-time factor is what the
whole chain sustains.
"""

from dataclasses import dataclass, fields, replace
import json
import math
from pathlib import Path
import time
from typing import Any, Dict, Optional

from diagnostic_msgs.msg import DiagnosticArray
from herald_sim.config import load_scenario
from herald_sim.model.integrators import INTEGRATORS
from herald_sim.model.simulation import Sample, Simulator
from herald_sim.ros.frames import model_rudder_from_ros
from herald_sim.ros.interface import (
    CLOCK_TOPIC, COMMAND_QOS, MARKERS_TOPIC, PROGRESS_TOPIC, RUDDER_CMD_TOPIC, SCENE_QOS,
    SCENE_TOPIC, STATE_TOPICS, STATUS_TOPIC, STREAM_QOS, THROTTLE_CMD_TOPIC)
from herald_sim.ros.messages import SimMessages
from herald_sim.ros.node_main import (
    declare_parameters, parameter_error, rejected, run_node, StopRequest)
from herald_sim.ros.qos import rclpy_qos
from herald_sim.runtime.loop import ENDED, GATE, RunLoop, Sink
from herald_sim.runtime.timeline import NANOSECONDS, to_ns
from nav_msgs.msg import Odometry
import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult)
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

STATE_TYPES = {'nav_msgs/msg/Odometry': Odometry, 'sensor_msgs/msg/Imu': Imu,
               'std_msgs/msg/Float64': Float64,
               'std_msgs/msg/Float64MultiArray': Float64MultiArray}
"""The rclpy classes of the state topics' types."""
FREE_RUN_BATCH_S = 0.001
"""Wall time of ticks run back to back between two turns of the executor."""
IDLE_SPIN_S = 0.1
PACING_WINDOW_TICKS = 50
"""Lead allowed over the recorders' progress: 50 ticks of about 10 messages stay within
Fast DDS's shared-memory port queue (512) and far below the history depth."""
PACING_WAIT_S = 0.001
LATENESS_SAMPLES = 1 << 16
WARN_PERIOD_S = 1.0
"""Repeated warnings about bad commands are logged at most once per second."""


def _string(description: str, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(type=ParameterType.PARAMETER_STRING, description=description,
                               read_only=read_only)


PARAMETERS = {
    'model_file': ('', _string("model file; '' is the packaged config/herald.yaml")),
    'scenario': ('run02', _string('scenario name (run02) or path to a scenario file')),
    'overrides': ([], ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING_ARRAY,
        description='KEY=VALUE changes of the scenario, e.g. options.water_formula=box')),
    'rate_hz': (50.0, ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE, description='ticks per second of sim time',
        floating_point_range=[FloatingPointRange(from_value=2.0, to_value=1000.0)])),
    'substeps': (1, ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER,
        description='integration steps per tick: dt = 1 / (rate_hz * substeps)',
        integer_range=[IntegerRange(from_value=1, to_value=100, step=1)])),
    'real_time_factor': (1.0, ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        description='sim seconds per wall second; 0 runs free, as fast as possible',
        floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)])),
    'integrator': ('rk4', ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING, description='integration method',
        additional_constraints='one of ' + ', '.join(INTEGRATORS))),
    'odom_frame': ('odom', _string('frame id of the fixed ENU frame')),
    'base_frame': ('base_link', _string('frame id of the ship (FLU, at G)')),
    'pause_at_s': (-1.0, ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        description='pause once at the first tick at or after this time from the start of '
                    'the run, after its clock and before its state, so that commands sent '
                    'while paused act from exactly that tick; it then returns to -1 (never)',
        floating_point_range=[FloatingPointRange(from_value=-1.0, to_value=1e6)])),
    'start_paused': (False, ParameterDescriptor(
        type=ParameterType.PARAMETER_BOOL, read_only=True,
        description='start paused (publish nothing until pause is called with false)')),
    'stats_file': ('', _string("write tick statistics (JSON) here on exit; '' for none",
                               read_only=True)),
}
SIM_TIME_REASON = 'the simulator is the clock source: its use_sim_time must stay false'
REBUILD_PARAMETERS = ('model_file', 'scenario', 'overrides', 'rate_hz', 'substeps', 'integrator')
"""Changing one of these loads the scenario again and resets the simulator to t = 0."""


@dataclass(frozen=True)
class SimSettings:
    """The run-time parameters of the node, validated together."""

    model_file: str
    scenario: str
    overrides: tuple
    rate_hz: float
    substeps: int
    real_time_factor: float
    integrator: str
    odom_frame: str
    base_frame: str
    pause_at_s: float

    def check(self) -> None:
        """Raise a ConfigError naming the first setting that cannot work."""
        if self.integrator not in INTEGRATORS:
            raise parameter_error('sim_node', 'integrator', f'{self.integrator!r}: expected '
                                  f'one of {INTEGRATORS}')
        for name in ('odom_frame', 'base_frame'):
            if not getattr(self, name):
                raise parameter_error('sim_node', name, 'must not be empty')
        if self.odom_frame == self.base_frame:
            raise parameter_error('sim_node', 'base_frame', 'must differ from odom_frame')

    def build_simulator(self) -> Simulator:
        """Load and validate the scenario; return a simulator at t = 0."""
        scenario = load_scenario(self.scenario, Path(self.model_file) if self.model_file
                                 else None, self.overrides)
        try:
            return Simulator(scenario, 1.0 / (self.rate_hz * self.substeps), self.integrator)
        except ValueError as error:  # the step count: rate_hz, substeps and t_end_s
            raise parameter_error('sim_node', 'rate_hz', str(error)) from None


SETTING_NAMES = tuple(f.name for f in fields(SimSettings))


class SimNode(Node, Sink):
    """The simulator node (see the module docstring): a sink of its run loop."""

    def __init__(self) -> None:
        super().__init__('sim_node')
        declare_parameters(self, PARAMETERS)
        if self.get_parameter('use_sim_time').value:
            raise parameter_error('sim_node', 'use_sim_time', SIM_TIME_REASON)
        self.settings = SimSettings(**{name: self._parameter(name) for name in SETTING_NAMES})
        self.settings.check()
        stream_qos = rclpy_qos(STREAM_QOS)
        self._clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, stream_qos)
        self._state_publishers = {
            topic: self.create_publisher(STATE_TYPES[msgtype], topic, stream_qos)
            for topic, msgtype in STATE_TOPICS.items()}
        self._markers_publisher = self.create_publisher(MarkerArray, MARKERS_TOPIC, stream_qos)
        self._scene_publisher = self.create_publisher(MarkerArray, SCENE_TOPIC,
                                                      rclpy_qos(SCENE_QOS))
        self._status_publisher = self.create_publisher(DiagnosticArray, STATUS_TOPIC,
                                                       stream_qos)
        command_qos = rclpy_qos(COMMAND_QOS)
        self.create_subscription(Float64, RUDDER_CMD_TOPIC, self._on_rudder_command,
                                 command_qos)
        self.create_subscription(Float64, THROTTLE_CMD_TOPIC, self._on_throttle_command,
                                 command_qos)
        self._progress = self.create_subscription(Clock, PROGRESS_TOPIC, self._on_progress,
                                                  command_qos)
        self.create_service(Trigger, 'reset', self._on_reset)
        self.create_service(SetBool, 'pause', self._on_pause)
        self.paused = self.get_parameter('start_paused').value
        self._timer: Optional[Timer] = None
        self._written_ticks = -1
        self._lateness_ns = np.zeros(LATENESS_SAMPLES)
        self._start_run(self.settings.build_simulator())
        self._configure_loop()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f'scenario {self.sim.scenario.name}, {self.settings.rate_hz:g} Hz x '
            f'{self.settings.substeps}, real-time factor {self.settings.real_time_factor:g}'
            f'{", paused" if self.paused else ""}')

    def _parameter(self, name: str):
        value = self.get_parameter(name).value
        return tuple(value) if isinstance(value, list) else value

    # ---------------------------------------------------------------- parameters

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate a change as a whole; apply all of it or nothing."""
        if any(p.name == 'use_sim_time' and p.value for p in parameters):
            return rejected(SIM_TIME_REASON)
        changes: Dict[str, Any] = {p.name: tuple(p.value) if p.name == 'overrides' else p.value
                                   for p in parameters if p.name in SETTING_NAMES}
        settings = replace(self.settings, **changes)
        try:
            settings.check()
            sim = (settings.build_simulator()
                   if any(name in changes for name in REBUILD_PARAMETERS) else None)
        except ValueError as error:
            self.get_logger().warning(f'parameter change rejected: {error}')
            return rejected(str(error))
        loop_changed = (settings.rate_hz, settings.real_time_factor) != (
            self.settings.rate_hz, self.settings.real_time_factor)
        frames_changed = (settings.odom_frame, settings.base_frame) != (
            self.settings.odom_frame, self.settings.base_frame)
        self.settings = settings
        if sim is not None:
            self._start_run(sim)
            self.get_logger().info(f'scenario {sim.scenario.name} loaded, t = 0')
        elif frames_changed:
            self.messages = SimMessages(self.sim.scenario, settings.odom_frame,
                                        settings.base_frame)
        if 'pause_at_s' in changes:
            self.loop.gate_ns = to_ns(settings.pause_at_s) if settings.pause_at_s >= 0 else None
        if loop_changed:
            self._configure_loop()
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- services, commands

    def _on_reset(self, _request, response):
        self.sim.reset()
        self._start_run(self.sim)
        response.success = True
        response.message = f'{self.sim.scenario.name} reset to t = 0'
        return response

    def _on_pause(self, request, response):
        if request.data and not self.paused:
            self._set_paused(True)
            self.loop.report_status(paused=True)
        elif not request.data and self.paused:
            self._set_paused(False)
        response.success = True
        response.message = (f'{"paused" if self.paused else "running"} at '
                            f't = {self.loop.time_ns / NANOSECONDS:.3f} s')
        return response

    # The two handlers stay separate: rclpy throttles a warning per call site, so a
    # shared helper would let bad rudder commands hide bad throttle commands.
    def _on_rudder_command(self, msg: Float64) -> None:
        rudder = msg.data
        if not math.isfinite(rudder):
            self.get_logger().warning(f'rudder_cmd {rudder!r} rejected: not finite',
                                      throttle_duration_sec=WARN_PERIOD_S)
            return
        limit = self.sim.scenario.config.rudder.max_angle_rad
        if abs(rudder) > limit:
            self.get_logger().warning(
                f'rudder_cmd {math.degrees(rudder):g} deg beyond the rudder limit '
                f'{math.degrees(limit):.0f} deg: saturated', throttle_duration_sec=WARN_PERIOD_S)
            rudder = math.copysign(limit, rudder)
        self.sim.set_rudder_command(model_rudder_from_ros(rudder))

    def _on_throttle_command(self, msg: Float64) -> None:
        throttle = msg.data
        if not math.isfinite(throttle):
            self.get_logger().warning(f'throttle_cmd {throttle!r} rejected: not finite',
                                      throttle_duration_sec=WARN_PERIOD_S)
            return
        if abs(throttle) > 1.0:
            self.get_logger().warning(f'throttle_cmd {throttle:g} clamped to [-1, 1]',
                                      throttle_duration_sec=WARN_PERIOD_S)
            throttle = math.copysign(1.0, throttle)
        self.sim.set_throttle(throttle)

    def _on_progress(self, msg: Clock) -> None:
        written_ns = msg.clock.sec * NANOSECONDS + msg.clock.nanosec - self.loop.origin_ns
        if written_ns <= self.loop.time_ns:  # not from before a reset
            self._written_ticks = max(self._written_ticks,
                                      round(written_ns * self.settings.rate_hz / NANOSECONDS))

    # ---------------------------------------------------------------- the run

    def _start_run(self, sim: Simulator) -> None:
        """Start a run of ``sim`` from its t = 0 (at start-up, after a reset or a reload)."""
        self.sim = sim
        self.messages = SimMessages(sim.scenario, self.settings.odom_frame,
                                    self.settings.base_frame)
        self.loop = RunLoop(sim, self.settings.rate_hz, self.settings.substeps, [self])
        if self.settings.pause_at_s >= 0:
            self.loop.gate_ns = to_ns(self.settings.pause_at_s)
        self.published = dict.fromkeys(self._topic_names(), 0)
        """Messages published on each topic in this run (resolved names)."""
        now_ns = time.monotonic_ns()
        self._rtf_reference = (0, now_ns)
        self._running_since_ns = now_ns
        self._running_ns = 0
        self._busy_ns = 0
        self._timer_ticks = 0
        self._written_ticks = -1

    def _topic_names(self):
        publishers = [self._clock_publisher, *self._state_publishers.values(),
                      self._markers_publisher, self._scene_publisher, self._status_publisher]
        return [publisher.topic_name for publisher in publishers]

    @property
    def running(self) -> bool:
        """Whether ticks are due: not paused and the run not over."""
        return not self.paused and not self.loop.ended

    def tick(self) -> None:
        """Run one tick of the loop; pause at a gate, log the end of the run."""
        outcome = self.loop.run_tick()
        if outcome == GATE:
            self.set_parameters([Parameter('pause_at_s', value=-1.0)])
            self._set_paused(True)
            self.loop.report_status(paused=True)
        elif outcome == ENDED:
            sample = self.loop.last_sample
            if self.loop.error:
                self.get_logger().error(f'{self.loop.error}; stopped (reset or reload to '
                                        'continue)')
            elif sample is not None:
                self.get_logger().info(
                    f'run over at t = {sample.time_s:.2f} s '
                    f'({"capsized" if sample.capsized else "end time"}): sim time stops')

    # Sink: what the loop gives is published.
    def clock(self, stamp_ns: int) -> None:
        """Publish the clock of a tick."""
        self._clock_publisher.publish(self.messages.fill_clock(stamp_ns))
        self.published[self._clock_publisher.topic_name] += 1

    def state(self, stamp_ns: int, sample: Sample) -> None:
        """Publish the state messages of a tick."""
        for topic, msg in self.messages.fill_state(sample).items():
            publisher = self._state_publishers[topic]
            publisher.publish(msg)
            self.published[publisher.topic_name] += 1

    def markers(self, stamp_ns: int, sample: Sample) -> None:
        """Publish the markers."""
        self._markers_publisher.publish(self.messages.fill_markers(stamp_ns, sample))
        self.published[self._markers_publisher.topic_name] += 1
        scene = self.messages.fill_scene(stamp_ns, sample)
        if scene is not None:
            self._scene_publisher.publish(scene)
            self.published[self._scene_publisher.topic_name] += 1

    def status(self, stamp_ns: int, sample: Sample, paused: bool, error: str) -> None:
        """Publish the status, with the counts and the wall-clock real-time factor."""
        self.published[self._status_publisher.topic_name] += 1
        reference_stamp_ns, reference_wall_ns = self._rtf_reference
        now_ns = time.monotonic_ns()
        wall_ns = now_ns - reference_wall_ns
        rtf = (stamp_ns - reference_stamp_ns) / wall_ns if wall_ns > 0 and not paused else None
        self._rtf_reference = (stamp_ns, now_ns)
        self._status_publisher.publish(self.messages.status(
            stamp_ns, sample, self.published, paused=paused, error=error,
            node_name=self.get_fully_qualified_name(), real_time_factor=rtf))

    # ---------------------------------------------------------------- pacing

    def _set_paused(self, paused: bool) -> None:
        now_ns = time.monotonic_ns()
        if paused:
            self._running_ns += now_ns - self._running_since_ns
        else:
            self._running_since_ns = now_ns
            self._rtf_reference = (self.loop.stamp_ns, now_ns)
        self.paused = paused

    @property
    def free_running(self) -> bool:
        """Whether ticks run back to back (real_time_factor 0)."""
        return self.settings.real_time_factor == 0.0

    def _configure_loop(self) -> None:
        """Create the wall-clock timer of the current rate, or none when free-running."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if not self.free_running:
            self._timer_period_ns = round(
                NANOSECONDS / (self.settings.rate_hz * self.settings.real_time_factor))
            self._timer = self.create_timer(self._timer_period_ns / NANOSECONDS, self._on_timer)

    def _on_timer(self) -> None:
        if not self.running or not self.recorders_keep_up() or self._timer is None:
            return
        lateness_ns = self._timer_period_ns - self._timer.time_until_next_call()
        self._lateness_ns[self._timer_ticks % LATENESS_SAMPLES] = lateness_ns
        self._timer_ticks += 1
        start = time.monotonic_ns()
        self.tick()
        self._busy_ns += time.monotonic_ns() - start

    def recorders_keep_up(self) -> bool:
        """Whether a tick may go now: no recorder, or it is close enough behind."""
        return (self._progress.get_publisher_count() == 0
                or self.loop.tick - self._written_ticks <= PACING_WINDOW_TICKS)

    def run_free(self) -> None:
        """Run ticks back to back for about FREE_RUN_BATCH_S of wall time, paced."""
        start = time.monotonic_ns()
        deadline = start + FREE_RUN_BATCH_S * NANOSECONDS
        while self.running and self.recorders_keep_up() and time.monotonic_ns() < deadline:
            self.tick()
        self._busy_ns += time.monotonic_ns() - start

    # ---------------------------------------------------------------- statistics

    def statistics(self) -> dict:
        """Return the statistics since the last reset: counts, real-time factor, lateness."""
        running_ns = self._running_ns
        if not self.paused:
            running_ns += time.monotonic_ns() - self._running_since_ns
        sim_time_s = self.loop.time_ns / NANOSECONDS
        running_s = running_ns / NANOSECONDS
        stats = {
            'scenario': self.sim.scenario.name, 'rate_hz': self.settings.rate_hz,
            'real_time_factor_setting': self.settings.real_time_factor,
            'ticks': self.loop.tick, 'sim_time_s': sim_time_s, 'running_wall_s': running_s,
            'real_time_factor': sim_time_s / running_s if running_s > 0 else None,
            'tick_work_wall_s': self._busy_ns / NANOSECONDS,
            'process_cpu_s': time.process_time(), 'published': dict(self.published),
        }
        samples = min(self._timer_ticks, LATENESS_SAMPLES)
        if samples:
            lateness_ms = self._lateness_ns[:samples] / 1e6
            stats['timer_lateness_ms'] = {
                'samples': samples, 'p50': float(np.percentile(lateness_ms, 50)),
                'p99': float(np.percentile(lateness_ms, 99)), 'max': float(lateness_ms.max())}
        return stats

    def log_counts(self) -> None:
        """Log how many messages were published on each topic in this run."""
        self.get_logger().info(
            f'published {sum(self.published.values())} messages: '
            + ', '.join(f'{topic} {count}' for topic, count in self.published.items()))


def spin(node: SimNode, stop: StopRequest) -> None:
    """Serve the node until a stop is requested, running free when so configured."""
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while not stop:
            if node.free_running and node.running:
                executor.spin_once(
                    timeout_sec=0.0 if node.recorders_keep_up() else PACING_WAIT_S)
                node.run_free()
            else:
                executor.spin_once(timeout_sec=IDLE_SPIN_S)
    finally:
        executor.shutdown()


def _run(stop: StopRequest) -> int:
    node = SimNode()
    try:
        spin(node, stop)
    finally:
        node.log_counts()
        stats_file = node.get_parameter('stats_file').value
        if stats_file:
            Path(stats_file).write_text(json.dumps(node.statistics(), indent=2) + '\n')
        node.destroy_node()
    return 0


def main(args: Optional[list] = None) -> int:
    """Run the simulator node until SIGINT or SIGTERM."""
    return run_node('sim_node', _run, args)


if __name__ == '__main__':
    raise SystemExit(main())
