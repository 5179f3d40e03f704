"""
The recorder's shell in the test process: discovery, readiness, the loop, the close.

A real ``SimNode`` (on a fake wall clock, as in test_sim_node_shell.py) and the
``Recorder`` are built here in one private domain with one rclpy context; the test
turns both (the simulator's batches, the recorder's steps) and reads the bag with
rosbags.  The recorder's decisions are tested in test_recording.py, its process (signals,
exit codes, bags on disk) in test_recorder.py; this is the wiring between them.
"""

import time

from herald_sim.config import ConfigError
from herald_sim.interface.exit_codes import ExitCode
from herald_sim.interface.topics import CLOCK_TOPIC, ROSOUT_TOPIC
from herald_sim.ros import recorder as recorder_module
from herald_sim.ros.node_main import NodeError
from herald_sim.ros.recorder import Recorder
from herald_sim.ros.sim_node import SimNode
from herald_sim.runtime.timeline import NANOSECONDS
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import SetBool

CONDITION_TIMEOUT_S = 60.0
"""Longest wall time a condition of the graph or DDS may take (a loaded machine)."""


class NoStop:
    """A stop request that never comes."""

    signal_name = ''

    def __bool__(self) -> bool:
        return False


class StopNow(NoStop):
    """A stop request that has come (SIGINT)."""

    signal_name = 'SIGINT'

    def __bool__(self) -> bool:
        return True


class FakeClock:
    """Monotonic nanoseconds moving 0.1 ms at every reading: free-running batches end."""

    def __init__(self) -> None:
        self.ns = 10**12

    def __call__(self) -> int:
        self.ns += 100_000
        return self.ns


def until(done, what: str) -> None:
    """Wait for a condition of the graph or DDS (not for a time): fail after the bound."""
    deadline = time.monotonic() + CONDITION_TIMEOUT_S
    while not done():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out waiting for {what}')
        time.sleep(0.01)


@pytest.fixture
def built(context):
    """Return a function building nodes of the test's context, destroyed after the test."""
    nodes = []

    def build(cls, **options):
        node = cls(context=context, **options)
        nodes.append(node)
        return node

    yield build
    for node in reversed(nodes):
        node.destroy_node()


def overrides(**parameters) -> dict:
    return {'parameter_overrides': [Parameter(name, value=value)
                                    for name, value in parameters.items()]}


def simulator(built, **parameters) -> SimNode:
    """Return a started sim_node of a 1 s run04, paused at t = 0, free-running."""
    sim = built(SimNode, now_ns=FakeClock(), **overrides(
        scenario='run04', overrides=['t_end_s=1.0'], start_paused=True,
        real_time_factor=0.0, **parameters))
    sim.start()
    return sim


def recorder(built, tmp_path, **parameters) -> Recorder:
    """Return a recorder into ``tmp_path``/bag (unless ``output`` is given)."""
    return built(Recorder, **overrides(**{'output': str(tmp_path / 'bag'), **parameters}))


def read_counts(bag) -> dict:
    """Return {topic: messages} and the first /clock's stamp of a bag read with rosbags."""
    counts: dict = {}
    first_clock = None
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, _, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == CLOCK_TOPIC and first_clock is None:
                stamp = reader.deserialize(raw, connection.msgtype).clock
                first_clock = stamp.sec * NANOSECONDS + stamp.nanosec
    return counts, first_clock


# ---------------------------------------------------------------- a whole recording

def test_a_ready_recorder_takes_the_run_from_its_first_tick_to_its_end(built, tmp_path):
    """
    Discovery, readiness, the simulator's wait for it, every message of the run, exit 0.

    The recorder creates recorder/progress only once DDS has matched each subscription;
    the simulator, told to wait for one recorder, runs its first tick only once its graph
    shows that recorder on every topic; the bag then holds every message the simulator
    published, its first tick's too, and the recorder ends at the end of the run.
    """
    sim = simulator(built)
    rec = recorder(built, tmp_path)
    types = rec.discover(NoStop())
    assert types is not None and CLOCK_TOPIC in types and ROSOUT_TOPIC in types
    rec.start(types)
    until(lambda: rec.step() or rec._progress is not None, "the recorder's readiness")
    assert rec.ready()
    until(lambda: rec.step() or rec.recording.sim_state, 'the latched paused status')
    until(lambda: sim.recorder_count() == 1, 'the simulator to see the recorder')
    sim.set_parameters([Parameter('wait_for_recorders', value=1)])
    sim._on_pause(SetBool.Request(data=False), SetBool.Response())
    executor = SingleThreadedExecutor(context=sim.context)
    executor.add_node(sim)
    try:
        def turn() -> bool:
            sim.pacer.run_batch()
            executor.spin_once(timeout_sec=0.0)  # the recorder's progress reaches it
            rec.step()
            rec.look_around()
            return rec.recording.scenario_over()

        until(turn, 'the end of the run in the bag')
    finally:
        executor.shutdown()
    assert sim.loop.ended and sim.get_parameter('wait_for_recorders').value == 0
    assert rec.close() == ExitCode.OK
    counts, first_clock_ns = read_counts(tmp_path / 'bag')
    assert first_clock_ns == sim.loop.origin_ns  # tick 0, at t = 0
    assert sim.published[CLOCK_TOPIC] == round(1.0 * sim.settings.rate_hz) + 1
    assert {topic: counts.get(topic, 0) for topic in sim.published} == sim.published


def test_a_stop_closes_a_complete_bag_and_an_error_an_incomplete_one(
        built, tmp_path, monkeypatch):
    """_record: SIGINT before any tick closes the bag (exit 0); a dead simulator exits 1."""
    simulator(built)
    rec = recorder(built, tmp_path)
    rec.start(rec.discover(NoStop()))
    executor = SingleThreadedExecutor(context=rec.context)
    executor.add_node(rec)
    try:
        assert recorder_module._record(rec, executor, StopNow()) == ExitCode.OK
        second = recorder(built, tmp_path / 'second')
        second.start(second.discover(NoStop()))
        monkeypatch.setattr(second.recording, 'look_around', lambda: 'the simulator is dead')
        assert recorder_module._record(second, executor, NoStop()) == ExitCode.FAILURE
    finally:
        executor.shutdown()
    counts, _ = read_counts(tmp_path / 'bag')
    assert counts.get(CLOCK_TOPIC, 0) == 0  # readable, and nothing of a run that never ran


def test_a_write_error_keeps_what_it_can_and_says_how_much(built, tmp_path, monkeypatch):
    simulator(built)
    rec = recorder(built, tmp_path)
    rec.start(rec.discover(NoStop()))
    lost = []
    monkeypatch.setattr(rec.writer, 'close_after_error', lambda: lost.append(1) or 7)
    rec.close_after_error(OSError(28, 'No space left on device'))
    assert lost == [1]

    def fails_again():
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(rec.writer, 'close_after_error', fails_again)
    rec.close_after_error(OSError(28, 'No space left on device'))  # logged, not raised


# ---------------------------------------------------------------- discovery and parameters

def test_discovery_names_what_is_missing_a_second_clock_and_two_types(
        built, tmp_path, context, domain_id):
    """Each refusal before recording; the second publishers are of another participant."""
    rec = recorder(built, tmp_path, discovery_timeout_s=0.2)
    with pytest.raises(NodeError, match=r'no publisher of .*/clock.* found in 0.2 s'):
        rec.discover(NoStop())
    assert rec.discover(StopNow()) is None
    other = rclpy.Context()
    rclpy.init(context=other, domain_id=domain_id)
    first = rclpy.create_node('one', context=context)
    second = rclpy.create_node('two', context=other)
    try:
        publishers = [(node, node.create_publisher(Clock, CLOCK_TOPIC, 10))
                      for node in (first, second)]
        clocks = recorder(built, tmp_path / 'clocks', topics=[CLOCK_TOPIC])
        until(lambda: clocks.count_publishers(CLOCK_TOPIC) == 2, 'two clocks in the graph')
        with pytest.raises(NodeError, match=r'2 publishers of /clock \(nodes /one, /two\)'):
            clocks.discover(NoStop())
        for node, publisher in publishers:
            node.destroy_publisher(publisher)
        first.create_publisher(Clock, 'mixed', 10)
        second.create_publisher(String, 'mixed', 10)
        mixed = recorder(built, tmp_path / 'mixed', topics=['/mixed'])
        until(lambda: mixed.count_publishers('/mixed') == 2
              and not mixed.count_publishers(CLOCK_TOPIC), 'both types, no clock')
        with pytest.raises(NodeError, match='more than one type'):
            mixed.discover(NoStop())
    finally:
        first.destroy_node()
        second.destroy_node()
        rclpy.shutdown(context=other)


@pytest.mark.parametrize('parameters, key', [
    ({'output': ''}, 'output'), ({'compression': 'lz4'}, 'compression'),
    ({'dead_timeout_s': 0.0}, 'dead_timeout_s'),
    ({'discovery_timeout_s': -1.0}, 'discovery_timeout_s')])
def test_bad_parameters_name_their_key(built, tmp_path, parameters, key):
    with pytest.raises(ConfigError, match=key):
        recorder(built, tmp_path, **parameters)
    assert not (tmp_path / 'bag').exists()  # refused before the output is claimed


def test_an_existing_output_is_refused_before_discovery(built, tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(ConfigError, match='output'):
        recorder(built, tmp_path)


def test_the_scenario_parameter_goes_into_the_bags_custom_data(built, tmp_path):
    """The bag's custom_data: the scenario as resolved, with the overrides applied."""
    rec = recorder(built, tmp_path, scenario='run04', overrides=['t_end_s=2.0'])
    assert rec.custom_data == recorder_module.scenario_custom_data('run04', '', ['t_end_s=2.0'])
    assert rec.custom_data != recorder_module.scenario_custom_data('run04', '', [])
