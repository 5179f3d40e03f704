"""
ROS 2 node ``sim_node``: the Herald of Free Enterprise simulator and the sim-time clock.

    python -m herald_sim.ros.sim_node --ros-args -p scenario:=run02 -p real_time_factor:=0.0

It publishes what the run loop (``herald_sim.runtime.loop.RunLoop``) gives, tick by
tick (``rate_hz`` ticks per sim second, ``substeps`` integration steps each):
``/clock``, then the state at that time on odom, imu, heel, water_on_deck,
moments/{water,turning,restoring}, rudder_angle and analysis
(``herald_sim.ros.messages``), /tf where tf2_msgs is importable, the markers at about
10 Hz and ``/diagnostics`` once per sim second and whenever the state changes.  Stamps
are the scenario's sim-time origin (``time_origin``, else 0) plus the time from the
start.  Once the run is over (capsize or the scenario's end time) sim time stops:
nothing more is published until a reset or a new scenario.  A new run that starts
paused (start-up with ``start_paused``, a reset or a reload while paused) publishes its
diagnostics at t = 0 at once.  Whenever no diagnostics went out for
``DIAGNOSTICS_REPEAT_S`` of wall time (paused, after the end, or slow), the last one is
published again unchanged, so that monitors see the node alive.  With ``pause_at_s``
(set by the scenario player) it pauses at the first tick at or after that time, after
its clock and before its state, so that commands sent while paused act from exactly
that tick.

With ``real_time_factor`` > 0 a wall-clock timer drives the ticks: each tick has its
wall time on a schedule anchored at the last start, resumption or change of pace, and
every tick due is run (late ones are counted as missed), so that sim time keeps up
with the wall clock; with 0 the node runs ticks back to back in batches of about 10 ms,
spinning the executor between batches so that services and commands are served.  It
never runs more than ``PACING_WINDOW_TICKS`` ticks ahead of the sim time reported on
recorder/progress by a recorder (a tick that would waits, unless the recorder has
reported nothing for a second): DDS drops samples when a receiver falls behind and
cannot resend them once the history has moved on, so the recorder sets the pace and
the real-time factor is what the whole chain sustains (the pace is
``herald_sim.runtime.pacer.Pacer``, this node its run).  The first tick of a start or a
resumption waits until every subscriber the graph shows is matched, and, when the
player has set ``wait_for_recorders``, until that many recorders are: a recorder takes
the run from its first tick.  Commands are checked in
constant time; bad ones are counted in the diagnostics and logged at most once per
second per topic.
"""

from dataclasses import dataclass, fields, replace
import json
import math
from pathlib import Path
import threading
import time
from typing import Any, Callable, Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray
from herald_sim.config import load_scenario
from herald_sim.config.errors import clip, excerpt
from herald_sim.interface.exit_codes import ExitCode
from herald_sim.interface.frames import model_rudder_from_ros
from herald_sim.interface.topics import (
    CLOCK_TOPIC, COMMAND_QOS, DIAGNOSTICS_QOS, LIVE_TF, MARKERS_TOPIC, PACING_WINDOW_TICKS,
    PROGRESS_QOS, PROGRESS_TOPIC, RUDDER_CMD_TOPIC, SCENE_QOS, SCENE_TOPIC, SERVICE_QOS,
    SIM_TOPICS, STATE_TOPICS, STATUS_TOPIC, STREAM_QOS, TF_QOS, TF_TOPIC, TF_TYPE,
    THROTTLE_CMD_TOPIC)
from herald_sim.model.integrators import DEFAULT_INTEGRATOR, INTEGRATORS, integrators_text
from herald_sim.model.simulation import (
    check_run_settings, compile_kernel, Sample, Scenario, Simulator)
from herald_sim.ros.messages import compiling_status_message, RunCounters, SimMessages
from herald_sim.ros.node_main import (
    bound_teardown, declare_parameters, NodeHelp, parameter_error, ParameterTable, rejected,
    run_node, StopRequest)
from herald_sim.ros.qos import rclpy_qos
from herald_sim.ros.rclpy_compat import NamedRejectionsNode
from herald_sim.runtime.loop import ENDED, GATE, RunLoop, Sink
from herald_sim.runtime.pacer import Pacer, RECORDER_WAIT_S
from herald_sim.runtime.timeline import NANOSECONDS, to_ns
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult)
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.qos_overriding_options import QoSOverridingOptions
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
IDLE_SPIN_S = 0.1
PACING_WAIT_S = 0.001
DIAGNOSTICS_REPEAT_S = 0.5
"""The last diagnostics are published again after this long without any (wall time)."""
DIAGNOSTICS_CHECK_S = 0.25
WARN_PERIOD_S = 1.0
"""A warning about bad commands is logged at most once per second per topic."""
MAX_NAME_CHARS = 256
"""Longest frame id."""
MAX_AWAITED_RECORDERS = 16
RELOADS = ' Changing it reloads the scenario: a new run from t = 0.'
APPLIES_LIVE = ' Applies live.'
DEFAULT_SCENARIO = 'free_sailing'
"""The scenario of ``ros2 run herald_sim sim_node`` without parameters: the intact ship
at 18 kn, steered by rudder_cmd and throttle_cmd, for an hour of sim time."""
FIRST_COMPILE_ESTIMATE = '20 s to a minute on a 2-core machine'
PUBLISHED_QOS = {
    CLOCK_TOPIC: STREAM_QOS, **dict.fromkeys(STATE_TOPICS, STREAM_QOS), TF_TOPIC: TF_QOS,
    MARKERS_TOPIC: STREAM_QOS, SCENE_TOPIC: SCENE_QOS, STATUS_TOPIC: DIAGNOSTICS_QOS}
"""The QoS of every publication (``TF_TOPIC`` only where ``LIVE_TF``): the node creates
them with it and ``--help`` prints it.  Fixed: the recorder's no-drop guarantee rests on
them, and a reliable publisher serves best-effort subscribers too."""
SUBSCRIPTIONS = {RUDDER_CMD_TOPIC: (Float64, COMMAND_QOS, 'rad, > 0 port helm'),
                 THROTTLE_CMD_TOPIC: (Float64, COMMAND_QOS, '-1 to 1'),
                 PROGRESS_TOPIC: (Clock, PROGRESS_QOS, 'a recorder paces the ticks')}
"""Every subscription: (message type, QoS, what it takes); the node creates them from this
table and ``--help`` prints it."""
COMMAND_TOPICS = (RUDDER_CMD_TOPIC, THROTTLE_CMD_TOPIC)
"""Their QoS can be overridden (``qos_overrides.<topic>.subscription.*``): a controller
that publishes best effort needs a best-effort subscription."""
SERVICES = {'reset': (Trigger, 'the run again from t = 0 (a new run)'),
            'pause': (SetBool, 'true pauses, false resumes')}
"""The node's own services: (type, what it does), created from this table, in ``--help``."""


def _string(description: str, read_only: bool = False, constraints: str = ''
            ) -> ParameterDescriptor:
    return ParameterDescriptor(type=ParameterType.PARAMETER_STRING, description=description,
                               read_only=read_only, additional_constraints=constraints)


def _double(description: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE, description=description,
        additional_constraints='an integer is taken as the same double',
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high)])


REBUILD_PARAMETERS = ('model_file', 'scenario', 'overrides', 'rate_hz', 'substeps', 'integrator')
"""Changing one of these loads the scenario again and resets the simulator to t = 0."""


def _say_when_applied(table: ParameterTable) -> ParameterTable:
    """Return ``table``, each writable parameter's description saying when a change acts."""
    for name, (_, descriptor) in table.items():
        if not descriptor.read_only:
            descriptor.description += RELOADS if name in REBUILD_PARAMETERS else APPLIES_LIVE
    return table


FRAME_CONSTRAINTS = f'not empty, at most {MAX_NAME_CHARS} characters, no spaces'
PARAMETERS = _say_when_applied({
    'model_file': ('', _string("model file; '' is the packaged config/herald.yaml.",
                               constraints='a regular file of at most 1 MiB')),
    'scenario': (DEFAULT_SCENARIO, _string(
        f'scenario name or path to a scenario file; the default, {DEFAULT_SCENARIO}, is the '
        'intact ship at 18 kn for you to steer (rudder_cmd, throttle_cmd) for an hour of '
        "sim time; accident1987 and run01 to run12 are the accident and the paper's runs.",
        constraints='a name in config/scenarios or a path')),
    'overrides': ([], ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING_ARRAY,
        description='KEY=VALUE changes of the scenario, e.g. options.water_formula=box.',
        additional_constraints='at most 100 entries of at most 10000 characters')),
    'rate_hz': (50.0, _double('ticks per second of sim time.', 2.0, 1000.0)),
    'substeps': (1, ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER,
        description='integration steps per tick: dt = 1 / (rate_hz * substeps).',
        integer_range=[IntegerRange(from_value=1, to_value=100, step=1)])),
    'real_time_factor': (1.0, _double(
        'sim seconds per wall second; 0 runs free, as fast as the recorder allows.',
        0.0, 1000.0)),
    'integrator': (DEFAULT_INTEGRATOR, ParameterDescriptor(
        type=ParameterType.PARAMETER_STRING,
        description=f'integration method: {integrators_text()}.',
        additional_constraints='one of ' + ', '.join(INTEGRATORS))),
    'odom_frame': ('odom', _string('frame id of the fixed ENU frame.',
                                   constraints=FRAME_CONSTRAINTS)),
    'footprint_frame': ('base_footprint', _string(
        'frame id of the ship on the water plane (position and heading; REP-120).',
        constraints=FRAME_CONSTRAINTS)),
    'base_frame': ('base_link', _string('frame id of the ship (FLU, at G).',
                                        constraints=FRAME_CONSTRAINTS)),
    'pause_at_s': (-1.0, _double(
        'pause once at the first tick at or after this time from the start of the run, '
        'after its clock and before its state, so that commands sent while paused act from '
        'exactly that tick; it then returns to -1 (never).', -1.0, 1e6)),
    'wait_for_recorders': (0, ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER,
        description='the next start or resumption waits (at most '
                    f'{RECORDER_WAIT_S:g} s of wall time) until this many recorders (publishers '
                    'of recorder/progress) subscribe every topic, each matched; it then '
                    'returns to 0 (the player sets it with wait_for_recorder).',
        integer_range=[IntegerRange(from_value=0, to_value=MAX_AWAITED_RECORDERS, step=1)])),
    'start_paused': (False, ParameterDescriptor(
        type=ParameterType.PARAMETER_BOOL, read_only=True,
        description='start paused: only the diagnostics at t = 0 until pause is called '
                    'with false')),
    'stats_file': ('', _string("write tick statistics (JSON) here on exit; '' for none",
                               read_only=True)),
})
SIM_TIME_REASON = 'the simulator is the clock source: its use_sim_time must stay false'
FRAME_PARAMETERS = ('odom_frame', 'footprint_frame', 'base_frame')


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
    footprint_frame: str
    base_frame: str
    pause_at_s: float
    wait_for_recorders: int

    def check(self) -> None:
        """Raise a ConfigError naming the first setting that cannot work."""
        if self.integrator not in INTEGRATORS:
            raise parameter_error('sim_node', 'integrator', f'{excerpt(self.integrator)}: '
                                  f'expected one of {", ".join(INTEGRATORS)}')
        frames = [getattr(self, name) for name in FRAME_PARAMETERS]
        for name, frame in zip(FRAME_PARAMETERS, frames):
            if not frame or len(frame) > MAX_NAME_CHARS or any(c.isspace() for c in frame):
                raise parameter_error('sim_node', name, f'expected {FRAME_CONSTRAINTS}')
        if len(set(frames)) < len(frames):
            raise parameter_error('sim_node', 'base_frame',
                                  'odom_frame, footprint_frame and base_frame must differ')

    @property
    def dt_s(self) -> float:
        """Return the integration step, s."""
        return 1.0 / (self.rate_hz * self.substeps)

    def load(self) -> Scenario:
        """Load and validate the scenario with these settings (compiles nothing)."""
        scenario = load_scenario(self.scenario, Path(self.model_file) if self.model_file
                                 else None, self.overrides)
        try:
            check_run_settings(scenario, self.dt_s, self.integrator)
        except ValueError as error:  # the step count: rate_hz, substeps and t_end_s
            raise parameter_error('sim_node', 'rate_hz', str(error)) from None
        return scenario

    def build_simulator(self, scenario: Optional[Scenario] = None) -> Simulator:
        """Return a simulator of ``scenario`` (loaded if not given) at t = 0."""
        return Simulator(scenario or self.load(), self.dt_s, self.integrator)


SETTING_NAMES = tuple(f.name for f in fields(SimSettings))


class CommandCheck:
    """Counts and logs the bad commands of one topic, in constant time per message."""

    def __init__(self, node: Node, topic: str, counters: RunCounters) -> None:
        self.node = node
        self.topic = topic
        self.counters = counters
        self._next_warning = 0.0
        self._unlogged = 0

    def bad(self, value: float, rejected: bool) -> None:
        """Count a rejected (non-finite) or clamped command; warn at most once a second."""
        if rejected:
            self.counters.rejected_commands += 1
        else:
            self.counters.clamped_commands += 1
        self._unlogged += 1
        now = time.monotonic()
        if now >= self._next_warning:
            self._next_warning = now + WARN_PERIOD_S
            what = 'rejected: not finite' if rejected else 'out of range: clamped'
            self.node.get_logger().warning(
                f'{self.topic} {value!r} {what} ({self._unlogged} bad since the last warning; '
                f'{self.counters.rejected_commands} rejected, '
                f'{self.counters.clamped_commands} clamped in this run)')
            self._unlogged = 0


class SimNode(NamedRejectionsNode, Sink):
    """The simulator node (see the module docstring): a sink of its run loop."""

    def __init__(self, now_ns: Callable[[], int] = time.monotonic_ns, **node_options) -> None:
        """
        Check the parameters and the scenario; create the publishers; compile nothing.

        The subscriptions, the services (the parameter services too: no change can come
        before the node can apply it) and the run come with ``start``, once the model
        kernel is ready.  ``now_ns`` is the wall clock of the pace and the diagnostics'
        repetition (monotonic ns); ``node_options`` go to rclpy's ``Node`` (a context,
        parameter overrides).
        """
        super().__init__('sim_node', start_parameter_services=False, **node_options)
        self.now_ns = now_ns
        declare_parameters(self, PARAMETERS)
        if self.get_parameter('use_sim_time').value:
            raise parameter_error('sim_node', 'use_sim_time', SIM_TIME_REASON)
        self.settings = SimSettings(**{name: self._parameter(name) for name in SETTING_NAMES})
        self.settings.check()
        self.scenario = self.settings.load()
        """The scenario of the first run, checked before anything is compiled."""
        self.ready = False
        """Whether the kernel is ready and the node started (``start``)."""

        def publisher(msg_type, topic: str):
            return self.create_publisher(msg_type, topic, rclpy_qos(PUBLISHED_QOS[topic]))

        self._clock_publisher = publisher(Clock, CLOCK_TOPIC)
        self._state_publishers = {topic: publisher(STATE_TYPES[msgtype], topic)
                                  for topic, msgtype in STATE_TOPICS.items()}
        self._clock_name = self._clock_publisher.topic_name
        self._state_outlets = {topic: (publisher, publisher.topic_name)
                               for topic, publisher in self._state_publishers.items()}
        """Each state topic's publisher and resolved name (a name costs a call into rcl)."""
        self._tf_publisher = publisher(_tf_message_type(), TF_TOPIC) if LIVE_TF else None
        self._markers_publisher = publisher(MarkerArray, MARKERS_TOPIC)
        self._scene_publisher = publisher(MarkerArray, SCENE_TOPIC)
        self._status_publisher = publisher(DiagnosticArray, STATUS_TOPIC)
        self._timer: Optional[Timer] = None
        self.pacer = Pacer(self, PACING_WINDOW_TICKS, self.get_parameter('start_paused').value,
                           now_ns)
        """The pace of the ticks (this node is its ``PacedRun``)."""
        self._last_status: Optional[DiagnosticArray] = None
        self._last_status_ns = 0
        self.repeats = 0
        """Diagnostics published again unchanged (not counted as published)."""
        self.runs = 0
        self.create_timer(DIAGNOSTICS_CHECK_S, self._repeat_status)
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def report_compiling(self) -> None:
        """Publish the compiling status (repeated unchanged until the run begins)."""
        message = compiling_status_message(self.scenario.name, self.scenario.origin_ns,
                                           self.get_fully_qualified_name())
        self._status_publisher.publish(message)
        self._last_status, self._last_status_ns = message, self.now_ns()

    def start(self) -> None:
        """Subscribe, begin the first run, offer the services (the kernel is ready)."""
        callbacks = {RUDDER_CMD_TOPIC: self._on_rudder_command,
                     THROTTLE_CMD_TOPIC: self._on_throttle_command,
                     PROGRESS_TOPIC: self._on_progress}
        subscriptions = {}
        for topic, (msg_type, qos, _) in SUBSCRIPTIONS.items():
            overridable = (QoSOverridingOptions.with_default_policies()
                           if topic in COMMAND_TOPICS else None)
            subscriptions[topic] = self.create_subscription(
                msg_type, topic, callbacks[topic], rclpy_qos(qos),
                qos_overriding_options=overridable)
        self._progress = subscriptions[PROGRESS_TOPIC]
        handlers = {'reset': self._on_reset, 'pause': self._on_pause}
        for name, (srv_type, _) in SERVICES.items():
            self.create_service(srv_type, name, handlers[name], qos_profile=rclpy_qos(SERVICE_QOS))
        self._last_status = None
        self._start_run(self.settings.build_simulator(self.scenario))
        self._configure_pace()
        self._parameter_service = ParameterService(self)
        self.ready = True
        self.get_logger().info(
            f'scenario {self.sim.scenario.name}, {self.settings.rate_hz:g} Hz x '
            f'{self.settings.substeps}, real-time factor {self.settings.real_time_factor:g}'
            f'{", paused" if self.pacer.paused else ""}')

    def _parameter(self, name: str):
        value = self.get_parameter(name).value
        return tuple(value) if isinstance(value, list) else value

    # ---------------------------------------------------------------- parameters

    def _on_set_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        """Validate a change as a whole; apply all of it or nothing; never raise."""
        try:
            return self._apply(parameters)
        except Exception as error:  # noqa: B902 - nothing a caller sends may kill the node
            self.get_logger().error(f'parameter change failed: {type(error).__name__}')
            return rejected(f'the change failed ({type(error).__name__}); nothing changed')

    def _apply(self, parameters: List[Parameter]) -> SetParametersResult:
        if any(p.name == 'use_sim_time' and p.value for p in parameters):
            return rejected(SIM_TIME_REASON)
        changes: Dict[str, Any] = {p.name: tuple(p.value) if p.name == 'overrides' else p.value
                                   for p in parameters if p.name in SETTING_NAMES}
        settings = replace(self.settings, **changes)
        reloads = [name for name in REBUILD_PARAMETERS if name in changes]
        try:
            settings.check()
            sim = settings.build_simulator() if reloads else None
        except ValueError as error:
            reason = str(error)
            if reloads and not any(reason.startswith(f'sim_node parameters: {name}')
                                   for name in changes):  # a file or --set KEY error
                reason = f'{", ".join(reloads)}: {reason}'
            self.get_logger().warning(f'parameter change rejected: {clip(reason, 200)}',
                                      throttle_duration_sec=WARN_PERIOD_S)
            return rejected(reason)
        pace_changed = (settings.rate_hz, settings.real_time_factor) != (
            self.settings.rate_hz, self.settings.real_time_factor)
        frames_changed = any(getattr(settings, name) != getattr(self.settings, name)
                             for name in FRAME_PARAMETERS)
        self.settings = settings
        if sim is not None:
            self._start_run(sim)
            self.get_logger().info(f'{", ".join(reloads)} changed: scenario '
                                   f'{sim.scenario.name} reloaded, run {self.runs} from t = 0')
        elif frames_changed:
            self.messages = self._messages()
        if 'pause_at_s' in changes:
            self.loop.gate_ns = to_ns(settings.pause_at_s) if settings.pause_at_s >= 0 else None
        if pace_changed:
            self._configure_pace()
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- services, commands

    def _on_reset(self, _request, response):
        self.sim.reset()
        self._start_run(self.sim)
        response.success = True
        response.message = f'{self.sim.scenario.name} reset: run {self.runs} from t = 0'
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request, response):
        if request.data and not self.pacer.paused:
            self.pacer.set_paused(True, self.loop.stamp_ns)
            self.loop.report_status(paused=True)
        elif not request.data and self.pacer.paused:
            self.pacer.set_paused(False, self.loop.stamp_ns)
        response.success = True
        response.message = (f'{"paused" if self.pacer.paused else "running"} at '
                            f't = {self.loop.time_ns / NANOSECONDS:.3f} s')
        return response

    def _on_rudder_command(self, msg: Float64) -> None:
        rudder = msg.data
        if not math.isfinite(rudder):
            self._rudder_check.bad(rudder, rejected=True)
            return
        if abs(rudder) > self._rudder_limit_rad:
            self._rudder_check.bad(rudder, rejected=False)
            rudder = math.copysign(self._rudder_limit_rad, rudder)
        self.sim.set_rudder_command(model_rudder_from_ros(rudder))

    def _on_throttle_command(self, msg: Float64) -> None:
        throttle = msg.data
        if not math.isfinite(throttle):
            self._throttle_check.bad(throttle, rejected=True)
            return
        if abs(throttle) > 1.0:
            self._throttle_check.bad(throttle, rejected=False)
            throttle = math.copysign(1.0, throttle)
        self.sim.set_throttle(throttle)

    def _on_progress(self, msg: Clock) -> None:
        written_ns = msg.clock.sec * NANOSECONDS + msg.clock.nanosec - self.loop.origin_ns
        if 0 <= written_ns <= self.loop.time_ns:  # not from before a reset
            self.pacer.recorder_wrote(round(written_ns * self.settings.rate_hz / NANOSECONDS))

    # ---------------------------------------------------------------- the run

    def _messages(self) -> SimMessages:
        return SimMessages(self.sim.scenario, self.settings.odom_frame,
                           self.settings.base_frame, self.settings.footprint_frame)

    def _start_run(self, sim: Simulator) -> None:
        """
        Start a run of ``sim`` from its t = 0 (at start-up, after a reset or a reload).

        The run counter goes up; paused, the run's diagnostics at t = 0 go out at once.
        """
        self.sim = sim
        self.runs += 1
        self.counters = RunCounters(run=self.runs, missed_ticks=0)
        self._rudder_check = CommandCheck(self, RUDDER_CMD_TOPIC, self.counters)
        self._throttle_check = CommandCheck(self, THROTTLE_CMD_TOPIC, self.counters)
        self._rudder_limit_rad = sim.scenario.config.rudder.max_angle_rad
        self.messages = self._messages()
        self.loop = RunLoop(sim, self.settings.rate_hz, self.settings.substeps, [self])
        if self.settings.pause_at_s >= 0:
            self.loop.gate_ns = to_ns(self.settings.pause_at_s)
        self.published = dict.fromkeys(self._topic_names(), 0)
        """Messages published on each topic in this run (resolved names)."""
        self.pacer.start_run(self.loop.stamp_ns)
        if self.pacer.paused:
            self.loop.report_status(paused=True)

    def _own_publishers(self) -> list:
        return [self._clock_publisher, *self._state_publishers.values(),
                *([self._tf_publisher] if self._tf_publisher else []),
                self._markers_publisher, self._scene_publisher, self._status_publisher]

    def _topic_names(self):
        return [publisher.topic_name for publisher in self._own_publishers()]

    def tick(self) -> None:
        """Run one tick of the loop; pause at a gate, log the end of the run."""
        outcome = self.loop.run_tick()
        if outcome == GATE:
            self.set_parameters([Parameter('pause_at_s', value=-1.0)])
            self.pacer.set_paused(True, self.loop.stamp_ns)
            self.loop.report_status(paused=True)
        elif outcome == ENDED:
            self.pacer.run_ended()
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
        """Publish the clock of a tick (CDR bytes)."""
        self._clock_publisher.publish(self.messages.fill_clock(stamp_ns))
        self.published[self._clock_name] += 1

    def state(self, stamp_ns: int, sample: Sample) -> None:
        """Publish the state messages of a tick (CDR bytes; /tf where tf2_msgs exists)."""
        published = self.published
        for topic, data in self.messages.fill_state(sample).items():
            publisher, name = self._state_outlets[topic]
            publisher.publish(data)
            published[name] += 1
        if self._tf_publisher is not None:
            self._tf_publisher.publish(self.messages.fill_tf())
            self.published[self._tf_publisher.topic_name] += 1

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
        rtf = self.pacer.measured_rtf(stamp_ns, paused)
        self.counters.missed_ticks = self.pacer.missed_ticks
        message = self.messages.status(
            stamp_ns, sample, self.published, paused=paused, error=error,
            node_name=self.get_fully_qualified_name(), real_time_factor=rtf,
            counters=self.counters)
        self._status_publisher.publish(message)
        self._last_status, self._last_status_ns = message, self.now_ns()

    def _repeat_status(self) -> None:
        """Publish the last diagnostics again if none went out for DIAGNOSTICS_REPEAT_S."""
        now_ns = self.now_ns()
        if (self._last_status is not None
                and now_ns - self._last_status_ns >= DIAGNOSTICS_REPEAT_S * NANOSECONDS):
            self._status_publisher.publish(self._last_status)
            self._last_status_ns = now_ns
            self.repeats += 1

    # ---------------------------------------------------------------- pacing

    def _configure_pace(self) -> None:
        """Create the wall-clock timer of the current pace, or none when free-running."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        self.pacer.set_pace(self.settings.rate_hz, self.settings.real_time_factor)
        period_s = self.pacer.timer_period_s
        if period_s is not None:
            self._timer = self.create_timer(period_s, self.pacer.run_due)
        self.pacer.anchor()

    # PacedRun: what the pacer drives.
    @property
    def ended(self) -> bool:
        """Whether the run is over."""
        return self.loop.ended

    @property
    def tick_index(self) -> int:
        """Return the current tick of the run."""
        return self.loop.tick

    @property
    def next_tick(self) -> int:
        """Return the tick the next ``tick`` call publishes."""
        return self.loop.next_tick

    def restart_timer(self) -> None:
        """Start the wall-clock timer's period from now (none when free-running)."""
        if self._timer is not None:
            self._timer.reset()

    def warn(self, text: str) -> None:
        """Log a pacing warning, at most once per WARN_PERIOD_S."""
        self.get_logger().warning(text, throttle_duration_sec=WARN_PERIOD_S)

    def recorder_count(self) -> int:
        """Return how many recorders publish their progress."""
        return self._progress.get_publisher_count()

    @property
    def awaits_recorders(self) -> bool:
        """Whether the player named recorders to wait for (``wait_for_recorders``)."""
        return self.settings.wait_for_recorders > 0

    def subscribers_settled(self) -> None:
        """End the wait: ``wait_for_recorders`` returns to 0 (it held one start)."""
        if self.settings.wait_for_recorders:
            self.set_parameters([Parameter('wait_for_recorders', value=0)])

    def subscribers_connected(self) -> bool:
        """
        Whether every recorder subscribes to every stream topic, each subscriber matched.

        Every recorder (a publisher of recorder/progress), at least
        ``wait_for_recorders`` of them, must subscribe to every topic of the node, and
        every subscription the ROS graph shows there must be matched by DDS (the graph and
        DDS learn of a new subscriber separately).
        """
        def nodes(infos) -> set:
            return {(info.node_name, info.node_namespace) for info in infos}

        recorders = nodes(self.get_publishers_info_by_topic(self._progress.topic_name))
        if len(recorders) < self.settings.wait_for_recorders:
            return False
        for publisher in self._own_publishers():
            subscribers = self.get_subscriptions_info_by_topic(publisher.topic_name)
            if publisher.get_subscription_count() < len(subscribers) or \
                    not recorders <= nodes(subscribers):
                return False
        return True

    # ---------------------------------------------------------------- statistics

    def statistics(self) -> dict:
        """Return the statistics of this run: counts, real-time factor, lateness, misses."""
        sim_time_s = self.loop.time_ns / NANOSECONDS
        running_s = self.pacer.running_ns() / NANOSECONDS
        stats = {
            'scenario': self.sim.scenario.name, 'run': self.runs,
            'rate_hz': self.settings.rate_hz,
            'real_time_factor_setting': self.settings.real_time_factor,
            'ticks': self.loop.next_tick, 'sim_time_s': sim_time_s,
            'running_wall_s': running_s,
            'real_time_factor': sim_time_s / running_s if running_s > 0 else None,
            'tick_work_wall_s': self.pacer.busy_ns / NANOSECONDS,
            'missed_ticks': self.pacer.missed_ticks,
            'rejected_commands': self.counters.rejected_commands,
            'clamped_commands': self.counters.clamped_commands,
            'diagnostics_repeats': self.repeats,
            'process_cpu_s': time.process_time(), 'published': dict(self.published),
        }
        lateness_ms = self.pacer.lateness_ms()
        if lateness_ms is not None:
            stats['tick_lateness_ms'] = lateness_ms
        return stats

    def log_counts(self) -> None:
        """Log how many messages were published on each topic in this run."""
        self.get_logger().info(
            f'published {sum(self.published.values())} messages: '
            + ', '.join(f'{topic} {count}' for topic, count in self.published.items()))


def _tf_message_type():
    from tf2_msgs.msg import TFMessage  # a ROS 2 install only (LIVE_TF)

    return TFMessage


def spin(node: SimNode, executor: Executor, stop: StopRequest) -> None:
    """
    Serve the node until a stop is requested, running free when so configured.

    An exception in a callback is logged and the node carries on: no call a remote
    caller makes may end the simulator.
    """
    while not stop:
        try:
            pacer = node.pacer
            if pacer.free_running and pacer.running:
                executor.spin_once(timeout_sec=0.0 if pacer.may_tick() else PACING_WAIT_S)
                pacer.run_batch()
            else:
                executor.spin_once(timeout_sec=IDLE_SPIN_S)
        except Exception as error:  # noqa: B902 - logged; the node goes on
            node.get_logger().error(f'a callback failed and was skipped: '
                                    f'{type(error).__name__}: {str(error)[:200]}',
                                    throttle_duration_sec=WARN_PERIOD_S)


class KernelCompile:
    """
    The model kernel compiled (or loaded from numba's cache) in a worker thread.

    The node is in the graph meanwhile: its publishers exist and it says that it is
    compiling, so that no peer takes it for absent or dead.  A daemon thread: a stop
    signal during the compile ends the process without waiting for it.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.error: Optional[BaseException] = None
        self.compiling = threading.Event()
        """Set when numba starts compiling (not when it loads its cache)."""
        self.started = time.monotonic()
        self._thread = threading.Thread(target=self._compile, args=(scenario,),
                                        name='kernel-compile', daemon=True)
        self._thread.start()

    def _compile(self, scenario: Scenario) -> None:
        try:
            compile_kernel(scenario, self.compiling.set)
        except BaseException as error:  # noqa: B902 - raised again in the main thread
            self.error = error

    def done(self) -> bool:
        """Whether the compile is over (successful or not)."""
        return not self._thread.is_alive()


def wait_for_kernel(node: SimNode, executor: Executor, stop: StopRequest) -> bool:
    """
    Serve the node while the kernel compiles; return whether it is ready (False: stopped).

    A kernel that numba compiles, rather than loads from its cache (a new install, or
    a cache numba could not write), is logged in one line and published as the node's
    status, repeated until the run begins.
    """
    kernel = KernelCompile(node.scenario)
    noticed = False
    while not kernel.done():
        if stop:
            return False
        if not noticed and kernel.compiling.is_set():
            noticed = True
            node.get_logger().info(
                f'compiling the model kernel ({FIRST_COMPILE_ESTIMATE}, once: numba caches '
                'it); the services and the first tick follow')
            node.report_compiling()
        executor.spin_once(timeout_sec=IDLE_SPIN_S)
    if kernel.error is not None:
        raise kernel.error
    if noticed:
        node.get_logger().info(
            f'model kernel compiled in {time.monotonic() - kernel.started:.1f} s')
    return True


def _run(stop: StopRequest) -> int:
    node = SimNode()
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        if wait_for_kernel(node, executor, stop):
            node.start()
            spin(node, executor, stop)
    finally:
        bound_teardown()
        executor.shutdown()
        if node.ready:
            node.log_counts()
            stats_file = node.get_parameter('stats_file').value
            if stats_file:
                Path(stats_file).write_text(json.dumps(node.statistics(), indent=2) + '\n')
        node.destroy_node()
    return ExitCode.OK


def type_name(interface_type: type) -> str:
    """Return the ROS name of a message or service class, e.g. std_msgs/msg/Float64."""
    package, kind = interface_type.__module__.split('.')[:2]
    return f'{package}/{kind}/{interface_type.__name__}'


HELP = NodeHelp(
    usage='sim_node [--help] [--ros-args -p NAME:=VALUE ...]',
    summary='The Herald of Free Enterprise simulator and the sim-time clock (/clock).',
    parameters=PARAMETERS,
    publishes=[(topic, SIM_TOPICS.get(topic, TF_TYPE), qos.describe() + (
        ', where tf2_msgs is installed' if topic == TF_TOPIC else ''))
        for topic, qos in PUBLISHED_QOS.items()],
    subscribes=[(topic, type_name(msg_type), f'{what}; {qos.describe()}')
                for topic, (msg_type, qos, what) in SUBSCRIPTIONS.items()],
    services=[(name, type_name(srv_type), what) for name, (srv_type, what) in SERVICES.items()],
    notes=[f'Without parameters it sails {DEFAULT_SCENARIO} until stopped: -p '
           'scenario:=accident1987 replays the accident, -p scenario:=run02 a run of the '
           'paper.',
           'The QoS of the command subscriptions can be overridden (history, depth, '
           'reliability), e.g. for a best-effort controller:',
           '  -p qos_overrides./rudder_cmd.subscription.reliability:=best_effort',
           'On a new install the first start compiles the model kernel '
           f'({FIRST_COMPILE_ESTIMATE}): the status on /diagnostics says "compiling" and '
           'the services come once it is ready.'])


def main(args: Optional[list] = None) -> int:
    """Run the simulator node until SIGINT or SIGTERM."""
    return run_node('sim_node', _run, args, HELP)


if __name__ == '__main__':
    raise SystemExit(main())
