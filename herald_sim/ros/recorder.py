"""
ROS 2 node ``recorder``: write the simulator's topics into a rosbag2 (MCAP) bag.

    python -m herald_sim.ros.recorder --ros-args -p output:=bags/run02

It waits until every topic of ``topics`` has a publisher, takes each one's type and
offered QoS from the graph, and subscribes raw (the CDR bytes are written unchanged)
with the offered reliability and durability and a keep-all history.  The log time
of a message is sim time: its header stamp, or else the stamp of the last ``/clock``
published before it, matched by the DDS source timestamps: different topics arrive
far out of order under load.  Messages are taken in batches, with their DDS message
info, by a single-threaded executor (rclpy 7.1.6's EventsExecutor cannot pass the
message info).  After each batch it publishes the newest sim time written on
recorder/progress, which paces the simulator.  It ends on 'end' on scenario/events,
once everything in flight is written, or on SIGINT / SIGTERM; either way the bag is
closed complete, and the messages written per topic are logged and compared with the
simulator's final status counts.
"""

from bisect import bisect_right
from collections import deque
import functools
from importlib import import_module
from pathlib import Path
import struct
import time
from typing import Dict, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray
from herald_sim.bags.writer import BagWriter, custom_data
from herald_sim.config import ConfigError, load_scenario, scenario_setup
from herald_sim.ros.interface import (
    CLOCK_TOPIC, COMPRESSIONS, EVENTS_TOPIC, PROGRESS_QOS, PROGRESS_TOPIC, published_counts,
    RECORDED_TOPICS, STATUS_TOPIC, StatusKey, TF_TOPIC)
from herald_sim.ros.messages import status_values
from herald_sim.ros.node_main import (
    declare_parameters, DOUBLE, EXIT_FAILURE, EXIT_OK, NodeError, NodeHelp, parameter_error,
    read_once, run_node, StopRequest, STRING, STRINGS)
from herald_sim.ros.qos import rclpy_qos
from herald_sim.runtime.timeline import END_EVENT, NANOSECONDS, START_EVENT_PREFIX
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

SPIN_S = 0.05
DISCOVERY_POLL_S = 0.05
HEADER_FIELD = ('header', 'std_msgs/Header')


PARAMETERS = {
    'output': ('', read_once(STRING, 'bag directory to create (must not exist)')),
    'topics': (RECORDED_TOPICS, read_once(STRINGS, 'topics to record')),
    'compression': ('none', read_once(STRING, 'MCAP chunk compression',
                                      additional_constraints='none or zstd')),
    'scenario': ('', read_once(
        STRING, "scenario for the bag's custom_data; '' takes it from the 'start' event")),
    'overrides': ([], read_once(STRINGS, 'KEY=VALUE scenario changes, as the simulator has')),
    'model_file': ('', read_once(STRING, "model file; '' is the packaged one")),
    'discovery_timeout_s': (30.0, read_once(DOUBLE, 'how long to wait for every topic')),
    'drain_idle_s': (0.5, read_once(DOUBLE, "after 'end', stop once nothing arrived this long")),
    'drain_timeout_s': (10.0, read_once(DOUBLE, "after 'end', stop after this long anyway")),
}


def message_class(msgtype: str):
    """Return the rclpy class of a type name such as ``nav_msgs/msg/Odometry``."""
    package, interface, name = msgtype.split('/')
    return getattr(import_module(f'{package}.{interface}'), name)


def cdr_stamp_ns(data: bytes) -> int:
    """Return the builtin_interfaces/Time at the start of a CDR message, in ns."""
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * NANOSECONDS + nanosec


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


def scenario_custom_data(name_or_path: str, model_file: str, overrides) -> Dict[str, str]:
    """Return the bag's custom_data of a scenario: its name, resolved setup, model version."""
    scenario = load_scenario(name_or_path, Path(model_file) if model_file else None, overrides)
    return custom_data(scenario_setup(scenario))


class SimTimeLog:
    """Sim-time log stamps of header-less messages, from the /clock publication times."""

    def __init__(self) -> None:
        self.published_ns: List[int] = []
        """DDS source timestamps of the clock messages, in publishing order."""
        self.stamps_ns: List[int] = []

    def add_clock(self, published_ns: int, stamp_ns: int) -> None:
        """Record a clock message (clock messages arrive in the order published)."""
        self.published_ns.append(published_ns)
        self.stamps_ns.append(stamp_ns)

    def covers(self, published_ns: int) -> bool:
        """Whether a clock published after ``published_ns`` has been seen."""
        return bool(self.published_ns) and published_ns < self.published_ns[-1]

    def stamp_at(self, published_ns: int) -> int:
        """Return the sim time of the last clock published before ``published_ns``."""
        if not self.stamps_ns:
            return 0
        return self.stamps_ns[max(bisect_right(self.published_ns, published_ns) - 1, 0)]


class Recorder(Node):
    """The bag recorder node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('recorder')
        self.params = declare_parameters(self, PARAMETERS)
        if not self.params['output']:
            raise parameter_error('recorder', 'output', 'required: the bag directory to create')
        self.output = Path(self.params['output'])
        if self.output.exists():
            raise parameter_error('recorder', 'output', f'{self.output} exists already; '
                                  'refusing to overwrite it')
        self.compression = self.params['compression']
        if self.compression not in COMPRESSIONS:
            raise parameter_error('recorder', 'compression', f'{self.compression!r}: expected '
                                  f'one of {COMPRESSIONS}')
        self.topics = [self.resolve_topic_name(t) for t in self.params['topics']]
        self.clock_topic, self.status_topic, self.events_topic, self.odom_topic = (
            self.resolve_topic_name(t) for t in (CLOCK_TOPIC, STATUS_TOPIC, EVENTS_TOPIC, 'odom'))
        self.custom_data: Dict[str, str] = {}
        if self.params['scenario']:
            self.custom_data = scenario_custom_data(
                self.params['scenario'], self.params['model_file'],
                self.params['overrides'])
        self.writer = BagWriter(self.output, self.compression)
        self.stamp_kinds: Dict[str, str] = {}
        self.sim_counts: Dict[str, int] = {}
        self._last_statuses: Dict[str, tuple] = {}
        self._counts_by_node: Dict[str, Dict[str, int]] = {}
        self.sim_time = SimTimeLog()
        self.pending: deque = deque()
        self.end_seen_at: Optional[float] = None
        self.last_arrival = time.monotonic()
        self._recorded: List[Tuple[str, Subscription]] = []
        self._progress = self.create_publisher(Clock, PROGRESS_TOPIC, rclpy_qos(PROGRESS_QOS))
        self._progress_msg = Clock()

    # ---------------------------------------------------------------- set-up

    def discover(self, stop: StopRequest) -> Optional[Dict[str, str]]:
        """Wait for a publisher on every topic; return each topic's type (None if stopped)."""
        deadline = time.monotonic() + self.params['discovery_timeout_s']
        while True:
            types = dict(self.get_topic_names_and_types())
            found = {t: types[t] for t in self.topics
                     if t in types and self.count_publishers(t) > 0}
            if len(found) == len(self.topics) or stop or time.monotonic() > deadline:
                break
            time.sleep(DISCOVERY_POLL_S)
        if stop:
            return None
        missing = [t for t in self.topics if t not in found]
        if missing:
            raise NodeError(f'no publisher of {", ".join(missing)} found; nothing recorded')
        mixed = {t: names for t, names in found.items() if len(names) != 1}
        if mixed:
            raise NodeError(f'topics with more than one type: {mixed}')
        return {topic: names[0] for topic, names in found.items()}

    def start(self, types: Dict[str, str]) -> None:
        """Create the bag, one connection per topic, and subscribe to every topic."""
        tf_from = self.odom_topic if self.odom_topic in types and TF_TOPIC not in types else ''
        self.writer.tf_from_odom = tf_from
        self.writer.start()
        for topic, msgtype in types.items():
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            self.writer.add_topic(topic, msgtype, [bag_qos(p) for p in offered])
            cls = message_class(msgtype)
            if topic == self.clock_topic:
                self.stamp_kinds[topic] = 'clock'
            elif next(iter(cls.get_fields_and_field_types().items()), None) == HEADER_FIELD:
                self.stamp_kinds[topic] = 'header'
            else:
                self.stamp_kinds[topic] = 'clock time'
            self._recorded.append((topic, self.create_subscription(
                cls, topic, functools.partial(self._on_message, topic),
                subscription_qos(offered), raw=True)))
        self.get_logger().info(f'recording {len(types)} topics into {self.output}'
                               + (f', and {TF_TOPIC} from odom' if tf_from else ''))

    # ---------------------------------------------------------------- recording

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        """Write the message the executor took, then everything the subscriptions hold."""
        self._write(topic, data, info)
        self.drain()

    def drain(self) -> None:
        """Take and write every message waiting in any subscription, the clock first."""
        taken = False
        for topic, subscription in self._recorded:
            with subscription.handle:
                while True:
                    message = subscription.handle.take_message(subscription.msg_type, True)
                    if message is None:
                        break
                    self._write(topic, *message)
                    taken = True
        if taken:
            self.last_arrival = time.monotonic()
            if self.sim_time.stamps_ns:
                written = self._progress_msg.clock
                written.sec, written.nanosec = divmod(self.sim_time.stamps_ns[-1], NANOSECONDS)
                self._progress.publish(self._progress_msg)

    def _write(self, topic: str, data: bytes, info: dict) -> None:
        if topic == self.status_topic and not self._note_status(data):
            return  # a repeat of the last diagnostics of its node: written once
        kind = self.stamp_kinds[topic]
        published_ns = info['source_timestamp']
        if kind == 'clock time':
            self.pending.append((topic, published_ns, data))
        else:
            stamp_ns = cdr_stamp_ns(data)
            self._store(topic, stamp_ns, data)
            if kind == 'clock':
                self.sim_time.add_clock(published_ns, stamp_ns)
        if topic == self.events_topic:
            self._note_event(data)
        self._write_pending(final=False)

    def _write_pending(self, final: bool) -> None:
        """Write the header-less messages whose sim time is known (all of them if final)."""
        pending = self.pending
        while pending and (final or self.sim_time.covers(pending[0][1])):
            topic, published_ns, data = pending.popleft()
            self._store(topic, self.sim_time.stamp_at(published_ns), data)

    def _store(self, topic: str, stamp_ns: int, data: bytes) -> None:
        self.writer.write(topic, stamp_ns, data)

    def _note_status(self, data: bytes) -> bool:
        """Note a node's status and its counts; return False if it repeats its last one."""
        msg = deserialize_message(data, DiagnosticArray)
        values = status_values(msg)
        name = msg.status[0].name if msg.status else ''
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec,
               values.get(StatusKey.PUBLISHED_PREFIX + self.status_topic))
        if self._last_statuses.get(name) == key:
            return False
        self._last_statuses[name] = key
        self._counts_by_node[name] = published_counts(values)
        self.sim_counts = {}
        for counts in self._counts_by_node.values():  # /diagnostics has several publishers
            for topic, count in counts.items():
                self.sim_counts[topic] = self.sim_counts.get(topic, 0) + count
        return True

    def _note_event(self, data: bytes) -> None:
        text = deserialize_message(data, String).data
        if text.startswith(START_EVENT_PREFIX) and not self.custom_data:
            name = text[len(START_EVENT_PREFIX):]
            try:
                self.custom_data = scenario_custom_data(name, '', ())
            except (ConfigError, FileNotFoundError) as error:
                self.get_logger().warning(f'custom_data: scenario {name!r}: {error}')
                self.custom_data = custom_data({'name': name})
        elif text == END_EVENT and self.end_seen_at is None:
            self.end_seen_at = time.monotonic()
            self.get_logger().info("'end' received: writing what is in flight")

    def missing_counts(self) -> Dict[str, Tuple[int, int]]:
        """Return {topic: (written, published)} where the simulator published more."""
        written = self.writer.counts
        return {topic: (written[topic], count) for topic, count in self.sim_counts.items()
                if topic in written and written[topic] < count}

    def scenario_over(self) -> bool:
        """Whether 'end' was seen and everything in flight has been written."""
        if self.end_seen_at is None:
            return False
        now = time.monotonic()
        if now - self.end_seen_at >= self.params['drain_timeout_s']:
            return True
        if now - self.last_arrival < self.params['drain_idle_s']:
            return False
        self._write_pending(final=True)  # the simulator is paused: no clock will follow
        return not self.missing_counts()

    def close(self) -> int:
        """Write what is left, close the bag, log the counts; return the exit code."""
        self.drain()
        self._write_pending(final=True)
        self.writer.set_custom_data(self.custom_data)
        self.writer.close()
        written = self.writer.counts
        self.get_logger().info(
            f'wrote {sum(written.values())} messages to {self.output}: '
            + ', '.join(f'{topic} {count}' for topic, count in written.items()))
        missing = self.missing_counts()
        if missing:
            self.get_logger().error('fewer messages written than the simulator published: '
                                    + ', '.join(f'{topic} {written} of {published}'
                                                for topic, (written, published)
                                                in missing.items()))
            return EXIT_FAILURE
        return EXIT_OK


def _run(stop: StopRequest) -> int:
    recorder = Recorder()
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    try:
        types = recorder.discover(stop)
        if types is None:
            recorder.get_logger().info(f'{stop.signal_name} before recording: no bag written')
            return EXIT_OK
        recorder.start(types)
        try:
            while not stop and not recorder.scenario_over():
                executor.spin_once(timeout_sec=SPIN_S)
                recorder.drain()
        finally:  # a complete bag, whatever happened
            if stop:
                recorder.get_logger().info(f'{stop.signal_name}: closing the bag')
            exit_code = recorder.close()
        return exit_code
    finally:
        recorder.destroy_node()
        executor.shutdown()


HELP = NodeHelp(
    usage='recorder [--help] --ros-args -p output:=DIR [-p NAME:=VALUE ...]',
    summary="Record the simulator's topics into a rosbag2 (MCAP) bag until the player's "
            "'end' event or SIGINT / SIGTERM.",
    parameters=PARAMETERS,
    publishes=[(PROGRESS_TOPIC, 'rosgraph_msgs/msg/Clock', 'the newest sim time written')],
    subscribes=[('every topic of the topics parameter', 'as offered', 'keep all')])


def main(args: Optional[list] = None) -> int:
    """Record until the scenario ends or SIGINT / SIGTERM."""
    return run_node('recorder', _run, args, HELP)


if __name__ == '__main__':
    raise SystemExit(main())
