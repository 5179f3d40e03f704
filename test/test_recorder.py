"""
The recorder node against a stand-in simulator (this process) and against sim_node.

The recorder's decisions (order, stamps, repeats, new runs, drops, the end) are
tested without DDS in test_recording.py; these tests are its wiring: discovery, the
subscriptions (/rosout among them), the graph, signals, exit codes and bags on disk.
The stand-in publishes /clock and diagnostics as a test needs; the recorder runs as a
real process; its bags are read with rosbags and its exit codes are the documented ones.
"""

import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from herald_sim.config import load_scenario
from herald_sim.interface.exit_codes import ExitCode
from herald_sim.interface.topics import (
    CLOCK_TOPIC, DIAGNOSTICS_QOS, PROGRESS_TOPIC, QosProfile, SIM_TOPICS, STATUS_TOPIC,
    StatusKey, STREAM_QOS)
from herald_sim.ros.offline import run_with_bag
from herald_sim.ros.qos import rclpy_qos
from herald_sim.ros.replay import NodeProcesses, replay
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
import rclpy
from rclpy.time import Time
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger
import yaml

pytestmark = pytest.mark.slow

TICK_NS = 20_000_000
NS = 10**9
JOIN_BOUND_NS = 10 * NS
"""Sim time (5 s of wall time at 2x) within which each topic of a recorder that joined a
running simulator begins after its first clock: the simulator's writers match a new
reader each in their own time (beside two other CI runs and two busy loops /odom began
1.04 s of sim time after /clock)."""
DIAGNOSTICS = '/' + STATUS_TOPIC.lstrip('/')
EXIT_TIMEOUT_S = 20.0
NODE_START_TIMEOUT_S = 90.0
"""A node's start-up on a loaded machine (its kernel loaded from the cache, discovery)."""
ORIGIN_1987_NS = 542_053_440 * NS
"""1987-03-06T18:24:00Z, accident1987's sim-time origin."""
HELM_SCENARIO = """
name: helm
description: a short straight run in 1987, port helm at 0.5 s, midships at 1 s
t_end_s: 1.5
time_origin: '1987-03-06T18:24:00Z'
initial: {speed_kn: 18.0, drift_deg: 0.0, water_t: 0.0}
timeline:
  - {time_s: 0.5, rudder_deg: -20.0, label: port helm}
  - {time_s: 1.0, rudder_deg: 0.0, label: midships}
"""


def read_bag(bag: Path) -> dict:
    """Return {topic: [(log ns, decoded message)]} of a bag read with rosbags."""
    messages: dict = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, log_ns, raw in reader.messages():
            messages.setdefault(connection.topic, []).append(
                (log_ns, reader.deserialize(raw, connection.msgtype)))
    return messages


def stamp_ns(stamp) -> int:
    """Return a builtin_interfaces/Time in ns."""
    return stamp.sec * NS + stamp.nanosec


class StandIn:
    """A stand-in simulator: a node named sim_node that publishes what a test says."""

    def __init__(self, probe, name: str = 'sim_node') -> None:
        self.probe = probe
        self.node = rclpy.create_node(name, context=probe.context)
        self.clock = self.node.create_publisher(Clock, CLOCK_TOPIC, rclpy_qos(STREAM_QOS))
        self.diagnostics = self.node.create_publisher(DiagnosticArray, STATUS_TOPIC,
                                                      rclpy_qos(DIAGNOSTICS_QOS))
        self.clocks_published = 0
        self.statuses_published = 0

    def wait_for_recorder(self) -> None:
        """Wait until the recorder subscribed to both topics and says it is ready."""
        self.probe.spin_until(lambda: self.clock.get_subscription_count() > 0
                              and self.diagnostics.get_subscription_count() > 0
                              and self.node.count_publishers(PROGRESS_TOPIC) > 0,
                              timeout_s=30.0, what='the recorder')

    def tick(self, stamp: int) -> None:
        """Publish a clock."""
        self.clock.publish(Clock(clock=Time(nanoseconds=stamp).to_msg()))
        self.clocks_published += 1

    def status(self, stamp: int) -> None:
        """Publish diagnostics of run 1 at ``stamp``."""
        self.statuses_published += 1
        values = {StatusKey.RUN: '1', StatusKey.STATE: 'running',
                  f'{StatusKey.PUBLISHED_PREFIX}{CLOCK_TOPIC}': str(self.clocks_published),
                  f'{StatusKey.PUBLISHED_PREFIX}{DIAGNOSTICS}': str(self.statuses_published)}
        array = DiagnosticArray()
        array.header.stamp = Time(nanoseconds=stamp).to_msg()
        array.status = [DiagnosticStatus(name=self.node.get_fully_qualified_name(),
                                         values=[KeyValue(key=k, value=v)
                                                 for k, v in values.items()])]
        self.diagnostics.publish(array)

    def run(self, first: int, ticks: int, period_s: float = 0.002, origin_ns: int = 0) -> None:
        """Publish ticks ``first`` ... with a status every 50, paced ``period_s`` apart."""
        for tick in range(first, first + ticks):
            self.tick(origin_ns + tick * TICK_NS)
            if tick % 50 == 0:
                self.status(origin_ns + tick * TICK_NS)
            time.sleep(period_s)


def start_recorder(nodes: NodeProcesses, tmp_path: Path, name: str = 'recorder', **params):
    """Start a recorder of /clock and the diagnostics into tmp_path/bag; return it."""
    parameters = {'output': str(tmp_path / 'bag'), 'topics': [CLOCK_TOPIC, STATUS_TOPIC],
                  **params}
    return nodes.start('recorder', parameters, tmp_path / f'{name}.log'), tmp_path / 'bag'


def exit_code(process, timeout_s: float = EXIT_TIMEOUT_S):
    """Return a process's exit code (None if it still runs after ``timeout_s``)."""
    try:
        return process.wait(timeout_s)
    except subprocess.TimeoutExpired:
        return None


def clock_stamps(messages: dict) -> list:
    """Return the stamps of the /clock messages of a decoded bag."""
    return [stamp_ns(msg.clock) for _, msg in messages.get(CLOCK_TOPIC, [])]


def test_a_second_recorder_of_one_output_fails_before_discovery(nodes, tmp_path):
    """The second recorder of a bag directory exits 2 at once; the first goes on."""
    first, bag = start_recorder(nodes, tmp_path, 'first', discovery_timeout_s=60.0)
    deadline = time.monotonic() + 30.0
    while not bag.is_dir():
        assert first.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    started = time.monotonic()
    with NodeProcesses(nodes.env) as others:
        second, _ = start_recorder(others, tmp_path, 'second')
        assert exit_code(second) == ExitCode.BAD_CONFIGURATION
    assert 'Traceback' not in (tmp_path / 'second.log').read_text()
    assert time.monotonic() - started < 30.0  # well before the first's discovery timeout
    assert first.poll() is None
    assert list(bag.iterdir()) == []  # the second wrote nothing into the first's bag
    first.send_signal(signal.SIGINT)
    assert exit_code(first) == ExitCode.OK
    assert not bag.exists()  # nothing recorded: the first gave its claim up


def test_rosout_entries_of_the_herald_nodes_only(nodes, probe, tmp_path):
    """
    /rosout entries of sim_node (and the recorder) are recorded, other nodes' not.

    Their log time is sim time; those from before the first /clock get its stamp (the
    run's origin: here the accident's 1987 clock).
    """
    sim = StandIn(probe)
    recorder, bag = start_recorder(nodes, tmp_path,
                                   topics=[CLOCK_TOPIC, STATUS_TOPIC, '/rosout'])
    sim.wait_for_recorder()
    for i in range(3):
        sim.node.get_logger().info(f'stand-in line {i}')
        probe.node.get_logger().info(f'probe line {i}')
    time.sleep(0.5)
    sim.run(0, 20, origin_ns=ORIGIN_1987_NS)
    sim.node.get_logger().info('stand-in line 3')
    probe.node.get_logger().info('probe line 3')
    sim.run(20, 30, origin_ns=ORIGIN_1987_NS)
    time.sleep(1.0)
    recorder.send_signal(signal.SIGINT)
    assert exit_code(recorder) == ExitCode.OK
    entries = [(log_ns, log.name, log.msg) for log_ns, log in read_bag(bag)['/rosout']]
    assert [(log_ns, msg) for log_ns, name, msg in entries if name == 'sim_node'] == [
        *((ORIGIN_1987_NS, f'stand-in line {i}') for i in range(3)),
        (ORIGIN_1987_NS + 19 * TICK_NS, 'stand-in line 3')]
    assert {name for _, name, _ in entries} <= {'sim_node', 'recorder'}
    # Their stamp is that sim time too (rcl's wall-clock stamp is the publish time).
    logs = rosout_records(bag)
    assert logs and all(stamp == log_ns for _, log_ns, stamp, _ in logs)
    assert all(abs(publish_ns - time.time_ns()) < 3600 * NS for publish_ns, *_ in logs)


def rosout_records(bag: Path) -> list:
    """Return (publish ns, log ns, stamp ns, Log) of each /rosout entry, read with mcap."""
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(message.publish_time, message.log_time, stamp_ns(log.stamp), log)
                for _, _, message, log in reader.iter_decoded_messages(topics=['/rosout'])]


def test_live_and_offline_bags_stamp_the_same_events_alike(domain_id, tmp_path):
    """The player's /rosout entries carry the events' sim times in both bags (issue 22)."""
    scenario = tmp_path / 'helm.yaml'
    scenario.write_text(HELM_SCENARIO)
    live = tmp_path / 'live'
    assert replay(str(scenario), live, domain_id=domain_id) == 0
    offline = tmp_path / 'offline'
    run_with_bag(load_scenario(str(scenario)), offline, dt_s=1 / 50)

    def events(bag: Path) -> list:
        return [(log.msg, stamp, log_ns) for _, log_ns, stamp, log in rosout_records(bag)
                if log.name == 'scenario_player' and log.msg.startswith('event: ')]

    in_live, in_offline = events(live), events(offline)
    assert len(in_offline) == 5  # start, helm, rudder midships, end of the run, end
    assert in_live == in_offline
    assert in_offline[1][1] == ORIGIN_1987_NS + 25 * TICK_NS  # the helm at 0.5 s


# ---------------------------------------------------------------- with sim_node

def start_sim_and_recorder(nodes, tmp_path, probe, t_end_s: float = 600.0,
                           topics=tuple(SIM_TOPICS), **recorder_params):
    """
    Start sim_node (paused, then 5x real time) and a recorder of its topics.

    sim_node resumes once the recorder subscribes to every topic, as the player's
    ``wait_for_recorder`` has it (a recorder joining a running simulator has each topic
    from the moment its subscription matched: the first ticks ragged).  ``topics=None``:
    the recorder's default topics.
    """
    nodes.start('sim_node', {'scenario': 'run04', 'real_time_factor': 5.0,
                             'overrides': [f't_end_s={t_end_s}'], 'start_paused': True},
                tmp_path / 'sim_node.log')
    if topics is None:
        recorder = nodes.start('recorder', {'output': str(tmp_path / 'bag'), **recorder_params},
                               tmp_path / 'recorder.log')
        bag = tmp_path / 'bag'
    else:
        recorder, bag = start_recorder(nodes, tmp_path, topics=list(topics), **recorder_params)
    clocks = []
    probe.node.create_subscription(Clock, CLOCK_TOPIC, clocks.append,
                                   rclpy_qos(QosProfile(depth=1000)))

    def subscribed(topic: str) -> bool:
        infos = probe.node.get_subscriptions_info_by_topic(probe.node.resolve_topic_name(topic))
        return any(info.node_name == 'recorder' for info in infos)

    probe.spin_until(lambda: all(map(subscribed, SIM_TOPICS)), timeout_s=NODE_START_TIMEOUT_S,
                     what="the recorder's subscriptions")
    pause = probe.node.create_client(SetBool, 'pause')
    assert probe.call(pause, SetBool.Request(data=False)).success
    probe.spin_until(lambda: len(clocks) > min(50, 25 * t_end_s), timeout_s=30.0, what='ticks')
    return recorder, bag, clocks


def sim_statuses(messages: dict) -> list:
    """Return the values of sim_node's statuses in a decoded bag."""
    return [{pair.key: pair.value for pair in msg.status[0].values}
            for _, msg in messages[DIAGNOSTICS] if msg.status[0].name.endswith('sim_node')]


def test_a_simulator_without_a_player_is_recorded_to_the_end_of_its_run(
        nodes, probe, tmp_path):
    """The recorder's defaults on sim_node alone: one whole run, exit 0 at its end."""
    recorder, bag, _ = start_sim_and_recorder(nodes, tmp_path, probe, t_end_s=2.0,
                                              topics=None)
    assert exit_code(recorder, NODE_START_TIMEOUT_S) == ExitCode.OK
    messages = read_bag(bag)
    stamps = assert_whole_ticks(messages)
    assert stamps[0] == 0 and stamps[-1] == 2 * NS  # the whole run, from t = 0 to its end
    statuses = sim_statuses(messages)
    assert {values[StatusKey.RUN] for values in statuses} == {'1'}
    assert statuses[-1][StatusKey.STATE] == 'finished'
    published = {key[len(StatusKey.PUBLISHED_PREFIX):]: int(value)
                 for key, value in statuses[-1].items()
                 if key.startswith(StatusKey.PUBLISHED_PREFIX)}
    counted = {topic: len(messages.get(topic, [])) for topic in published}
    counted[DIAGNOSTICS] = len(statuses)
    assert counted == published
    assert '/scenario/events' not in messages
    assert any(log.name == 'sim_node' for _, log in messages['/rosout'])


def test_the_player_gone_while_the_simulator_is_paused_ends_the_bag_with_exit_1(
        nodes, probe, tmp_path):
    """A SIGKILLed player leaves the simulator paused at its next entry: exit 1, a bag."""
    scenario = tmp_path / 'helm.yaml'
    # The helm at 3 s of sim time, 6 s of wall time: the kill comes well before it even
    # when a loaded machine delays the probe's first tick by seconds.
    scenario.write_text(HELM_SCENARIO.replace('t_end_s: 1.5', 't_end_s: 60.0')
                        .replace('time_s: 0.5', 'time_s: 3.0')
                        .replace('time_s: 1.0', 'time_s: 3.5'))
    nodes.start('sim_node', {'scenario': str(scenario), 'real_time_factor': 0.5,
                             'start_paused': True}, tmp_path / 'sim_node.log')
    recorder = nodes.start('recorder', {'output': str(tmp_path / 'bag'),
                                        'dead_timeout_s': 2.0}, tmp_path / 'recorder.log')
    player = nodes.start('scenario_player', {'scenario': str(scenario),
                                             'wait_for_recorder': True, 'timeout_s': 90.0},
                         tmp_path / 'scenario_player.log')
    clocks = []
    probe.node.create_subscription(Clock, CLOCK_TOPIC, clocks.append,
                                   rclpy_qos(QosProfile(depth=1000)))
    probe.spin_until(lambda: clocks, timeout_s=NODE_START_TIMEOUT_S, what='the first tick')
    assert stamp_ns(clocks[-1].clock) < ORIGIN_1987_NS + 150 * TICK_NS
    player.kill()
    # Fast DDS drops a killed participant when its lease (20 s) expires.
    assert exit_code(recorder, NODE_START_TIMEOUT_S) == ExitCode.FAILURE
    messages = read_bag(tmp_path / 'bag')
    stamps = clock_stamps(messages)
    assert stamps[0] == ORIGIN_1987_NS and stamps[-1] == ORIGIN_1987_NS + 150 * TICK_NS
    assert sim_statuses(messages)[-1][StatusKey.PAUSED] == 'true'


def test_two_simulators_at_discovery_are_named(nodes, probe, tmp_path):
    """Two sim_nodes publishing /clock: nothing recorded, exit 1, both named."""
    first, second = StandIn(probe), StandIn(probe)
    recorder, bag = start_recorder(nodes, tmp_path)
    assert exit_code(recorder, NODE_START_TIMEOUT_S) == ExitCode.FAILURE
    log = (tmp_path / 'recorder.log').read_text()
    assert 'second simulator' in log and log.count('/sim_node') >= 2
    assert first.clocks_published == second.clocks_published == 0


def assert_whole_ticks(messages: dict, joined_late: bool = False) -> list:
    """
    Assert the bag holds whole ticks of one run, one after the other; return stamps.

    ``joined_late``: the recorder joined a running simulator, so each topic begins when
    its subscription matched (the simulator goes on meanwhile: a recorder paces it only
    once it is ready, every subscription matched); the ticks are whole from the first
    odom on, which is one of the ticks recorded.
    """
    stamps = clock_stamps(messages)
    assert len(stamps) > 20
    assert all(b - a == TICK_NS for a, b in zip(stamps, stamps[1:]))
    odom = [stamp_ns(msg.header.stamp) for _, msg in messages['/odom']]
    if joined_late:
        assert odom[0] in stamps
        stamps = [stamp for stamp in stamps if stamp >= odom[0]]
    assert odom == stamps or odom == stamps[:-1]  # the last tick may be cut after its clock
    return stamps


def test_a_reset_of_sim_node_ends_the_bag_with_the_run_before(nodes, probe, tmp_path):
    """Reset while recording: exit 3, the bag holds whole ticks up to the reset, once."""
    recorder, bag, clocks = start_sim_and_recorder(nodes, tmp_path, probe)
    reset = probe.node.create_client(Trigger, 'reset')
    probe.spin_until(lambda: len(clocks) > 150, what='3 s of sim time')
    reached_ns = stamp_ns(clocks[-1].clock)
    assert probe.call(reset, Trigger.Request()).success
    assert exit_code(recorder) == ExitCode.NEW_RUN
    stamps = assert_whole_ticks(read_bag(bag))
    assert stamps[-1] >= reached_ns


def test_a_second_sim_node_ends_the_bag(nodes, probe, tmp_path):
    """A second sim_node on the same names: exit 3, nothing of it in the bag."""
    recorder, bag, clocks = start_sim_and_recorder(nodes, tmp_path, probe)
    probe.spin_until(lambda: len(clocks) > 100, what='2 s of sim time')
    with NodeProcesses(nodes.env) as second:
        second.start('sim_node', {'scenario': 'run04', 'real_time_factor': 5.0},
                     tmp_path / 'second_sim_node.log')
        assert exit_code(recorder, NODE_START_TIMEOUT_S) == ExitCode.NEW_RUN
    assert_whole_ticks(read_bag(bag))


def test_a_killed_sim_node_ends_the_recording_with_exit_1(nodes, probe, tmp_path):
    """sim_node killed: after dead_timeout_s the recorder closes a complete bag, exit 1."""
    recorder, bag, clocks = start_sim_and_recorder(nodes, tmp_path, probe, dead_timeout_s=2.0)
    nodes.processes['sim_node'].kill()
    assert exit_code(recorder) == ExitCode.FAILURE
    assert_whole_ticks(read_bag(bag))


def test_sim_node_paused_is_alive_and_its_repeats_are_written_once(nodes, probe, tmp_path):
    """Paused, sim_node repeats its diagnostics: the recorder goes on and writes each once."""
    recorder, bag, _ = start_sim_and_recorder(nodes, tmp_path, probe, dead_timeout_s=1.5)
    pause = probe.node.create_client(SetBool, 'pause')
    assert probe.call(pause, SetBool.Request(data=True)).success
    time.sleep(4.0)
    assert recorder.poll() is None
    assert probe.call(pause, SetBool.Request(data=False)).success
    time.sleep(1.0)
    recorder.send_signal(signal.SIGINT)
    assert exit_code(recorder) == ExitCode.OK
    messages = read_bag(bag)
    stamps = [stamp_ns(msg.header.stamp) for _, msg in messages[DIAGNOSTICS]]
    counts = [msg.status[0].values for _, msg in messages[DIAGNOSTICS]]
    assert len(set(zip(stamps, map(str, counts)))) == len(stamps)


# ---------------------------------------------------------------- crashes, full disks

def test_sigkilled_recorder_loses_at_most_the_last_second(nodes, probe, tmp_path):
    """
    SIGKILL at random moments; ``herald-sim bag recover``; >= 99 % of the ticks before.

    What the recorder had written is what it announced on recorder/progress (the probe
    notes when); the recovered bag must hold every tick up to the last second before
    the kill, of sim time or of wall time, whichever is less, from the moment the
    topic's subscription matched (the recorder joins a running simulator).
    """
    nodes.start('sim_node', {'scenario': 'run04', 'real_time_factor': 2.0,
                             'overrides': ['t_end_s=600']}, tmp_path / 'sim_node.log')
    progress = []  # (wall s, stamp ns) of the recorder's progress
    probe.node.create_subscription(
        Clock, PROGRESS_TOPIC,
        lambda msg: progress.append((time.monotonic(), stamp_ns(msg.clock))),
        rclpy_qos(QosProfile(depth=1000)))
    rng = random.Random()
    for kill in range(3):
        bag = tmp_path / f'bag{kill}'
        progress.clear()
        with NodeProcesses(nodes.env) as recorders:
            recorder = recorders.start('recorder', {'output': str(bag),
                                                    'topics': list(SIM_TOPICS)},
                                       tmp_path / f'recorder{kill}.log')
            probe.spin_until(lambda: len(progress) > 1, timeout_s=30.0, what='the recorder')
            until = time.monotonic() + rng.uniform(1.5, 3.0)
            probe.spin_until(lambda: time.monotonic() > until, timeout_s=10.0)
            recorder.kill()
            killed_at = time.monotonic()
            recorder.wait()
        assert not (bag / 'metadata.yaml').exists()
        result = subprocess.run([sys.executable, '-m', 'herald_sim', 'bag', 'recover', str(bag)],
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 0, result.stderr
        written = [stamp for wall, stamp in progress if wall <= killed_at]
        second_ago = [stamp for wall, stamp in progress if wall <= killed_at - 1.0]
        guard_ns = max(written[-1] - NS, second_ago[-1] if second_ago else 0)
        messages = read_bag(bag)
        for topic in (CLOCK_TOPIC, '/odom'):
            if topic == CLOCK_TOPIC:
                stamps = set(clock_stamps(messages))
            else:
                stamps = {stamp_ns(msg.header.stamp) for _, msg in messages[topic]}
            # Joining a running simulator, each topic begins when its subscription
            # matched (JOIN_BOUND_NS).
            assert min(stamps) <= written[0] + JOIN_BOUND_NS
            expected = range(max(written[0], min(stamps)), guard_ns + 1, TICK_NS)
            assert len(expected) > 25
            assert len(stamps.intersection(expected)) >= 0.99 * len(expected), \
                (topic, min(stamps), written[0], guard_ns)


def assert_closed_what_it_could(bag: Path) -> None:
    """Assert a bag stopped by a full disk is complete, but for its last seconds."""
    assert (bag / 'metadata.yaml').is_file()
    assert_whole_ticks(read_bag(bag), joined_late=True)


def test_a_full_disk_stops_the_recorder_with_exit_1_and_a_readable_bag(
        nodes, probe, tmp_path, small_disk):
    """ENOSPC: the recorder closes the bag without its last chunks and exits 1."""
    nodes.start('sim_node', {'scenario': 'run04', 'real_time_factor': 10.0,
                             'overrides': ['t_end_s=600']}, tmp_path / 'sim_node.log')
    log = tmp_path / 'recorder.log'
    recorder = nodes.start('recorder', {'output': str(small_disk / 'bag'),
                                        'topics': list(SIM_TOPICS)}, log)
    assert exit_code(recorder, 60.0) == ExitCode.FAILURE
    assert 'Traceback' not in log.read_text()
    assert_closed_what_it_could(small_disk / 'bag')


def test_a_write_error_stops_the_recorder_with_exit_1_and_a_readable_bag(nodes, tmp_path):
    """A file size limit (RLIMIT_FSIZE: EFBIG, as a full disk fails a write) likewise."""
    nodes.start('sim_node', {'scenario': 'run04', 'real_time_factor': 10.0,
                             'overrides': ['t_end_s=600']}, tmp_path / 'sim_node.log')
    parameters = tmp_path / 'recorder.yaml'
    bag = tmp_path / 'bag'
    parameters.write_text(yaml.safe_dump({'recorder': {'ros__parameters': {
        'output': str(bag), 'topics': list(SIM_TOPICS)}}}))
    with open(tmp_path / 'recorder.log', 'w') as log:
        recorder = subprocess.Popen(
            ['prlimit', f'--fsize={1_500_000}', sys.executable, '-m', 'herald_sim.ros.recorder',
             '--ros-args', '--params-file', str(parameters)],
            env=nodes.env, stdout=log, stderr=subprocess.STDOUT)
    try:
        assert exit_code(recorder, 60.0) == ExitCode.FAILURE
    finally:
        if recorder.poll() is None:
            recorder.kill()
    assert 'Traceback' not in (tmp_path / 'recorder.log').read_text()
    assert (bag / 'bag.mcap').stat().st_size <= 1_500_000
    assert_closed_what_it_could(bag)


def test_replay_reports_a_recorder_stopped_by_a_full_disk(domain_id, small_disk):
    """herald-sim replay onto a full disk exits non-zero."""
    result = subprocess.run(
        [sys.executable, '-m', 'herald_sim', 'replay', 'run02', '--bag',
         str(small_disk / 'bag')], capture_output=True, text=True, timeout=180,
        env={**os.environ, 'ROS_DOMAIN_ID': str(domain_id)})
    assert result.returncode != 0
    assert 'Traceback' not in result.stderr
