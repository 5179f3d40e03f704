"""
Bags: the offline path writes the live path's bag; every message decodes; 3-D is sound.

One live replay of ``accident1987`` (real node subprocesses in a private domain, with
the timeline's throttle and helm commands) and one offline bag of the same scenario
at the same step, computed once with its trajectory.  The finer properties of the
tick schedule are unit tests of the run loop (test_runtime.py).
"""

import json
import math
from pathlib import Path
import random

from herald_sim.analysis.channel import FIELDS
from herald_sim.bags.offline import run_with_bag
from herald_sim.bags.replay import replay
from herald_sim.config import config_dir, load_scenario
from herald_sim.display.scene import mesh_volume_m3
from herald_sim.ros import interface
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
import yaml

SCENARIO = 'accident1987'
WATER_DENSITY_KG_M3 = 1025.0
DECK_PLANE = (0.0, 0.0, 5.7 + 1.11 - 9.73)
"""A point of G deck in base_link: d + freeboard - KG (the deck water's open floor)."""
pytestmark = pytest.mark.slow


def read(bag: Path) -> dict:
    """Return {topic: (msgtype, [(log time ns, decoded message), ...])} read with rosbags."""
    topics = {}
    with AnyReader([bag]) as reader:
        for connection, log_ns, raw in reader.messages():
            entry = topics.setdefault(connection.topic, (connection.msgtype, []))
            entry[1].append((log_ns, reader.deserialize(raw, connection.msgtype)))
    return topics


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Return (live bag, offline bag) of the scenario."""
    root = tmp_path_factory.mktemp('bags')
    live, offline = root / 'live', root / 'offline'
    assert replay(SCENARIO, live, domain_id=random.randrange(40, 100)) == 0
    run_with_bag(load_scenario(SCENARIO), offline, dt_s=1 / 50)
    return live, offline


@pytest.fixture(scope='module')
def decoded(bags):
    """Decode both bags: (live, offline)."""
    return tuple(read(bag) for bag in bags)


def values(message) -> list:
    """Return the numbers and strings of a decoded message, depth first."""
    if isinstance(message, (int, float, str, bool)):
        return [message]
    if isinstance(message, np.ndarray):
        return message.tolist()
    if isinstance(message, (list, tuple)):
        return [v for item in message for v in values(item)]
    return [v for name in message.__dataclass_fields__ if name != '__msgtype__'
            for v in values(getattr(message, name))]


def test_offline_bag_has_the_live_topics_types_and_counts(decoded):
    """Same topics, types and message counts from both paths."""
    live, offline = decoded
    assert {t: (kind, len(msgs)) for t, (kind, msgs) in live.items()} == \
        {t: (kind, len(msgs)) for t, (kind, msgs) in offline.items()}
    assert {'/tf', '/markers', '/markers/scene', '/analysis', '/odom',
            '/scenario/events'} <= set(live)
    assert len(live['/scenario/events'][1]) == 7  # start, four entries, capsize, end


def test_offline_bag_decodes_to_the_live_values(decoded):
    """Every message has the same stamps and values; the status differs only in the RTF."""
    live, offline = decoded
    for topic, (_, live_messages) in live.items():
        offline_messages = offline[topic][1]
        for (live_ns, live_msg), (off_ns, off_msg) in zip(live_messages, offline_messages):
            if topic == '/status':
                live_msg.status[0].values = [kv for kv in live_msg.status[0].values
                                             if kv.key != 'real-time factor']
                off_msg.status[0].values = [kv for kv in off_msg.status[0].values
                                            if kv.key != 'real-time factor']
                live_msg.status[0].message = off_msg.status[0].message
            a, b = values(live_msg), values(off_msg)
            assert live_ns == off_ns, topic
            assert len(a) == len(b), topic
            for x, y in zip(a, b):
                if isinstance(x, float):
                    assert x == pytest.approx(y, rel=1e-9, abs=1e-9), topic
                else:
                    assert x == y, topic


def test_every_message_decodes_with_rosbags_and_mcap_ros2(bags, decoded):
    """mcap_ros2 (an independent reader) decodes as many messages per topic as rosbags."""
    for bag, topics in zip(bags, decoded):
        counts = {}
        for mcap_file in bag.glob('*.mcap'):
            with open(mcap_file, 'rb') as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                for _, channel, _, message in reader.iter_decoded_messages():
                    assert message is not None
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert counts == {topic: len(msgs) for topic, (_, msgs) in topics.items()}


def test_transforms_and_marker_poses_have_unit_quaternions(decoded):
    """Every /tf rotation and marker orientation is a unit quaternion; /tf follows odom."""
    live, _ = decoded
    for (_, tf), (_, odom) in zip(live['/tf'][1], live['/odom'][1]):
        footprint, link = tf.transforms
        assert (footprint.header.frame_id, footprint.child_frame_id) == \
            ('odom', 'base_footprint')
        assert (link.header.frame_id, link.child_frame_id) == ('base_footprint', 'base_link')
        for transform in (footprint, link):
            q = transform.transform.rotation
            assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, abs_tol=1e-12)
            assert transform.header.stamp == odom.header.stamp
        assert footprint.transform.translation.x == odom.pose.pose.position.x
    for _, array in live['/markers'][1]:
        for marker in array.markers:
            q = marker.pose.orientation
            assert math.isclose(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2, 1.0, abs_tol=1e-12)
            assert marker.color.a > 0.0 and marker.scale.x > 0.0


def test_water_marker_holds_the_water_on_deck(decoded):
    """The water triangle list encloses the model's water volume within 1 %."""
    live, _ = decoded
    water_kg = {ns: msg.data for ns, msg in live['/water_on_deck'][1]}
    checked = 0
    for log_ns, array in live['/markers'][1]:
        water = next(m for m in array.markers if m.ns == 'deck water')
        volume = water_kg[log_ns] / WATER_DENSITY_KG_M3
        if not water.points:
            assert volume == 0.0
            continue
        points = np.array([[p.x, p.y, p.z] for p in water.points]).reshape(-1, 3, 3)
        assert mesh_volume_m3(points, DECK_PLANE) == pytest.approx(volume, rel=0.01)
        checked += 1
    assert checked > 100


def test_markers_are_at_most_a_tenth_of_the_bag(bags):
    """The markers (every tick's water and text, the scene every 10 s) <= 10 % of the bytes."""
    for bag in bags:
        sizes = {}
        (mcap_file,) = bag.glob('*.mcap')
        with open(mcap_file, 'rb') as stream:
            for _, channel, message in make_reader(stream).iter_messages():
                sizes[channel.topic] = sizes.get(channel.topic, 0) + len(message.data)
        markers = sizes['/markers'] + sizes['/markers/scene']
        assert markers <= 0.10 * mcap_file.stat().st_size
        assert sizes['/markers/scene'] < 0.25 * markers


@pytest.mark.parametrize('name', ['herald_layout.json', 'herald_live_layout.json'])
def test_layout_names_only_topics_the_bags_contain(decoded, name):
    """The shipped Foxglove layouts parse and plot only topics and fields that exist."""
    layout = json.loads((config_dir() / 'foxglove' / name).read_text())
    live, _ = decoded
    named = set()
    for panel_id, config in layout['configById'].items():
        if panel_id.startswith('Publish!'):
            assert config['topicName'].lstrip('/') in ('rudder_cmd', 'throttle_cmd')
            continue
        for path in config.get('paths', []):
            topic, _, field = path['value'].partition('.')
            named.add(topic)
            if topic == '/analysis':
                index = int(field[len('data['):-1])
                assert index < len(FIELDS), panel_id
        named.update(config.get('topics', {}))
        for key in ('topicPath', 'topicToRender'):
            if key in config:
                named.add(config[key])
    if not hasattr(interface, 'ROSOUT_TOPIC'):
        named.discard('/rosout')  # the Log panel's: bags hold /rosout once the nodes write it
    assert named and named <= set(live)
    analysis = live['/analysis'][1][0][1]
    assert analysis.layout.dim[0].label.split(',') == list(FIELDS)


def test_bag_metadata_carries_the_resolved_setup(bags):
    """custom_data in metadata.yaml holds the scenario's resolved setup and model version."""
    for bag in bags:
        info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        custom = info['custom_data']
        assert custom['herald_sim.scenario'] == SCENARIO
        setup = json.loads(custom['herald_sim.scenario_setup'])
        assert setup['model']['options']['water_formula'] == 'eq16'
        assert setup['model']['ship']['mass_t'] == 8600.0  # MODEL.md §5.1
        assert setup['initial']['speed_kn'] == 2.0
        assert custom['herald_sim.model_version']
