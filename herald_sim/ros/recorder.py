"""
ROS 2 node ``recorder``: write the simulator's topics into a rosbag2 (MCAP) bag.

    python -m herald_sim.ros.recorder --ros-args -p output:=bags/run02

It first claims ``output`` by creating the directory, so that an existing bag or a
second recorder of the same output is refused at once, before discovery.  It then waits
until every topic of ``topics`` has a publisher, except the player's scenario/events
and /rosout (subscribed with the QoS they are always offered with, so that a simulator
without a player is recorded and a player that comes later is heard), takes each
one's type and offered QoS from the graph, and subscribes raw (the CDR bytes are
written unchanged) with the offered reliability and durability and a keep-all
history.  It also records the /rosout entries of the herald nodes (``HERALD_NODES``,
by logger name), and /tf: the simulator's own where tf2_msgs exists (a real Jazzy
install, where sim_node publishes it), else derived from odom by the bag writer; never
both.

Once DDS has matched each of its subscriptions to the simulator's publishers it creates
its recorder/progress publisher: the sign that it is ready, which the player and the
simulator wait for before the run's first tick.

This node is the shell: it takes messages in batches through a wait set, with their
DDS message info, and hands them to ``herald_sim.bags.recording.Recording``, which
decides their order, their log times (sim time), which diagnostics are written, what
counts as a drop and when the recording ends (read its docstring).  After each batch
the newest sim time written goes out on recorder/progress, which paces the simulator.
The bag is written in chunks of at most half a second (``herald_sim.bags.writer``): a
killed recorder loses no more, and ``herald-sim bag recover`` completes what it left.

It ends, closing the bag, with exit code:

- 0 on 'end' on scenario/events, or, when no player takes part (scenario/events never
  had a publisher), at the end of the simulator's run (capsized, finished, error), once
  everything in flight is written; or on SIGINT / SIGTERM: the bag is complete;
- 1 if the bag holds fewer messages than the simulator published since the first
  diagnostics recorded, if the simulator is dead (no diagnostics and no /clock for
  ``dead_timeout_s`` of wall time; a paused simulator repeats its diagnostics), or if
  the bag cannot be written (a full disk: the bag is closed without its last chunks,
  or left for ``herald-sim bag recover``), or if the player left the graph before its
  'end' while the simulator is paused or its run over (for ``dead_timeout_s``: no one
  will resume it);
- 2 on bad parameters, an existing ``output`` among them;
- 3 when a new run begins (the ``run`` counter of the diagnostics changes, /clock
  jumps back, or a second publisher of the simulator's topics appears): the bag holds
  the first run up to that moment, and nothing of the second.
"""

from contextlib import ExitStack
import functools
from importlib import import_module
from pathlib import Path
import time
from typing import Dict, List, Optional, Tuple

from herald_sim.bags.recording import (
    CLOCK, CLOCK_TIME, Ending, Feed, HEADER, PROGRESS_PERIOD_S, Recording,
    scenario_custom_data, Timeouts)
from herald_sim.bags.writer import BagExistsError, BagWriter
from herald_sim.interface.exit_codes import ExitCode
from herald_sim.interface.topics import (
    CLOCK_TOPIC, COMPRESSIONS, EVENTS_QOS, EVENTS_TOPIC, EVENTS_TYPE, LIVE_TF,
    PROGRESS_QOS, PROGRESS_TOPIC, QosProfile, RECORDED_TOPICS, ROSOUT_QOS,
    ROSOUT_TOPIC, ROSOUT_TYPE, SIM_TOPICS, STATUS_TOPIC, TF_TOPIC)
from herald_sim.ros.node_main import (
    bound_teardown, declare_parameters, DOUBLE, NodeError, NodeHelp, parameter_error,
    read_once, run_node, StopRequest, STRING, STRINGS)
from herald_sim.ros.qos import rclpy_qos
from herald_sim.ros.rclpy_compat import SubscriptionWait, take_serialized
from herald_sim.runtime.timeline import NANOSECONDS
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosgraph_msgs.msg import Clock

EXIT_CODES = {Ending.COMPLETE: ExitCode.OK, Ending.INCOMPLETE: ExitCode.FAILURE,
              Ending.NEW_RUN: ExitCode.NEW_RUN}
SPIN_S = PROGRESS_PERIOD_S
"""Longest wait for messages before the recorder looks at the time (signals, timeouts)."""
DISCOVERY_POLL_S = 0.05
NODE_NAMES_WAIT_S = 5.0
"""How long to wait for the names of the nodes of a topic's publishers."""
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
"""rmw's node name of a publisher whose node the graph does not know yet."""
SERVICE_PERIOD_S = 0.1
"""How often the node's services (parameters) are served and the graph looked at."""
HEADER_FIELD = ('header', 'std_msgs/Header')


PARAMETERS = {
    'output': ('', read_once(STRING, 'bag directory to create (must not exist)')),
    'topics': ([*RECORDED_TOPICS, ROSOUT_TOPIC], read_once(
        STRINGS, "topics to record (of /rosout only the herald nodes' entries)")),
    'compression': ('none', read_once(STRING, 'MCAP chunk compression',
                                      additional_constraints='none or zstd')),
    'scenario': ('', read_once(
        STRING, "scenario for the bag's custom_data; '' takes it from the 'start' event")),
    'overrides': ([], read_once(STRINGS, 'KEY=VALUE scenario changes, as the simulator has')),
    'model_file': ('', read_once(STRING, "model file; '' is the packaged one")),
    'discovery_timeout_s': (30.0, read_once(
        DOUBLE, "how long to wait for the simulator's topics (not for a player)")),
    'drain_idle_s': (0.5, read_once(DOUBLE, "after 'end', stop once nothing arrived this long")),
    'drain_timeout_s': (10.0, read_once(DOUBLE, "after 'end', stop after this long anyway")),
    'dead_timeout_s': (10.0, read_once(
        DOUBLE, 'stop (exit 1) when neither diagnostics nor /clock came for this long '
        '(wall), or the player has been gone this long with the simulator stopped')),
}


def message_class(msgtype: str):
    """Return the rclpy class of a type name such as ``nav_msgs/msg/Odometry``."""
    package, interface, name = msgtype.split('/')
    return getattr(import_module(f'{package}.{interface}'), name)


def bag_qos(profile: QoSProfile) -> Qos:
    """Return an offered rclpy QoS profile as rosbags' Qos (for metadata.yaml)."""
    def duration(value: Duration) -> QosTime:
        return QosTime(*divmod(value.nanoseconds, NANOSECONDS))

    return Qos(QosHistory[profile.history.name], profile.depth,
               QosReliability[profile.reliability.name], QosDurability[profile.durability.name],
               duration(profile.deadline), duration(profile.lifespan),
               QosLiveliness[profile.liveliness.name],
               duration(profile.liveliness_lease_duration),
               profile.avoid_ros_namespace_conventions)


def subscription_qos(offered: List[QoSProfile]) -> QoSProfile:
    """Return a keep-all subscription QoS compatible with every offered profile."""
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Recorder(Node):
    """The bag recorder node (see the module docstring): ROS wiring around ``Recording``."""

    def __init__(self, **node_options) -> None:
        """Declare and check the parameters, claim ``output``; ``node_options`` go to Node."""
        super().__init__('recorder', **node_options)
        self.params = declare_parameters(self, PARAMETERS)
        if not self.params['output']:
            raise parameter_error('recorder', 'output', 'required: the bag directory to create')
        self.output = Path(self.params['output'])
        self.compression = self.params['compression']
        if self.compression not in COMPRESSIONS:
            raise parameter_error('recorder', 'compression', f'{self.compression!r}: expected '
                                  f'one of {COMPRESSIONS}')
        for name in ('dead_timeout_s', 'discovery_timeout_s'):
            if not self.params[name] > 0.0:
                raise parameter_error('recorder', name, f'{self.params[name]}: expected > 0 s')
        self.topics = [self.resolve_topic_name(t) for t in self.params['topics']]
        self.clock_topic, self.status_topic, self.events_topic, self.odom_topic = (
            self.resolve_topic_name(t) for t in (CLOCK_TOPIC, STATUS_TOPIC, EVENTS_TOPIC, 'odom'))
        self.late_topics: Dict[str, Tuple[str, QosProfile]] = {
            self.events_topic: (EVENTS_TYPE, EVENTS_QOS), ROSOUT_TOPIC: (ROSOUT_TYPE, ROSOUT_QOS)}
        """Topics of the player and the log, subscribed with the QoS they are offered with
        whether or not they have a publisher yet: not waited for."""
        self.custom_data: Dict[str, str] = {}
        if self.params['scenario']:
            self.custom_data = scenario_custom_data(
                self.params['scenario'], self.params['model_file'],
                self.params['overrides'])
        try:
            self.writer = BagWriter(self.output, self.compression)
        except BagExistsError as error:
            raise parameter_error('recorder', 'output', str(error)) from None
        except OSError as error:
            raise parameter_error('recorder', 'output', f'cannot create {self.output}: '
                                  f'{error.strerror}') from None
        self.recording: Recording
        """The decisions (created by ``start``)."""
        self.subscriptions_by_topic: List[Tuple[str, Subscription]] = []
        """(topic, subscription), the diagnostics first."""
        self._progress: Optional[Publisher] = None
        """recorder/progress, created once the recorder is ready (``announce_when_ready``)."""
        self._progress_msg = Clock()
        self._started_at = 0.0
        self._handles = ExitStack()
        self._wait: Optional[SubscriptionWait] = None

    # ---------------------------------------------------------------- set-up

    def discover(self, stop: StopRequest) -> Optional[Dict[str, str]]:
        """
        Wait for a publisher on every topic; return each topic's type (None if stopped).

        The player's events and /rosout are not waited for (``late_topics``): a
        simulator without a player is recorded, and a player that comes later is heard.
        """
        required = [t for t in self.topics if t not in self.late_topics] + (
            [TF_TOPIC] if LIVE_TF and TF_TOPIC not in self.topics else [])
        deadline = time.monotonic() + self.params['discovery_timeout_s']
        while True:
            types = dict(self.get_topic_names_and_types())
            found = {t: types[t] for t in required
                     if t in types and self.count_publishers(t) > 0}
            if len(found) == len(required) or stop or time.monotonic() > deadline:
                break
            time.sleep(DISCOVERY_POLL_S)
        if stop:
            return None
        clocks = self.get_publishers_info_by_topic(self.clock_topic)
        names_by = time.monotonic() + NODE_NAMES_WAIT_S
        while (len(clocks) > 1 and any(c.node_name == UNKNOWN_NODE_NAME for c in clocks)
               and time.monotonic() < names_by):  # the graph names the nodes a bit later
            time.sleep(DISCOVERY_POLL_S)
            clocks = self.get_publishers_info_by_topic(self.clock_topic)
        if len(clocks) > 1:
            raise NodeError(f'{len(clocks)} publishers of {self.clock_topic} (nodes '
                            + ', '.join(sorted(f'{c.node_namespace.rstrip("/")}/{c.node_name}'
                                               for c in clocks))
                            + '): a second simulator; nothing recorded')
        missing = [t for t in required if t not in found]
        if missing:
            raise NodeError(f'no publisher of {", ".join(missing)} found in '
                            f'{self.params["discovery_timeout_s"]:g} s; nothing recorded')
        mixed = {t: names for t, names in found.items() if len(names) != 1}
        if mixed:
            raise NodeError(f'topics with more than one type: {mixed}')
        for topic in self.topics:
            if topic in self.late_topics and topic not in found:
                found[topic] = [self.late_topics[topic][0]]
        return {topic: names[0] for topic, names in found.items()}

    def start(self, types: Dict[str, str]) -> None:
        """Create the bag, one connection per topic, subscribe to every topic."""
        tf_from = self.odom_topic if self.odom_topic in types and TF_TOPIC not in types else ''
        self.writer.tf_from_odom = tf_from
        self.writer.start()
        if self.custom_data:
            self.writer.set_custom_data(self.custom_data)
        simulator_topics = {self.resolve_topic_name(topic) for topic in SIM_TOPICS}
        simulator_topics.discard(self.status_topic)  # the player may publish there too
        feeds = []
        for topic, msgtype in types.items():
            publishers = self.get_publishers_info_by_topic(topic)
            offered = [info.qos_profile for info in publishers] or (
                [rclpy_qos(self.late_topics[topic][1])] if topic in self.late_topics else [])
            self.writer.add_topic(topic, msgtype, [bag_qos(p) for p in offered])
            cls = message_class(msgtype)
            if topic == self.clock_topic:
                stamp = CLOCK
            elif next(iter(cls.get_fields_and_field_types().items()), None) == HEADER_FIELD:
                stamp = HEADER
            else:
                stamp = CLOCK_TIME
            single = topic in simulator_topics and len(publishers) == 1
            latched = (topic in simulator_topics and stamp != CLOCK and bool(offered)
                       and self.status_topic in types  # the diagnostics tell the run
                       and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                               for p in offered))
            feeds.append(Feed(topic, msgtype, stamp, single, latched))
            self.subscriptions_by_topic.append((topic, self.create_subscription(
                cls, topic, functools.partial(self._on_message, topic),
                subscription_qos(offered), raw=True)))
        # Diagnostics first: a new run shows in them before its ticks are taken.
        self.subscriptions_by_topic.sort(key=lambda item: item[0] != self.status_topic)
        for _, subscription in self.subscriptions_by_topic:
            self._handles.enter_context(subscription.handle)
        assert self.context.handle is not None
        self._handles.enter_context(self.context.handle)
        # Waking on /clock alone: a wait costs about 10 us per subscription in it, and
        # every tick begins with a clock; the rest is taken then or after SPIN_S.
        wake = [s for topic, s in self.subscriptions_by_topic if topic == self.clock_topic]
        self._wait = SubscriptionWait(
            self.context, wake or [s for _, s in self.subscriptions_by_topic])
        self.recording = Recording(
            self.writer, feeds, self.clock_topic, self.status_topic, self.events_topic,
            graph=self, log=self.get_logger(),
            timeouts=Timeouts(self.params['dead_timeout_s'], self.params['drain_idle_s'],
                              self.params['drain_timeout_s']),
            scenario_data=self.custom_data)
        self.get_logger().info(f'recording {len(types)} topics into {self.output}'
                               + (f', and {TF_TOPIC} from odom' if tf_from else ''))
        self._started_at = time.monotonic()

    def ready(self) -> bool:
        """
        Whether DDS has matched each subscription to every publisher the graph shows.

        The simulator's topics only (the player's events are latched, /rosout is not
        waited for): a sample sent before the subscription matched its publisher would
        be lost, the first tick's among them.
        """
        return all(subscription.get_publisher_count() >= max(1, self.count_publishers(topic))
                   for topic, subscription in self.subscriptions_by_topic
                   if topic not in self.late_topics)

    def announce_when_ready(self) -> None:
        """
        Create recorder/progress once ``ready`` (at most ``discovery_timeout_s`` after the start).

        Its publisher is the sign the player and the simulator wait for before the first
        tick (the player's ``wait_for_recorder``, the simulator's ``wait_for_recorders``).
        """
        waited_s = time.monotonic() - self._started_at
        if not self.ready():
            if waited_s < self.params['discovery_timeout_s']:
                return
            self.get_logger().warning(
                f'not every subscription matched its publishers in {waited_s:.0f} s: '
                'recording anyway (the first messages may be missing)')
        self._progress = self.create_publisher(Clock, PROGRESS_TOPIC, rclpy_qos(PROGRESS_QOS))

    # ---------------------------------------------------------------- taking messages

    def wait(self, timeout_s: float) -> None:
        """Wait until a /clock arrives (a tick begins), or ``timeout_s``."""
        assert self._wait is not None, 'start() first'
        self._wait.wait(round(timeout_s * NANOSECONDS))

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        """Take a message the executor took (between batches, while serving services)."""
        self.recording.arrive(topic, data, info['source_timestamp'],
                              info['publication_sequence_number'])

    def drain(self) -> None:
        """Take every message waiting in any subscription."""
        arrive = self.recording.arrive
        for topic, subscription in self.subscriptions_by_topic:
            while True:
                message = take_serialized(subscription)
                if message is None:
                    break
                data, info = message
                arrive(topic, data, info['source_timestamp'],
                       info['publication_sequence_number'])

    # ---------------------------------------------------------------- the loop

    def step(self) -> None:
        """Wait for messages, take and write them, publish the progress, flush chunks."""
        self.wait(SPIN_S)
        self.drain()
        self.recording.release()
        if self._progress is None:
            self.announce_when_ready()
        progress_ns = self.recording.progress_due()
        if progress_ns is not None and self._progress is not None:
            self._progress_msg.clock.sec, self._progress_msg.clock.nanosec = divmod(
                progress_ns, NANOSECONDS)
            self._progress.publish(self._progress_msg)
        self.writer.flush_due()

    def look_around(self) -> None:
        """Check the graph for a second simulator, the simulator and the player for life."""
        failure = self.recording.look_around()
        if failure:
            raise NodeError(failure)

    def close(self) -> int:
        """Write what is left, close the bag, log the counts; return the exit code."""
        self.drain()
        self.recording.finish()
        self.writer.close()
        self._handles.close()
        ending = self.recording.report(self.output)
        if ending == Ending.NEW_RUN:
            end_s = (self.recording.clock_stamp_ns or 0) / NANOSECONDS
            self.get_logger().warning(
                f'a new run began ({self.recording.new_run}): the bag holds the run up to '
                f'sim time {end_s:.3f} s; stopped (exit code {ExitCode.NEW_RUN})')
        return EXIT_CODES[ending]

    def close_after_error(self, error: OSError) -> None:
        """Keep what can be kept of the bag after a write error; log what happened."""
        self._handles.close()
        try:
            lost = self.writer.close_after_error()
        except OSError as second:
            self.get_logger().error(
                f'cannot write the bag: {error}; closing it failed too ({second.strerror}): '
                f'its complete chunks stay in {self.output}; free space and run '
                f'`herald-sim bag recover {self.output}`')
            return
        self.get_logger().error(
            f'cannot write the bag: {error}; closed it without the last {lost} messages: '
            f'{sum(self.writer.counts.values())} messages in {self.output}')


def _record(recorder: Recorder, executor: SingleThreadedExecutor, stop: StopRequest) -> int:
    """Record until the scenario ends, a signal, a new run or a dead simulator."""
    next_look = 0.0
    try:
        while (not stop and not recorder.recording.new_run
               and not recorder.recording.scenario_over()):
            recorder.step()
            now = time.monotonic()
            if now >= next_look:
                next_look = now + SERVICE_PERIOD_S
                executor.spin_once(timeout_sec=0.0)
                recorder.look_around()
    except NodeError as error:
        recorder.get_logger().error(f'{error}; closing the bag')
        recorder.close()
        return ExitCode.FAILURE
    if stop:
        recorder.get_logger().info(f'{stop.signal_name}: closing the bag')
    return recorder.close()


def _run(stop: StopRequest) -> int:
    recorder = Recorder()
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    try:
        types = recorder.discover(stop)
        if types is None:
            recorder.get_logger().info(f'{stop.signal_name} before recording: no bag written')
            return ExitCode.OK
        recorder.start(types)
        try:
            return _record(recorder, executor, stop)
        except OSError as error:
            recorder.close_after_error(error)
            return ExitCode.FAILURE
    finally:
        bound_teardown()
        recorder.writer.release()
        recorder.destroy_node()
        executor.shutdown()


HELP = NodeHelp(
    usage='recorder [--help] --ros-args -p output:=DIR [-p NAME:=VALUE ...]',
    summary="Record the simulator's topics, its diagnostics and /rosout into a rosbag2 "
            "(MCAP) bag, with or without a player, until the player's 'end' event (without "
            "a player: the end of the simulator's run), SIGINT / SIGTERM, a new run (a "
            'reset, a reload, a second simulator), a dead simulator or a player gone.',
    parameters=PARAMETERS,
    publishes=[(PROGRESS_TOPIC, 'rosgraph_msgs/msg/Clock',
                'the newest sim time written (from when every subscription is matched: ready)')],
    subscribes=[('every topic of the topics parameter', 'as offered', 'keep all')],
    notes=['without a player (sim_node alone, your own controller) it records the '
           "simulator's run until Ctrl-C, the run's end (capsize, end time) or a reset",
           'exit codes: 0 the bag is complete (end, the run over without a player, SIGINT, '
           'SIGTERM); 1 messages missing, a dead simulator, the player gone before its end, '
           'or a write error (a full disk); 2 bad parameters (an existing output among '
           'them); 3 a new run began (a reset, a reload, a second simulator: the bag holds '
           "the first); a killed recorder's bag: herald-sim bag recover DIR"])


def main(args: Optional[list] = None) -> int:
    """Record until the scenario ends, a new run begins, or SIGINT / SIGTERM."""
    return run_node('recorder', _run, args, HELP)


if __name__ == '__main__':
    raise SystemExit(main())
