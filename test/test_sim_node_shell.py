"""
sim_node's shell in the test process: its parameters, services, commands, help and run.

The node is built here, in a private domain with its own rclpy context, on a fake wall
clock, and its callbacks are called directly (what a remote caller's request reaches);
the pacer (``test/test_pacer.py``) drives the ticks.  What is checked is the node's
state and what its publishers really are (the ROS graph), not text it printed.
"""

import json
import math
import threading
import time

from herald_sim.config import ConfigError
from herald_sim.config.resources import config_dir, scenario_path
from herald_sim.interface.topics import LIVE_TF, PACING_WINDOW_TICKS, TF_TOPIC
from herald_sim.ros import node_main, sim_node
from herald_sim.ros.messages import status_values
from herald_sim.ros.sim_node import (
    HELP, PARAMETERS, REBUILD_PARAMETERS, SimNode, spin, wait_for_kernel)
from herald_sim.runtime.pacer import RECORDER_WAIT_S
from herald_sim.runtime.timeline import NANOSECONDS
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

MS = 1_000_000
RCLPY_SERVICES = ('describe_parameters', 'get_parameter_types', 'get_parameters',
                  'get_type_description', 'list_parameters', 'set_parameters',
                  'set_parameters_atomically')
"""The services rclpy gives every node (parameters, type descriptions)."""
RCLPY_PUBLICATIONS = ('/rosout', '/parameter_events')


class FakeClock:
    """Monotonic nanoseconds that move when told, and by ``step_ns`` at every reading."""

    def __init__(self, step_ns: int = 0) -> None:
        self.ns = 10**12
        self.step_ns = step_ns

    def __call__(self) -> int:
        self.ns += self.step_ns
        return self.ns


FREE = 100_000
"""Step of the fake clock of free-running tests: a batch ends after about 100 readings."""


@pytest.fixture
def make_node(context):
    """Return a function building a SimNode with parameters, destroyed after the test."""
    built = []

    def make(clock=None, **parameters) -> SimNode:
        node = SimNode(now_ns=clock or FakeClock(FREE), context=context,
                       parameter_overrides=[Parameter(name, value=value)
                                            for name, value in parameters.items()])
        built.append(node)
        return node

    yield make
    for node in built:
        node.destroy_node()


class Statuses:
    """The statuses the node publishes, as dicts, taken at the publisher."""

    def __init__(self, node: SimNode) -> None:
        self.values = []
        publish = node._status_publisher.publish

        def record(message) -> None:
            self.values.append(status_values(message))
            publish(message)

        node._status_publisher.publish = record

    @property
    def last(self) -> dict:
        return self.values[-1]


def started(make_node, clock=None, **parameters):
    """Return a started node (kernel ready), its clock and its statuses."""
    clock = clock or FakeClock(FREE)
    node = make_node(clock, **parameters)
    statuses = Statuses(node)
    node.start()
    return node, clock, statuses


def run_free_until(node: SimNode, done, batches: int = 10_000) -> None:
    """Run free-running batches until ``done()``, failing after ``batches``."""
    for _ in range(batches):
        if done():
            return
        node.pacer.run_batch()
    pytest.fail('the condition never came')


# ---------------------------------------------------------------- help and graph

def test_help_names_every_topic_and_service_the_node_really_creates(make_node):
    """The graph's view of an in-process node: topics, types and services as --help says."""
    node, _, _ = started(make_node, start_paused=True)
    name, namespace = node.get_name(), node.get_namespace()
    published = {topic: types for topic, types in
                 node.get_publisher_names_and_types_by_node(name, namespace)
                 if topic not in RCLPY_PUBLICATIONS}
    subscribed = dict(node.get_subscriber_names_and_types_by_node(name, namespace))
    services = {service.rsplit('/', 1)[-1]: types for service, types in
                node.get_service_names_and_types_by_node(name, namespace)
                if service.rsplit('/', 1)[-1] not in RCLPY_SERVICES}

    def resolved(rows):
        return {node.resolve_topic_name(topic): [msg_type] for topic, msg_type, _ in rows
                if LIVE_TF or topic != TF_TOPIC}

    assert resolved(HELP.publishes) == published
    assert resolved(HELP.subscribes) == {
        topic: types for topic, types in subscribed.items() if topic != '/parameter_events'}
    assert {service: [srv_type] for service, srv_type, _ in HELP.services} == services
    assert '/markers/scene' in published


def test_the_help_lists_every_parameter_with_its_default(make_node):
    node = make_node()
    declared = {name for name in node._parameters if name != 'use_sim_time'
                and name != 'start_type_description_service'}
    assert set(HELP.parameters) == declared
    assert all(node.get_parameter(name).value == (
        list(default) if isinstance(default, tuple) else default)
        for name, (default, _) in HELP.parameters.items())


def test_a_change_reloads_the_scenario_exactly_when_its_description_says_so(make_node):
    """Each writable parameter changed alone: a new run iff REBUILD_PARAMETERS, as described."""
    node, _, _ = started(make_node, start_paused=True, scenario='run02')
    new_values = {'model_file': str(config_dir() / 'herald.yaml'),
                  'scenario': str(scenario_path('run04')), 'overrides': ['initial.speed_kn=17.0'],
                  'rate_hz': 25.0, 'substeps': 2, 'integrator': 'pade',
                  'real_time_factor': 3.0, 'odom_frame': 'world',
                  'footprint_frame': 'ship_footprint', 'base_frame': 'ship',
                  'pause_at_s': 2.0, 'wait_for_recorders': 1}
    writable = {name for name, (_, d) in PARAMETERS.items() if not d.read_only}
    assert set(new_values) == writable
    for name, value in new_values.items():
        runs = node.runs
        [result] = node.set_parameters([Parameter(name, value=value)])
        assert result.successful, (name, result.reason)
        reloaded = node.runs == runs + 1
        assert reloaded == (name in REBUILD_PARAMETERS), name
        description = PARAMETERS[name][1].description
        assert ('reloads the scenario' in description) == reloaded, name
        assert ('Applies live' in description) != reloaded, name


# ---------------------------------------------------------------- parameters

def test_bad_parameter_changes_are_rejected_whole_and_change_nothing(make_node):
    node, _, statuses = started(make_node, start_paused=True)
    settings, runs = node.settings, node.runs
    for changes, reason in (
            ({'rate_hz': -5.0}, 'rate_hz'), ({'scenario': 'nonexistent'}, 'nonexistent'),
            ({'overrides': ['options.water_formula=banana']}, 'banana'),
            ({'integrator': 'euler'}, 'euler'), ({'odom_frame': 'base_link'}, 'differ'),
            ({'base_frame': 'a b'}, 'base_frame'), ({'odom_frame': ''}, 'odom_frame'),
            ({'start_paused': False}, 'read-only'), ({'use_sim_time': True}, 'use_sim_time'),
            ({'rate_hz': 1000.0, 'overrides': ['t_end_s=1e9']}, 'rate_hz')):
        result = node.set_parameters_atomically(
            [Parameter(name, value=value) for name, value in changes.items()])
        assert not result.successful and reason in result.reason, (changes, result.reason)
        assert node.settings == settings and node.runs == runs
    [result] = node.set_parameters([Parameter('rate_hz', value=100)])  # an integer
    assert result.successful and node.settings.rate_hz == 100.0 and node.runs == runs + 1


def test_a_failing_change_is_rejected_and_the_node_goes_on(make_node, monkeypatch):
    node, _, _ = started(make_node, start_paused=True)

    def broken(_parameters):
        raise KeyError('x')

    monkeypatch.setattr(node, '_apply', broken)
    [result] = node.set_parameters([Parameter('real_time_factor', value=2.0)])
    assert not result.successful and 'KeyError' in result.reason


def test_use_sim_time_at_start_up_is_refused(make_node):
    with pytest.raises(ConfigError, match='use_sim_time'):
        make_node(use_sim_time=True)


def test_a_change_of_pace_makes_the_timer_of_that_pace(make_node):
    node, _, _ = started(make_node, start_paused=True, real_time_factor=2.0)
    assert node._timer.timer_period_ns == 10 * MS  # 50 Hz at 2 x
    node.set_parameters([Parameter('real_time_factor', value=0.0)])
    assert node._timer is None and node.pacer.free_running
    node.set_parameters([Parameter('rate_hz', value=1000.0),
                         Parameter('real_time_factor', value=10.0)])
    assert node._timer.timer_period_ns == 1 * MS  # not faster than MIN_TIMER_PERIOD_S


def test_new_frames_apply_to_the_next_messages(make_node):
    """A frame changed while paused: the next odometry published carries it (no new run)."""
    node, _, _ = started(make_node, start_paused=True, real_time_factor=0.0)
    [result] = node.set_parameters([Parameter('odom_frame', value='world')])
    assert result.successful and node.runs == 1
    sent = []
    node._state_publishers['odom'].publish = sent.append
    node._on_pause(SetBool.Request(data=False), SetBool.Response())
    run_free_until(node, lambda: sent)
    odom = sent[0] if isinstance(sent[0], Odometry) else deserialize_message(sent[0], Odometry)
    assert (odom.header.frame_id, odom.child_frame_id) == ('world', 'base_link')


# ---------------------------------------------------------------- services and commands

def test_pause_reset_and_a_gate(make_node):
    """pause_at_s pauses at its tick, after the clock; pause false resumes; reset restarts."""
    node, clock, statuses = started(make_node, scenario='run04', real_time_factor=0.0,
                                    pause_at_s=0.5)
    run_free_until(node, lambda: node.pacer.paused)
    assert node.loop.time_ns == NANOSECONDS // 2
    assert node.get_parameter('pause_at_s').value == -1.0
    assert statuses.last['paused'] == 'true' and float(statuses.last['model time s']) == 0.5
    clocks = node.published['/clock']
    assert clocks == 26 and node.published['/odom'] == 25  # the gate's tick: clock only
    response = node._on_pause(SetBool.Request(data=False), SetBool.Response())
    assert response.success and not node.pacer.paused
    run_free_until(node, lambda: node.published['/clock'] > 2 * clocks)
    assert node.published['/odom'] == node.published['/clock']
    response = node._on_pause(SetBool.Request(data=True), SetBool.Response())
    assert response.success and 'paused' in response.message and node.pacer.paused
    assert node._on_pause(SetBool.Request(data=True), SetBool.Response()).success
    node.pacer.run_batch()
    assert node.published['/clock'] == node.published['/odom']  # nothing while paused
    response = node._on_reset(Trigger.Request(), Trigger.Response())
    assert response.success and node.runs == 2 and node.loop.time_ns == 0
    assert statuses.last['run'] == '2' and statuses.last['paused'] == 'true'


def test_commands_are_applied_clamped_or_rejected_and_counted(make_node):
    node, _, statuses = started(make_node, start_paused=True)
    limit = node.sim.scenario.config.rudder.max_angle_rad
    node._on_rudder_command(Float64(data=0.1))  # ROS: > 0 port helm; the model: starboard
    assert node.sim.sample().inputs.rudder_cmd_rad == pytest.approx(-0.1)
    assert node.counters.rejected_commands == node.counters.clamped_commands == 0
    for value in (math.nan, math.inf, -math.inf):
        node._on_rudder_command(Float64(data=value))
        node._on_throttle_command(Float64(data=value))
    assert node.counters.rejected_commands == 6
    node._on_rudder_command(Float64(data=10.0))
    node._on_throttle_command(Float64(data=-3.0))
    assert node.counters.clamped_commands == 2
    inputs = node.sim.sample().inputs
    assert (inputs.rudder_cmd_rad, inputs.throttle) == (pytest.approx(-limit), -1.0)
    assert statuses.values[-1]['rejected commands'] == '0'  # counted in the next status
    node._on_pause(SetBool.Request(data=False), SetBool.Response())
    node.loop.report_status(paused=False)
    assert (statuses.last['rejected commands'], statuses.last['clamped commands']) == ('6', '2')


def test_progress_reports_of_this_run_hold_the_ticks(make_node, monkeypatch):
    """A recorder's progress sets the window; one from before a reset is ignored."""
    node, clock, _ = started(make_node, scenario='run04', real_time_factor=0.0)
    monkeypatch.setattr(node, 'recorder_count', lambda: 1)
    node.pacer.run_batch()
    assert node.loop.tick == -1 + PACING_WINDOW_TICKS + 1  # ticks 0 to 50, none written
    origin_ns = node.loop.origin_ns

    def progress(ns: int) -> Clock:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(origin_ns + ns, NANOSECONDS)
        return msg

    node._on_progress(progress(10 * NANOSECONDS))  # after this run's time: not this run's
    node.pacer.run_batch()
    assert node.loop.tick == -1 + PACING_WINDOW_TICKS + 1
    node._on_progress(progress(NANOSECONDS // 5))  # tick 10 written
    assert node.pacer.written_tick == 10
    node.pacer.run_batch()
    assert node.loop.tick == 10 + PACING_WINDOW_TICKS + 1


def test_the_run_waits_for_the_recorders_the_player_names_then_forgets_them(
        make_node, context):
    """wait_for_recorders holds the first tick until a recorder subscribes every topic."""
    node, clock, _ = started(make_node, start_paused=True, real_time_factor=0.0)
    node.set_parameters([Parameter('wait_for_recorders', value=1)])
    node._on_pause(SetBool.Request(data=False), SetBool.Response())
    node.pacer.run_batch()
    assert node.loop.next_tick == 0  # nobody records yet
    recorder = rclpy.create_node('recorder', context=context)
    try:
        for publisher in node._own_publishers():
            recorder.create_subscription(publisher.msg_type, publisher.topic_name,
                                         lambda _: None, 10)
        recorder.create_publisher(Clock, node._progress.topic_name, 10)
        deadline = time.monotonic() + 30.0  # the graph and DDS match them: a condition
        while not node.loop.next_tick and time.monotonic() < deadline:
            node.pacer.run_batch()
            time.sleep(0.005)
        assert node.loop.next_tick > 0 and not node.pacer.paused
        assert node.subscribers_connected()
        assert node.get_parameter('wait_for_recorders').value == 0
    finally:
        recorder.destroy_node()


def test_a_wait_for_recorders_that_never_come_gives_way_after_its_bound(make_node):
    node, clock, _ = started(make_node, start_paused=True, real_time_factor=0.0)
    node.set_parameters([Parameter('wait_for_recorders', value=2)])
    node._on_pause(SetBool.Request(data=False), SetBool.Response())
    node.pacer.run_batch()
    assert node.loop.next_tick == 0
    clock.ns += round(RECORDER_WAIT_S * NANOSECONDS)
    node.pacer.run_batch()
    assert node.loop.next_tick > 0 and node.get_parameter('wait_for_recorders').value == 0


# ---------------------------------------------------------------- statuses and statistics

def test_statuses_measure_the_pace_and_repeat_while_nothing_goes_out(make_node, tmp_path):
    clock = FakeClock()
    node, _, statuses = started(make_node, clock, scenario='run04', real_time_factor=1.0)
    for _ in range(100):  # 2 s at 50 Hz, each timer call on time
        clock.ns += 20 * MS
        node.pacer.run_due()
    assert node.published['/clock'] == 100
    assert [float(s['model time s']) for s in statuses.values] == [0.0, 1.0]
    assert float(statuses.last['real-time factor']) == 1.0
    assert int(statuses.last['missed ticks']) == 0
    count = len(statuses.values)
    node._repeat_status()  # the last went out at tick 50, 980 ms ago: again, unchanged
    assert len(statuses.values) == count + 1 and statuses.last == statuses.values[-2]
    node._repeat_status()  # one went out just now
    assert len(statuses.values) == count + 1
    clock.ns += 500 * MS
    node._repeat_status()
    assert len(statuses.values) == count + 2 and node.repeats == 2
    stats = node.statistics()
    assert stats['ticks'] == 100 and stats['missed_ticks'] == 0
    assert stats['running_wall_s'] == pytest.approx(2.5)
    assert stats['tick_lateness_ms']['samples'] == 100
    assert stats['published']['/clock'] == 100 and stats['run'] == 1


def test_a_run_ends_and_sim_time_stops(make_node):
    node, clock, statuses = started(make_node, scenario='run02', real_time_factor=0.0,
                                    overrides=['t_end_s=2.0'])
    run_free_until(node, lambda: node.loop.ended)
    assert node.loop.time_ns == 2 * NANOSECONDS and statuses.last['state'] == 'finished'
    ticks = node.published['/clock']
    clock.ns += NANOSECONDS
    node.pacer.run_batch()
    assert node.published['/clock'] == ticks == 101
    assert node.statistics()['missed_ticks'] is None  # free-running


# ---------------------------------------------------------------- the process around it

class StopAfter:
    """A stop request that becomes true after ``calls`` checks."""

    def __init__(self, calls: int) -> None:
        self.calls = calls

    def __bool__(self) -> bool:
        self.calls -= 1
        return self.calls < 0


def test_spin_serves_free_running_batches_and_survives_a_failing_callback(make_node):
    node, _, _ = started(make_node, scenario='run04', real_time_factor=0.0)
    assert node.pacer.free_running
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    failures = []

    class Failing:
        def spin_once(self, timeout_sec: float) -> None:
            failures.append(timeout_sec)
            raise RuntimeError('a broken callback')

    try:
        spin(node, executor, StopAfter(5))
        assert node.published['/clock'] > 5
        spin(node, Failing(), StopAfter(3))
        assert len(failures) == 3
        node._on_pause(SetBool.Request(data=True), SetBool.Response())
        spin(node, executor, StopAfter(1))  # paused: the executor alone
    finally:
        executor.shutdown()


def test_the_kernel_compile_is_reported_and_its_failure_raised(make_node, monkeypatch):
    node = make_node()
    statuses = Statuses(node)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    reported = threading.Event()
    report_compiling = node.report_compiling

    def report() -> None:
        report_compiling()
        reported.set()

    def compiling(scenario, on_compiling) -> None:
        on_compiling()  # numba compiles: the node says so before it is done
        assert reported.wait(60)

    monkeypatch.setattr(node, 'report_compiling', report)
    try:
        monkeypatch.setattr(sim_node, 'compile_kernel', compiling)
        assert wait_for_kernel(node, executor, StopAfter(10**6))
        assert statuses.last['state'] == 'compiling' and statuses.last['run'] == '0'

        def failing_compile(scenario, on_compiling):
            raise ValueError('no kernel')

        monkeypatch.setattr(sim_node, 'compile_kernel', failing_compile)
        with pytest.raises(ValueError, match='no kernel'):
            wait_for_kernel(node, executor, StopAfter(10**6))
    finally:
        executor.shutdown()


def test_a_stop_during_the_compile_ends_the_wait(make_node, monkeypatch):
    node = make_node()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    release = threading.Event()
    monkeypatch.setattr(sim_node, 'compile_kernel', lambda scenario, on: release.wait(60))
    try:
        assert not wait_for_kernel(node, executor, StopAfter(0))
    finally:
        release.set()
        executor.shutdown()


def test_main_runs_a_scenario_to_its_end_and_writes_its_statistics(
        domain_id, monkeypatch, tmp_path):
    """The process's main, in this process: start, run free to the end, stop, statistics."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain_id))
    # The teardown watchdog exits the process: here that would be pytest's, so give a
    # loaded machine all the time it needs.
    monkeypatch.setattr(node_main, 'TEARDOWN_TIMEOUT_S', 600.0)
    real_spin = sim_node.spin

    def spin_to_the_end(node, executor, stop):
        class Ended:
            def __bool__(self) -> bool:
                return bool(stop) or node.loop.ended

        real_spin(node, executor, Ended())

    monkeypatch.setattr(sim_node, 'spin', spin_to_the_end)
    stats_file = tmp_path / 'stats.json'
    code = sim_node.main(['--ros-args', '-p', 'scenario:=run02', '-p', 'real_time_factor:=0.0',
                          '-p', 'overrides:=[t_end_s=1.0]', '-p', f'stats_file:={stats_file}'])
    assert code == 0
    stats = json.loads(stats_file.read_text())
    assert stats['scenario'] == 'run02' and stats['ticks'] == 51
    assert stats['sim_time_s'] == 1.0 and stats['published']['/clock'] == 51
    assert sim_node.main(['--help']) == 0
