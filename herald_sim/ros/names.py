"""
Names shared by the nodes, the bag reader and the replay: topics, states, events.

Plain Python (no ROS imports), so that reading a bag needs no middleware.  Topic
names are relative (resolved in the nodes' namespace) except ``/clock``.
"""

CLOCK_TOPIC = '/clock'
STATUS_TOPIC = 'status'
EVENTS_TOPIC = 'scenario/events'
PROGRESS_TOPIC = 'recorder/progress'
"""rosgraph_msgs/Clock: the newest sim time a recorder has written (paces free-running)."""
RUDDER_CMD_TOPIC = 'rudder_cmd'
THROTTLE_CMD_TOPIC = 'throttle_cmd'
FLOAT_TOPICS = ('heel', 'water_on_deck', 'moments/water', 'moments/turning',
                'moments/restoring', 'rudder_angle')
"""std_msgs/Float64 topics of the simulator."""
ANALYSIS_TOPIC = 'analysis'
"""std_msgs/Float64MultiArray of ``herald_sim.analysis.FIELDS`` (the paper's units)."""
MARKERS_TOPIC = 'markers'
"""visualization_msgs/MarkerArray of the ship, published at ``MARKER_RATE_HZ``."""
MARKER_RATE_HZ = 10.0
TF_TOPIC = '/tf'
"""tf2_msgs/TFMessage odom -> base_link: written into every bag from odom by the bag
writers (the PyPI ROS wheels have no Python tf2_msgs, so the simulator does not publish
it live; live tools use odom's pose)."""
TICK_TOPICS = (CLOCK_TOPIC, 'odom', 'imu', *FLOAT_TOPICS, ANALYSIS_TOPIC)
"""Published once per tick, in this order (the clock first)."""
SIM_TOPICS = (*TICK_TOPICS, MARKERS_TOPIC, STATUS_TOPIC)
"""Every topic the simulator publishes."""
RECORDED_TOPICS = [*SIM_TOPICS, EVENTS_TOPIC]
"""What the bag of a run holds: the simulator's topics and the player's events (and
``TF_TOPIC``, derived from odom by the bag writer)."""

# Values of the 'state' key of the simulator's status.
RUNNING, CAPSIZED, FINISHED, ERROR = 'running', 'capsized', 'finished', 'error'

START_EVENT_PREFIX = 'start '
END_EVENT = 'end'
CUSTOM_DATA_PREFIX = 'herald_sim.'
"""Prefix of herald_sim's keys in a bag's custom_data."""
COMPRESSIONS = ('none', 'zstd')
"""Bag compressions: none, or zstd chunk compression in the MCAP file."""
