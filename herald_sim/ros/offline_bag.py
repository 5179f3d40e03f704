"""
Write the bag of a run offline, without a running node, in the live path's format.

The tick loop is that of ``sim_node`` driven by ``scenario_player``: each tick
publishes the state at its time (``SimMessages``, the same messages), the markers
every ``MARKER_RATE_HZ``, the status once per sim second and when the state changes;
timeline commands act from the first tick at or after their time; the run stops
after the first tick of a finished run (``pause_at_end``).  ``/tf`` comes from odom
as in the recorder, the events carry the player's texts, and ``custom_data`` the
scenario; the status follows the simulator's schedule, including the pauses at the
player's timeline gates.  So the bag has the live bag's topics, types, counts and
values; only the status's wall-clock real-time factor differs.
"""

from pathlib import Path
from typing import Dict, Iterable, Optional

from diagnostic_msgs.msg import DiagnosticArray
from herald_sim.bag_tf import tf_from_odometry, TF_QOS, TF_TYPE
from herald_sim.config import load_scenario
from herald_sim.model.simulation import Simulator
from herald_sim.ros.messages import (
    NANOSECONDS, sim_state, SimMessages, status_message, TICK_TYPES)
from herald_sim.ros.names import (
    CAPSIZED, END_EVENT, EVENTS_TOPIC, MARKER_RATE_HZ, MARKERS_TOPIC, START_EVENT_PREFIX,
    STATUS_TOPIC, TF_TOPIC)
from herald_sim.ros.recorder import bag_qos, scenario_custom_data
from herald_sim.ros.scenario_player import command_label, EVENTS_QOS
from herald_sim.ros.sim_node import PUBLISHED_QOS
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

TIME_TOLERANCE_NS = 1000


class _Bag:
    """A rosbags MCAP writer with one connection per topic and counts of what it wrote."""

    def __init__(self, path: Path, compression: str) -> None:
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.connections: Dict[str, object] = {}
        self.counts: Dict[str, int] = {}

    def add(self, topic: str, msgtype: str, qos) -> None:
        self.connections[topic] = self.writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=[qos])
        self.counts[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        self.writer.write(self.connections[topic], stamp_ns, data)
        self.counts[topic] += 1


def _type_name(cls) -> str:
    module = cls.__module__.split('.')
    return f'{module[0]}/{module[1].lstrip("_")}/{cls.__name__}'


def write_offline_bag(scenario_name: str, path: Path, rate_hz: float = 50.0,
                      substeps: int = 1, integrator: str = 'rk4',
                      model_file: Optional[Path] = None, overrides: Iterable[str] = (),
                      compression: str = 'none') -> Dict[str, int]:
    """Run a scenario and write its bag at ``path``; return the messages per topic."""
    overrides = tuple(overrides)
    scenario = load_scenario(scenario_name, model_file, overrides)
    sim = Simulator(scenario, 1.0 / (rate_hz * substeps), integrator)
    messages = SimMessages()
    bag = _Bag(Path(path), compression)
    bag.writer.open()
    topic_types = {**TICK_TYPES, MARKERS_TOPIC: MarkerArray, STATUS_TOPIC: DiagnosticArray}
    for topic, cls in topic_types.items():
        bag.add('/' + topic.lstrip('/'), _type_name(cls), bag_qos(PUBLISHED_QOS))
    bag.add(TF_TOPIC, TF_TYPE, TF_QOS)
    bag.add('/' + EVENTS_TOPIC, 'std_msgs/msg/String', bag_qos(EVENTS_QOS))

    def event(stamp_ns: int, text: str) -> None:
        bag.write('/' + EVENTS_TOPIC, stamp_ns, serialize_message(String(data=text)))

    marker_every = max(1, round(rate_hz / MARKER_RATE_HZ))
    pending = sorted(scenario.timeline, key=lambda c: c.time_s)
    # The player sends the entries at t = 0 before the first tick, and pauses the
    # simulator at each later entry's time to send it.
    gates_ns = sorted({round(c.time_s * NANOSECONDS) for c in pending
                       if c.time_s * NANOSECONDS > TIME_TOLERANCE_NS})
    status = {'next_ns': 0, 'reported': None}

    def publish_status(stamp_ns: int, paused: bool) -> None:
        counts = {topic: n for topic, n in bag.counts.items()
                  if topic not in (TF_TOPIC, '/' + EVENTS_TOPIC)}
        counts['/' + STATUS_TOPIC] += 1
        bag.write('/' + STATUS_TOPIC, stamp_ns, serialize_message(status_message(
            sim, stamp_ns, counts, paused=paused, node_name='/sim_node')))
        status.update(next_ns=stamp_ns + NANOSECONDS, reported=sim_state(sim))

    def send_due(stamp_ns: int) -> None:
        while pending and pending[0].time_s * NANOSECONDS <= stamp_ns + TIME_TOLERANCE_NS:
            command = pending.pop(0)
            if command.rudder_rad is not None:
                sim.set_rudder_command(command.rudder_rad)
            if command.throttle is not None:
                sim.set_throttle(command.throttle)
            event(stamp_ns, command_label(command))

    event(0, START_EVENT_PREFIX + scenario.name)
    send_due(0)
    ticks, resumed = 0, False
    while True:
        stamp_ns = round(ticks * NANOSECONDS / rate_hz)
        for topic, msg in messages.fill(sim, stamp_ns).items():
            data = serialize_message(msg)
            bag.write('/' + topic.lstrip('/'), stamp_ns, data)
            if topic == 'odom':
                bag.write(TF_TOPIC, stamp_ns, tf_from_odometry(data))
        if ticks % marker_every == 0:
            bag.write('/' + MARKERS_TOPIC, stamp_ns,
                      serialize_message(messages.fill_markers(sim, stamp_ns)))
        if sim_state(sim) != status['reported'] or stamp_ns >= status['next_ns'] or resumed:
            publish_status(stamp_ns, paused=False)
        resumed = False
        if gates_ns and stamp_ns >= gates_ns[0]:
            # The player's gate: the simulator pauses here, the commands are sent.
            gates_ns.pop(0)
            publish_status(stamp_ns, paused=True)
            send_due(stamp_ns)
            resumed = True
        elif sim.finished():
            publish_status(stamp_ns, paused=True)   # pause_at_end
            break
        for _ in range(substeps):
            if sim.finished():
                break
            sim.step()
        ticks += 1
    if sim_state(sim) == CAPSIZED:
        event(stamp_ns, f'capsized at {sim.capsize_time_s:.1f} s')
    else:
        event(stamp_ns, f'end of the scenario at {sim.time_s:.1f} s')
    event(stamp_ns, END_EVENT)
    for key, value in scenario_custom_data(scenario_name, str(model_file or ''),
                                           overrides).items():
        bag.writer.set_custom_data(key, value)
    bag.writer.close()
    return bag.counts
