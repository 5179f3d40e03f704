"""
ROS 2 node ``scenario_player``: play a scenario through the simulator, on sim time.

    python -m herald_sim.ros.scenario_player --ros-args -p scenario:=run02

It waits for the simulator's services and pauses it.  If the simulator already holds
this scenario (same file, same overrides) in a run that has not started (paused, no
tick published: ``sim_node`` started with ``start_paused`` and the same scenario, as
``herald-sim replay`` and the launch file do), it plays that run; otherwise it sets
the simulator's ``scenario`` and ``overrides`` (atomically), which starts a new run,
paused at t = 0.  Then, if ``wait_for_recorder``, it waits until another node
subscribes to every one of ``recorder_topics`` and a recorder says it is ready (it
publishes recorder/progress once its subscriptions are matched), at most ``timeout_s``;
the first resumption then asks the simulator to wait for those recorders too
(``wait_for_recorders``: its graph may show them later than the player's), and plays the
timeline as the offline runner does (``herald_sim.runtime.offline.play``, through the
same ``Timeline``): the entries at t = 0 before the first tick, then the simulator is
resumed with its ``pause_at_s`` set to the next entry's time, and the entry's rudder
(converted to the ROS sign, > 0 port helm) and throttle commands are sent while it
waits there, so they act from exactly their tick.  The run is never reset once a
recorder may be listening, so a bag holds this one run only.

Every step is an event, announced on scenario/events (reliable, transient local),
logged ('event: ...', so on /rosout too) and reported in the player's own status on
/diagnostics, stamped with the event's sim time.  When the simulator reports the run
over (capsize or end time) it announces the outcome and 'end' and exits 0; any
failure exits non-zero with a message.

Every wait for the simulator gives up after ``timeout_s``, except while the simulator
reports that it is compiling the model kernel (the first start of a new install, 20 s
to a minute): the wait then goes on, ``timeout_s`` counted from its last such status.
On SIGINT or SIGTERM it stops at once and exits 0: while playing, it pauses the
simulator if that is still in the graph (at most ``STOP_CALL_TIMEOUT_S``) and announces
'aborted by SIGINT' and 'end' (a recorder closes its bag); it never calls a simulator
that has left.
"""

from collections import deque
import os
from pathlib import Path
import time
from typing import Deque, Dict, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray
from herald_sim.config import load_scenario, scenario_path
from herald_sim.interface.exit_codes import ExitCode
from herald_sim.interface.frames import ros_rudder_from_model
from herald_sim.interface.topics import (
    CLOCK_TOPIC, COMMAND_QOS, COMPILING, COMPILING_FRESH_S, DIAGNOSTICS_QOS, EVENT_LOG_PREFIX,
    EVENTS_QOS, EVENTS_TOPIC, PROGRESS_TOPIC, published_counts, RECORDED_TOPICS, RUDDER_CMD_TOPIC,
    STATUS_SUBSCRIPTION_QOS, STATUS_TOPIC, StatusKey, THROTTLE_CMD_TOPIC)
from herald_sim.model.simulation import Command
from herald_sim.ros.messages import player_status_message, stamp_ns_of, status_name
from herald_sim.ros.messages import status_values
from herald_sim.ros.node_main import (
    BOOL, bound_teardown, declare_parameters, DOUBLE, NodeError, NodeHelp, parameter_error,
    read_once, run_node, StopRequest, STRING, STRINGS)
from herald_sim.ros.qos import rclpy_qos
from herald_sim.runtime.loop import CAPSIZED, ERROR, FINISHED
from herald_sim.runtime.timeline import (
    command_label, END_EVENT, error_event, NANOSECONDS, outcome_event, reached, start_event,
    Timeline)
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos_overriding_options import QoSOverridingOptions
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool

SPIN_S = 0.1
POLL_S = 0.05
DELIVERY_TIMEOUT_S = 5.0
"""How long to wait for the acknowledgement of a command or event."""
STOP_CALL_TIMEOUT_S = 1.0
"""On a stop signal: the longest wait for the simulator's pause, and for the delivery of
the 'aborted' event (launch escalates to SIGTERM after 5 s)."""
FOREIGN_RECORDER_GRACE_S = 10.0
"""How long after a node subscribed to every recorder topic the player waits for it to say
it is ready (a herald recorder does, on recorder/progress); a recorder of another kind
(``ros2 bag record``) never does, and is taken then."""
Status = Tuple[int, Dict[str, str]]
"""A status of the simulator: its header stamp (ns) and its values."""

PARAMETERS = {
    'scenario': ('run02', read_once(STRING, 'scenario name (run02) or file')),
    'overrides': ([], read_once(STRINGS, 'KEY=VALUE changes of the scenario')),
    'model_file': ('', read_once(
        STRING, "model file to check the scenario against; '' is the packaged one")),
    'sim_node': ('sim_node', read_once(STRING, "the simulator's node name")),
    'timeout_s': (30.0, read_once(
        DOUBLE, 'wall-clock limit of each wait (services, recorder, status); an integer '
                'is taken as the same double',
        floating_point_range=[FloatingPointRange(from_value=0.1, to_value=86400.0)])),
    'wait_for_recorder': (False, read_once(
        BOOL, 'start once another node subscribes to every recorder_topics and, if it is '
              'a herald recorder, says it is ready (fails after timeout_s without one)')),
    'recorder_topics': (RECORDED_TOPICS, read_once(STRINGS, 'topics the recorder must take')),
}


class Stopped(Exception):
    """A stop signal (SIGINT, SIGTERM) ended the player: it exits 0."""


def _same_scenario(a: str, b: str) -> bool:
    """Whether two scenario names or paths are the same file."""
    try:
        return scenario_path(a).resolve() == scenario_path(b).resolve()
    except (OSError, ValueError):  # not found, or not a usable path: not the same
        return False


class ScenarioPlayer(Node):
    """The scenario player node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('scenario_player',
                         parameter_overrides=[Parameter('use_sim_time', value=True)])
        self.params = declare_parameters(self, PARAMETERS)
        self.overrides = self.params['overrides']
        model_file = self.params['model_file']
        self.scenario = load_scenario(self.params['scenario'],
                                      Path(model_file) if model_file else None, self.overrides)
        self.scenario_file = scenario_path(self.params['scenario'])
        self.origin_ns = self.scenario.origin_ns
        self.timeout_s = self.params['timeout_s']
        sim = self.params['sim_node']
        overridable = QoSOverridingOptions.with_default_policies()
        self.events = self.create_publisher(String, EVENTS_TOPIC, rclpy_qos(EVENTS_QOS),
                                            qos_overriding_options=overridable)
        self.diagnostics = self.create_publisher(DiagnosticArray, STATUS_TOPIC,
                                                 rclpy_qos(DIAGNOSTICS_QOS),
                                                 qos_overriding_options=overridable)
        command_qos = rclpy_qos(COMMAND_QOS)
        self.rudder = self.create_publisher(Float64, RUDDER_CMD_TOPIC, command_qos,
                                            qos_overriding_options=overridable)
        self.throttle = self.create_publisher(Float64, THROTTLE_CMD_TOPIC, command_qos,
                                              qos_overriding_options=overridable)
        self.pause_client = self.create_client(SetBool, 'pause')
        self.parameters_client = self.create_client(SetParameters, f'{sim}/set_parameters')
        self.atomic_client = self.create_client(SetParametersAtomically,
                                                f'{sim}/set_parameters_atomically')
        self.get_client = self.create_client(GetParameters, f'{sim}/get_parameters')
        self.sim_name = self.resolve_service_name(sim)
        """The simulator's fully qualified name: the name of its status."""
        self.create_subscription(DiagnosticArray, STATUS_TOPIC, self._on_status,
                                 rclpy_qos(STATUS_SUBSCRIPTION_QOS))
        self._executor = EventsExecutor()
        self._executor.add_node(self)
        self.stop: Optional[StopRequest] = None
        """The process's stop request, once ``prepare`` has it."""
        self.statuses: Deque[Status] = deque()
        """The simulator's statuses not yet looked at, oldest first."""
        self.last_status: Optional[Status] = None
        self.run = 0
        """The simulator's run being played."""
        self.published = {self.events.topic_name: 0, self.diagnostics.topic_name: 0}
        """The player's messages of this run, as its status reports them."""
        self.compiling_at: Optional[float] = None
        """When the simulator last reported that it compiles the kernel (monotonic s)."""
        self.progress_topic = self.resolve_topic_name(PROGRESS_TOPIC)
        self.awaited_recorders = 0
        """Recorders the simulator's next resumption waits for (the ready ones seen)."""
        self._recorder_subscribed_at: Optional[float] = None
        """Since when (monotonic s) a recorder subscribes to every recorder topic."""

    # ---------------------------------------------------------------- helpers

    def _call(self, client, request, what: str):
        """Call a service of the simulator; give up after timeout_s or on a signal."""
        future = client.call_async(request)
        deadline = time.monotonic() + self.timeout_s
        while not future.done():
            if self.stop:
                raise Stopped(f'{self.stop.signal_name} while waiting for {what}')
            if time.monotonic() > deadline:
                raise NodeError(f'{what}: no answer from the simulator in {self.timeout_s:g} s')
            self._executor.spin_once(timeout_sec=POLL_S)
        return future.result()

    def _compiling(self) -> bool:
        """Whether the simulator reported within COMPILING_FRESH_S that it compiles."""
        return self.compiling_at is not None and \
            time.monotonic() - self.compiling_at < COMPILING_FRESH_S

    def _wait(self, ready, what: str, stop: StopRequest) -> None:
        """Wait for ``ready()``: at most timeout_s, or timeout_s after a compiling status."""
        deadline = time.monotonic() + self.timeout_s
        while not ready():
            if stop:
                raise Stopped(f'{stop.signal_name} while waiting for {what}')
            if self._compiling():
                deadline = max(deadline, self.compiling_at + self.timeout_s)
            if time.monotonic() > deadline:
                domain = os.environ.get('ROS_DOMAIN_ID', '0')
                raise NodeError(f'timed out after {self.timeout_s:g} s waiting for {what} '
                                f'(are the other nodes running, in ROS_DOMAIN_ID {domain}?)')
            self._executor.spin_once(timeout_sec=POLL_S)

    def announce(self, text: str, stamp_ns: int) -> None:
        """Publish an event on scenario/events and in the player's status; log it."""
        self.events.publish(String(data=text))
        self.published[self.events.topic_name] += 1
        self.published[self.diagnostics.topic_name] += 1
        self.diagnostics.publish(player_status_message(
            self.scenario.name, stamp_ns, text, run=self.run, counts=self.published,
            node_name=self.get_fully_qualified_name()))
        self.get_logger().info(EVENT_LOG_PREFIX + text)

    def _send(self, command: Command, stamp_ns: int) -> None:
        if command.rudder_rad is not None:
            self.rudder.publish(Float64(data=ros_rudder_from_model(command.rudder_rad)))
        if command.throttle is not None:
            self.throttle.publish(Float64(data=command.throttle))
        self.announce(command_label(command), stamp_ns)

    def _delivered(self, publisher, what: str) -> None:
        """Wait until every subscriber acknowledged what ``publisher`` sent."""
        if not publisher.wait_for_all_acked(Duration(seconds=DELIVERY_TIMEOUT_S)):
            raise NodeError(f'{what} not acknowledged by the simulator within '
                            f'{DELIVERY_TIMEOUT_S:g} s')

    def _pause(self, paused: bool) -> None:
        self._call(self.pause_client, SetBool.Request(data=paused),
                   'pause' if paused else 'unpause')

    def _on_status(self, msg: DiagnosticArray) -> None:
        if status_name(msg) != self.sim_name:  # the player's own, or another node's
            return
        status = (stamp_ns_of(msg.header.stamp), status_values(msg))
        if status[1].get(StatusKey.STATE) == COMPILING:  # alive, before its first run
            if self.compiling_at is None:
                self.get_logger().info('the simulator is compiling the model kernel: '
                                       'waiting for it')
            self.compiling_at = time.monotonic()
            return
        self.statuses.append(status)
        self.last_status = status

    def _has_foreign_subscriber(self, topic: str) -> bool:
        me = (self.get_name(), self.get_namespace())
        return any((info.node_name, info.node_namespace) != me
                   for info in self.get_subscriptions_info_by_topic(topic))

    def _recorder_ready(self, topics: List[str]) -> bool:
        """
        Whether a recorder subscribes to every one of ``topics`` and is ready.

        Ready: matched to the player's publishers, and, for a herald recorder, publishing
        recorder/progress; a node that subscribes but never says so (``ros2 bag record``)
        is taken ``FOREIGN_RECORDER_GRACE_S`` after it subscribed.
        """
        if not (all(self._has_foreign_subscriber(t) for t in topics)
                and self._own_publishers_matched()):
            self._recorder_subscribed_at = None
            return False
        if self._recorder_subscribed_at is None:
            self._recorder_subscribed_at = time.monotonic()
        return self._ready_recorders() > 0 or \
            time.monotonic() - self._recorder_subscribed_at > FOREIGN_RECORDER_GRACE_S

    def _ready_recorders(self) -> int:
        """Return how many recorders are ready: publishers of recorder/progress."""
        return self.count_publishers(self.progress_topic)

    def _own_publishers_matched(self) -> bool:
        """
        Whether every subscriber the graph shows on the player's topics is matched.

        The graph can name a recorder's subscription before DDS has matched it to the
        player's publisher; a status published in between would reach the recorder only
        as the latched last one (depth 1), so the player waits for the match too.
        """
        return all(publisher.get_subscription_count()
                   >= len(self.get_subscriptions_info_by_topic(publisher.topic_name))
                   for publisher in (self.events, self.diagnostics))

    def _latest(self, accept, what: str, stop: StopRequest) -> Status:
        """Wait for a simulator status that ``accept``s; return the latest one."""
        self._wait(lambda: self.last_status is not None and accept(self.last_status[1]),
                   what, stop)
        assert self.last_status is not None
        return self.last_status

    # ---------------------------------------------------------------- the run

    def prepare(self, stop: StopRequest) -> None:
        """Connect to the simulator, take its fresh run or start one, wait for the recorder."""
        self.stop = stop
        clients = (self.pause_client, self.parameters_client, self.atomic_client,
                   self.get_client)
        self._wait(lambda: all(c.service_is_ready() for c in clients),
                   'the services ' + ', '.join(c.srv_name for c in clients), stop)
        self._pause(True)
        _, status = self._latest(lambda values: values.get(StatusKey.PAUSED) == 'true',
                                 "the simulator's paused status", stop)
        if self._fresh(status):
            self.get_logger().info(f"playing the simulator's run {status[StatusKey.RUN]}, "
                                   'which has not started yet')
        else:
            previous = status[StatusKey.RUN]
            self._load()
            _, status = self._latest(lambda values: values.get(StatusKey.RUN) != previous,
                                     "the simulator's new run", stop)
        self.run = int(status[StatusKey.RUN])
        if self.params['wait_for_recorder']:
            topics = [self.resolve_topic_name(t) for t in self.params['recorder_topics']]
            self.get_logger().info('waiting for a recorder (at most '
                                   f'{self.timeout_s:g} s)')
            self._wait(lambda: self._recorder_ready(topics),
                       'a recorder subscribed to ' + ', '.join(topics), stop)
            self.awaited_recorders = self._ready_recorders()

    def _fresh(self, status: Dict[str, str]) -> bool:
        """Whether the simulator holds this scenario in a run with no tick yet."""
        if published_counts(status).get(CLOCK_TOPIC, 1) != 0:
            return False
        request = GetParameters.Request(names=['scenario', 'overrides'])
        scenario, overrides = (parameter_value_to_python(value) for value in self._call(
            self.get_client, request, 'get_parameters').values)
        return _same_scenario(scenario, str(self.scenario_file)) and \
            list(overrides or []) == list(self.overrides)

    def _load(self) -> None:
        """Set the simulator's scenario and overrides: a new run, paused at t = 0."""
        request = SetParametersAtomically.Request(parameters=[
            Parameter('scenario', value=str(self.scenario_file)).to_parameter_msg(),
            Parameter('overrides', Parameter.Type.STRING_ARRAY,
                      self.overrides).to_parameter_msg(),
            Parameter('pause_at_s', value=-1.0).to_parameter_msg()])
        result = self._call(self.atomic_client, request, 'set_parameters_atomically').result
        if not result.successful:
            raise parameter_error('scenario_player', 'scenario',
                                  f'the simulator rejected it: {result.reason}')

    def play(self, stop: StopRequest) -> int:
        """
        Run the scenario, sending each timeline entry at exactly its tick.

        The simulator is paused at t = 0; before each resumption its ``pause_at_s`` is
        set to the next entry's time, so it stops there again, after that tick's clock
        and before its state.  The entry's commands are sent (and their delivery
        acknowledged) while it is paused, so they act from exactly that tick, as in the
        offline runner.  Each event is stamped with the sim time of its tick.
        """
        timeline = Timeline(self.scenario.timeline)
        stamp_ns = self.origin_ns
        self.announce(start_event(self.scenario.name), stamp_ns)
        gate_ns = 0
        while True:
            for command in timeline.due(gate_ns):
                self._send(command, stamp_ns)
            for publisher, what in ((self.rudder, 'rudder_cmd'), (self.throttle, 'throttle_cmd')):
                self._delivered(publisher, what)
            stamp_ns, status = self._resume_until(timeline.next_ns(), stop)
            if status[StatusKey.STATE] in (CAPSIZED, FINISHED, ERROR):
                break
            gate_ns = stamp_ns - self.origin_ns
        if status[StatusKey.STATE] == ERROR:
            self._end(error_event(status[StatusKey.ERROR]), stamp_ns)
            return ExitCode.FAILURE
        capsized = status[StatusKey.STATE] == CAPSIZED
        time_s = float(status[StatusKey.CAPSIZE_TIME if capsized else StatusKey.MODEL_TIME])
        self.announce(outcome_event(capsized, time_s), stamp_ns)
        self._end(END_EVENT, stamp_ns)
        return ExitCode.OK

    def _resume_until(self, gate_ns: Optional[int], stop: StopRequest) -> Status:
        """Unpause the simulator until it pauses at ``gate_ns`` or the run is over."""
        gate_s = -1.0 if gate_ns is None else gate_ns / NANOSECONDS
        parameters = [Parameter('pause_at_s', value=gate_s)]
        if self.awaited_recorders:  # the first resumption: the recorders take its first tick
            parameters.append(Parameter('wait_for_recorders', value=self.awaited_recorders))
            self.awaited_recorders = 0
        request = SetParameters.Request(parameters=[p.to_parameter_msg() for p in parameters])
        results = self._call(self.parameters_client, request, 'set pause_at_s').results
        for parameter, result in zip(parameters, results):
            if not result.successful:
                raise NodeError(f'the simulator rejected {parameter.name}: {result.reason}')
        self.statuses.clear()
        self._pause(False)
        last_status = time.monotonic()
        while True:
            if stop:
                self._abort(stop)
            self._executor.spin_once(timeout_sec=SPIN_S)
            if not self.statuses:
                if time.monotonic() - last_status > self.timeout_s:
                    raise NodeError(f'no status from the simulator for {self.timeout_s:g} s')
                continue
            last_status = time.monotonic()
            while self.statuses:
                stamp_ns, values = status = self.statuses.popleft()
                if values.get(StatusKey.RUN) != str(self.run):
                    raise NodeError(f'the simulator started another run ({values.get("run")}) '
                                    f'while run {self.run} was being played')
                if values[StatusKey.STATE] in (CAPSIZED, FINISHED, ERROR):
                    return status
                at_gate = gate_ns is not None and reached(stamp_ns - self.origin_ns, gate_ns)
                if values[StatusKey.PAUSED] == 'true' and at_gate:
                    return status

    def _abort(self, stop: StopRequest) -> None:
        """
        Leave a run under way on a stop signal: raise ``Stopped``.

        The simulator is paused if it is still in the graph, so that the run does not go
        on without its commands, and 'aborted by SIGNAL' and 'end' are announced (a
        recorder then closes the bag); each step waits at
        most ``STOP_CALL_TIMEOUT_S`` (the whole launch may be stopping).
        """
        if self.pause_client.service_is_ready():
            future = self.pause_client.call_async(SetBool.Request(data=True))
            deadline = time.monotonic() + STOP_CALL_TIMEOUT_S
            while not future.done() and time.monotonic() < deadline and \
                    self.pause_client.service_is_ready():
                self._executor.spin_once(timeout_sec=POLL_S / 5)
        stamp_ns = self.last_status[0] if self.last_status else self.origin_ns
        text = f'aborted by {stop.signal_name}'
        self.announce(text, stamp_ns)
        self.announce(END_EVENT, stamp_ns)  # a recorder closes the bag, complete
        self.events.wait_for_all_acked(Duration(seconds=STOP_CALL_TIMEOUT_S))
        raise Stopped(text)

    def close(self) -> None:
        """Shut the executor down and destroy the node."""
        self._executor.shutdown()
        self.destroy_node()

    def _end(self, text: str, stamp_ns: int) -> None:
        """Announce ``text``; wait until it is delivered."""
        self.announce(text, stamp_ns)
        self._delivered(self.events, 'the events')


def _run(stop: StopRequest) -> int:
    player = ScenarioPlayer()
    try:
        player.prepare(stop)
        return player.play(stop)
    except Stopped as stopped:
        player.get_logger().info(f'{stopped}: stopped')
        return ExitCode.OK
    finally:
        bound_teardown()
        player.close()


HELP = NodeHelp(
    usage='scenario_player [--help] [--ros-args -p NAME:=VALUE ...]',
    summary='Play a scenario through sim_node on sim time; exit 0 when the run ended.',
    parameters=PARAMETERS,
    publishes=[(EVENTS_TOPIC, 'std_msgs/msg/String', 'reliable, transient local, depth 100'),
               (STATUS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray',
                'reliable, transient local, depth 1: at each event'),
               (RUDDER_CMD_TOPIC, 'std_msgs/msg/Float64', 'reliable, volatile'),
               (THROTTLE_CMD_TOPIC, 'std_msgs/msg/Float64', 'reliable, volatile'),
               ('/rosout', 'rcl_interfaces/msg/Log', "each event, as 'event: TEXT'")],
    subscribes=[(STATUS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray', "the simulator's"),
                (CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock', 'use_sim_time is true')],
    notes=["It calls the simulator's services pause, SIM/get_parameters, "
           'SIM/set_parameters and SIM/set_parameters_atomically (SIM: the sim_node '
           'parameter).',
           'A simulator that reports compiling the model kernel (a new install) is waited '
           'for as long as it does.',
           'Exit codes: 0 the run ended, or SIGINT / SIGTERM; 1 a failure (no simulator, no '
           'recorder in time, a simulator error), 2 a bad configuration.'])


def main(args: Optional[List[str]] = None) -> int:
    """Play the scenario; exit 0 when it ended normally."""
    return run_node('scenario_player', _run, args, HELP)


if __name__ == '__main__':
    raise SystemExit(main())
