"""
Write a run's bag offline, as the run is computed, in the live recorder's format.

``BagSink`` is a ``runtime.loop.Sink``: ``offline.run(scenario, sinks=[sink])``
computes the run once and the sink writes what the run loop gives, through the same
``SimMessages`` as ``sim_node`` and in the same order, with the events the offline
player announces.  ``/tf`` comes from odom as in the recorder, the custom_data holds
the resolved setup.  So the bag has the live bag's topics, types, counts and values;
only the status's wall-clock real-time factor differs.
"""

from pathlib import Path
import shutil
from typing import Dict

from herald_sim.bags.writer import BagWriter, custom_data, rosbags_qos
from herald_sim.config import scenario_setup
from herald_sim.model.simulation import Sample, Scenario
from herald_sim.ros.interface import (
    CLOCK_TOPIC, EVENTS_QOS, EVENTS_TOPIC, EVENTS_TYPE, MARKERS_TOPIC, SCENE_QOS,
    SCENE_TOPIC, SIM_TOPICS, STATUS_TOPIC, STREAM_QOS)
from herald_sim.ros.messages import SimMessages
from herald_sim.runtime.loop import Sink
from herald_sim.runtime.offline import run, Trajectory
from rclpy.serialization import serialize_message
from std_msgs.msg import String

SIM_NODE_NAME = '/sim_node'
"""The node name the offline status reports, as a live sim_node's status does."""


def _absolute(topic: str) -> str:
    return '/' + topic.lstrip('/')


class BagSink(Sink):
    """A run-loop sink that writes every message into a bag (see the module docstring)."""

    def __init__(self, bag: BagWriter, scenario: Scenario) -> None:
        self.bag = bag
        self.messages = SimMessages(scenario)
        for topic, msgtype in SIM_TOPICS.items():
            qos = SCENE_QOS if topic == SCENE_TOPIC else STREAM_QOS
            bag.add_topic(_absolute(topic), msgtype, [rosbags_qos(qos)])
        bag.add_topic(_absolute(EVENTS_TOPIC), EVENTS_TYPE, [rosbags_qos(EVENTS_QOS)])
        self._sim_topics = [_absolute(topic) for topic in SIM_TOPICS]

    def clock(self, stamp_ns: int) -> None:
        """Write the clock of a tick."""
        self.bag.write(CLOCK_TOPIC, stamp_ns, serialize_message(
            self.messages.fill_clock(stamp_ns)))

    def state(self, stamp_ns: int, sample: Sample) -> None:
        """Write the state messages of a tick (and /tf from odom)."""
        for topic, msg in self.messages.fill_state(sample).items():
            self.bag.write(_absolute(topic), stamp_ns, serialize_message(msg))

    def markers(self, stamp_ns: int, sample: Sample) -> None:
        """Write the markers, and the scene when it is due."""
        self.bag.write(_absolute(MARKERS_TOPIC), stamp_ns,
                       serialize_message(self.messages.fill_markers(stamp_ns, sample)))
        scene = self.messages.fill_scene(stamp_ns, sample)
        if scene is not None:
            self.bag.write(_absolute(SCENE_TOPIC), stamp_ns, serialize_message(scene))

    def status(self, stamp_ns: int, sample: Sample, paused: bool, error: str) -> None:
        """Write a status with the counts a live simulator would report."""
        counts: Dict[str, int] = {topic: self.bag.counts[topic] for topic in self._sim_topics}
        counts[_absolute(STATUS_TOPIC)] += 1
        self.bag.write(_absolute(STATUS_TOPIC), stamp_ns, serialize_message(
            self.messages.status(stamp_ns, sample, counts, paused=paused, error=error,
                                 node_name=SIM_NODE_NAME)))

    def event(self, stamp_ns: int, text: str) -> None:
        """Write an event of the player."""
        self.bag.write(_absolute(EVENTS_TOPIC), stamp_ns, serialize_message(String(data=text)))


def run_with_bag(scenario: Scenario, path: Path, dt_s: float = 0.05, integrator: str = 'rk4',
                 compression: str = 'none') -> Trajectory:
    """
    Run a scenario and write its bag at ``path`` in the same pass; return the trajectory.

    A failure removes the partial bag, so that the next attempt can write it again.

    :raises FileExistsError: if ``path`` exists (bags are never overwritten).
    """
    if Path(path).exists():
        raise FileExistsError(f'{path} exists already; bags are never overwritten')
    writer = BagWriter(path, compression, tf_from_odom=_absolute('odom'))
    try:
        with writer:
            trajectory = run(scenario, dt_s, integrator, [BagSink(writer, scenario)])
            writer.set_custom_data(custom_data(scenario_setup(scenario)))
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)
        raise
    return trajectory
