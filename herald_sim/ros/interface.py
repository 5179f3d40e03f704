"""
The simulator's ROS interface as data: topic names and types, QoS profiles, status keys.

Plain Python (no ROS imports), so that reading a bag needs no middleware; the nodes turn
the QoS profiles into rclpy's (``herald_sim.ros.qos``), the bag writers into rosbags'.
Topic names are relative (resolved in the nodes' namespace) except ``/clock`` and ``/tf``.
"""

from dataclasses import dataclass
from typing import Dict

CLOCK_TOPIC = '/clock'
TF_TOPIC = '/tf'
"""tf2_msgs/TFMessage odom -> base_link: written into every bag from odom by the bag
writers (the PyPI ROS wheels have no Python tf2_msgs)."""
STATUS_TOPIC = 'status'
EVENTS_TOPIC = 'scenario/events'
PROGRESS_TOPIC = 'recorder/progress'
"""rosgraph_msgs/Clock: the newest sim time a recorder has written (paces free-running)."""
RUDDER_CMD_TOPIC = 'rudder_cmd'
THROTTLE_CMD_TOPIC = 'throttle_cmd'
MARKERS_TOPIC = 'markers'
"""visualization_msgs/MarkerArray at every marker tick: the deck water and the text line."""
SCENE_TOPIC = 'markers/scene'
"""visualization_msgs/MarkerArray, latched, every 10 s of sim time: the drawn ship, the
sea and the track so far (``herald_sim.ros.markers``)."""
ANALYSIS_TOPIC = 'analysis'
FLOAT_TOPICS = ('heel', 'water_on_deck', 'moments/water', 'moments/turning',
                'moments/restoring', 'rudder_angle')
"""std_msgs/Float64 topics of the simulator."""
STATE_TOPICS: Dict[str, str] = {
    'odom': 'nav_msgs/msg/Odometry', 'imu': 'sensor_msgs/msg/Imu',
    **dict.fromkeys(FLOAT_TOPICS, 'std_msgs/msg/Float64'),
    ANALYSIS_TOPIC: 'std_msgs/msg/Float64MultiArray'}
"""The state of a tick, published after its clock, in this order."""
SIM_TOPICS: Dict[str, str] = {
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock', **STATE_TOPICS,
    MARKERS_TOPIC: 'visualization_msgs/msg/MarkerArray',
    SCENE_TOPIC: 'visualization_msgs/msg/MarkerArray',
    STATUS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray'}
"""Every topic the simulator publishes, with its type."""
EVENTS_TYPE = 'std_msgs/msg/String'
TF_TYPE = 'tf2_msgs/msg/TFMessage'
RECORDED_TOPICS = [*SIM_TOPICS, EVENTS_TOPIC]
"""What the bag of a run holds: the simulator's topics and the player's events (and
``TF_TOPIC``, derived from odom by the bag writer)."""


@dataclass(frozen=True)
class QosProfile:
    """A QoS profile by its policies (history keep-last of ``depth`` unless keep_all)."""

    depth: int
    reliable: bool = True
    transient_local: bool = False
    keep_all: bool = False


STREAM_QOS = QosProfile(depth=1000, transient_local=True)
"""The simulator's topics: reliable; the last 1000 messages stay available to late
subscribers that ask for them (transient local)."""
SCENE_QOS = QosProfile(depth=STREAM_QOS.depth if STREAM_QOS.transient_local else 1,
                       transient_local=True)
"""markers/scene: latched, a late subscriber gets the ship at once (the last scene, or as
much history as the streams keep when they keep it for late subscribers)."""
COMMAND_QOS = QosProfile(depth=10)
EVENTS_QOS = QosProfile(depth=100, transient_local=True)
STATUS_SUBSCRIPTION_QOS = QosProfile(depth=100)
PROGRESS_QOS = QosProfile(depth=10)
TF_QOS = QosProfile(depth=100)
"""/tf as tf2_ros broadcasters offer it: reliable, volatile, depth 100."""

COMPRESSIONS = ('none', 'zstd')
"""Bag compressions: none, or zstd chunk compression in the MCAP file."""
CUSTOM_DATA_PREFIX = 'herald_sim.'
"""Prefix of herald_sim's keys in a bag's custom_data."""


class StatusKey:
    """Keys of the simulator's status (diagnostic_msgs/KeyValue); values are strings."""

    SCENARIO = 'scenario'
    STATE = 'state'
    """running, capsized, finished or error (``herald_sim.runtime.loop``)."""
    ERROR = 'error'
    PAUSED = 'paused'
    SIM_TIME = 'sim time s'
    MODEL_TIME = 'model time s'
    CAPSIZED = 'capsized'
    CAPSIZE_TIME = 'capsize time s'
    FINISHED = 'finished'
    INGRESS_ACTIVE = 'ingress active'
    INGRESS_STOP_TIME = 'ingress stop time s'
    WATER = 'water on deck kg'
    HEEL_RAD = 'heel rad'
    HEEL_DEG = 'heel deg'
    REAL_TIME_FACTOR = 'real-time factor'
    PUBLISHED_PREFIX = 'published '
    """Followed by a topic: the messages published on it since the run started."""


def published_counts(values: Dict[str, str]) -> Dict[str, int]:
    """Return {topic: count} of a status's 'published <topic>' entries."""
    prefix = StatusKey.PUBLISHED_PREFIX
    return {key[len(prefix):]: int(value) for key, value in values.items()
            if key.startswith(prefix)}
