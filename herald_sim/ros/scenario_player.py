"""
ROS 2 node ``scenario_player``: play a scenario through the simulator, on sim time.

    python -m herald_sim.ros.scenario_player --ros-args -p scenario:=run02

It waits for the simulator's services, pauses it, sets its ``scenario`` and
``overrides`` parameters, optionally waits until a recorder subscribes to
``recorder_topics``, resets it and plays the timeline: the simulator is resumed with
its ``pause_at_s`` set to the next entry's time, and the entry's rudder (converted to
the ROS sign, > 0 port helm) and throttle commands are sent while it waits there, so
they act from exactly their sim time, as in the offline runner.  Every step is
announced on scenario/events (reliable, transient local).  When the simulator
reports the run over (capsize or end time) it pauses it, announces 'end' and exits
0; any failure exits non-zero with a message.
"""

from collections import deque
import math
import os
from pathlib import Path
import time
from typing import List, Optional

from diagnostic_msgs.msg import DiagnosticArray
from herald_sim.config import load_scenario, scenario_path
from herald_sim.frames import ros_rudder_from_model
from herald_sim.model.simulation import Command
from herald_sim.ros.messages import status_values
from herald_sim.ros.names import (
    CAPSIZED, END_EVENT, ERROR, EVENTS_TOPIC, FINISHED, RECORDED_TOPICS, RUDDER_CMD_TOPIC,
    START_EVENT_PREFIX, STATUS_TOPIC, THROTTLE_CMD_TOPIC)
from herald_sim.ros.node_main import (
    BOOL, declare_parameters, DOUBLE, EXIT_FAILURE, EXIT_OK, NodeError, read_once, run_node,
    StopRequest, STRING, STRINGS)
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

EVENTS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
SPIN_S = 0.1
POLL_S = 0.05
TIME_TOLERANCE_S = 1e-9
DELIVERY_TIMEOUT_S = 5.0
"""How long to wait for the acknowledgement of a command or event."""


PARAMETERS = {
    'scenario': ('run02', read_once(STRING, 'scenario name (run02) or file')),
    'overrides': ([], read_once(STRINGS, 'KEY=VALUE changes of the scenario')),
    'model_file': ('', read_once(
        STRING, "model file to check the scenario against; '' is the packaged one")),
    'sim_node': ('sim_node', read_once(STRING, "the simulator's node name")),
    'timeout_s': (30.0, read_once(
        DOUBLE, 'wall-clock limit of each wait (services, recorder, status)')),
    'wait_for_recorder': (False, read_once(
        BOOL, 'start once another node subscribes to every recorder_topics')),
    'recorder_topics': (RECORDED_TOPICS, read_once(STRINGS, 'topics the recorder must take')),
}


def command_label(command: Command) -> str:
    """Return a timeline entry's label, or a description of its commands."""
    if command.label:
        return command.label
    parts = []
    if command.rudder_rad is not None:
        side = 'starboard' if command.rudder_rad > 0 else 'port'
        parts.append(f'rudder {abs(math.degrees(command.rudder_rad)):.1f} deg {side}')
    if command.throttle is not None:
        parts.append(f'throttle {command.throttle:g}')
    return ', '.join(parts) or f'event at {command.time_s:g} s'


class ScenarioPlayer(Node):
    """The scenario player node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('scenario_player',
                         parameter_overrides=[Parameter('use_sim_time', value=True)])
        self.params = declare_parameters(self, PARAMETERS)
        self.scenario_file = scenario_path(self.params['scenario'])
        self.overrides = self.params['overrides']
        model_file = self.params['model_file']
        self.scenario = load_scenario(str(self.scenario_file),
                                      Path(model_file) if model_file else None, self.overrides)
        self.timeout_s = self.params['timeout_s']
        sim = self.params['sim_node']
        self.events = self.create_publisher(String, EVENTS_TOPIC, EVENTS_QOS)
        self.rudder = self.create_publisher(Float64, RUDDER_CMD_TOPIC, COMMAND_QOS)
        self.throttle = self.create_publisher(Float64, THROTTLE_CMD_TOPIC, COMMAND_QOS)
        self.reset_client = self.create_client(Trigger, 'reset')
        self.pause_client = self.create_client(SetBool, 'pause')
        self.parameters_client = self.create_client(SetParameters, f'{sim}/set_parameters')
        self.create_subscription(DiagnosticArray, STATUS_TOPIC, self._on_status, STATUS_QOS)
        self._executor = EventsExecutor()
        self._executor.add_node(self)
        self.statuses: deque = deque()
        """The simulator's statuses not yet looked at, oldest first."""

    # ---------------------------------------------------------------- helpers

    def _call(self, client, request, what: str):
        future = client.call_async(request)
        self._executor.spin_until_future_complete(future, timeout_sec=self.timeout_s)
        if not future.done():
            raise NodeError(f'{what}: no answer from the simulator in {self.timeout_s:g} s')
        return future.result()

    def _wait(self, ready, what: str, stop: StopRequest) -> None:
        deadline = time.monotonic() + self.timeout_s
        while not ready():
            if stop:
                raise NodeError(f'{stop.signal_name} while waiting for {what}')
            if time.monotonic() > deadline:
                domain = os.environ.get('ROS_DOMAIN_ID', '0')
                raise NodeError(f'timed out after {self.timeout_s:g} s waiting for {what} '
                                f'(are the other nodes running, in ROS_DOMAIN_ID {domain}?)')
            self._executor.spin_once(timeout_sec=POLL_S)

    def announce(self, text: str) -> None:
        """Publish an event on scenario/events and log it."""
        self.events.publish(String(data=text))
        self.get_logger().info(f'event: {text}')

    def _send(self, command: Command) -> None:
        if command.rudder_rad is not None:
            self.rudder.publish(Float64(data=ros_rudder_from_model(command.rudder_rad)))
        if command.throttle is not None:
            self.throttle.publish(Float64(data=command.throttle))
        self.announce(command_label(command))

    def _pause(self, paused: bool) -> None:
        self._call(self.pause_client, SetBool.Request(data=paused),
                   'pause' if paused else 'unpause')

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.statuses.append(status_values(msg))

    def _has_foreign_subscriber(self, topic: str) -> bool:
        me = (self.get_name(), self.get_namespace())
        return any((info.node_name, info.node_namespace) != me
                   for info in self.get_subscriptions_info_by_topic(topic))

    # ---------------------------------------------------------------- the run

    def prepare(self, stop: StopRequest) -> None:
        """Connect to the simulator, configure and reset it, wait for the recorder."""
        clients = (self.reset_client, self.pause_client, self.parameters_client)
        self._wait(lambda: all(c.service_is_ready() for c in clients),
                   'the services ' + ', '.join(c.srv_name for c in clients), stop)
        self._pause(True)
        request = SetParameters.Request(parameters=[
            Parameter('scenario', value=str(self.scenario_file)).to_parameter_msg(),
            Parameter('overrides', Parameter.Type.STRING_ARRAY,
                      self.overrides).to_parameter_msg(),
            Parameter('pause_at_end', value=True).to_parameter_msg()])
        results = self._call(self.parameters_client, request, 'set_parameters').results
        for parameter, result in zip(request.parameters, results):
            if not result.successful:
                raise ValueError(f'the simulator rejected {parameter.name}: {result.reason}')
        if self.params['wait_for_recorder']:
            topics = [self.resolve_topic_name(t) for t in self.params['recorder_topics']]
            self._wait(lambda: all(self._has_foreign_subscriber(t) for t in topics),
                       'a recorder subscribed to ' + ', '.join(topics), stop)
        response = self._call(self.reset_client, Trigger.Request(), 'reset')
        if not response.success:
            raise NodeError(f'reset failed: {response.message}')

    def play(self, stop: StopRequest) -> int:
        """
        Run the scenario, sending each timeline entry at exactly its sim time.

        The simulator is paused at t = 0; before each resumption its ``pause_at_s`` is
        set to the next entry's time, so it stops there again, after publishing that
        tick and before integrating on.  The entry's commands are sent (and their
        delivery acknowledged) while it is paused, so they act from exactly that time,
        as in the offline runner.
        """
        pending = list(self.scenario.timeline)
        self.announce(START_EVENT_PREFIX + self.scenario.name)
        gate_s = 0.0
        while True:
            while pending and pending[0].time_s <= gate_s + TIME_TOLERANCE_S:
                self._send(pending.pop(0))
            for publisher in (self.rudder, self.throttle):
                publisher.wait_for_all_acked(Duration(seconds=DELIVERY_TIMEOUT_S))
            gate_s = pending[0].time_s if pending else None
            status = self._resume_until(gate_s, stop)
            if status['state'] in (CAPSIZED, FINISHED, ERROR):
                break
        if status['state'] == ERROR:
            self._end(f'simulator error: {status["error"]}')
            return EXIT_FAILURE
        if status['state'] == CAPSIZED:
            self.announce(f'capsized at {float(status["capsize time s"]):.1f} s')
        else:
            self.announce(f'end of the scenario at {float(status["model time s"]):.1f} s')
        self._end(END_EVENT)
        return EXIT_OK

    def _resume_until(self, gate_s: Optional[float], stop: StopRequest) -> dict:
        """Unpause the simulator until it pauses at ``gate_s`` or the run is over."""
        request = SetParameters.Request(parameters=[
            Parameter('pause_at_s', value=-1.0 if gate_s is None else gate_s).to_parameter_msg()])
        result = self._call(self.parameters_client, request, 'set pause_at_s').results[0]
        if not result.successful:
            raise NodeError(f'the simulator rejected pause_at_s: {result.reason}')
        self.statuses.clear()
        self._pause(False)
        resumed = False
        last_status = time.monotonic()
        while True:
            if stop:
                self._end(f'aborted by {stop.signal_name}')
                raise NodeError(f'aborted by {stop.signal_name}')
            self._executor.spin_once(timeout_sec=SPIN_S)
            if not self.statuses:
                if time.monotonic() - last_status > self.timeout_s:
                    raise NodeError(f'no status from the simulator for {self.timeout_s:g} s')
                continue
            last_status = time.monotonic()
            while self.statuses:
                status = self.statuses.popleft()
                paused = status['paused'] == 'true'
                resumed = resumed or not paused
                if not resumed:
                    continue  # from before this resumption
                if status['state'] in (CAPSIZED, FINISHED, ERROR):
                    return status
                if paused and gate_s is not None and \
                        float(status['sim time s']) >= gate_s - TIME_TOLERANCE_S:
                    return status

    def close(self) -> None:
        """Shut the executor down and destroy the node."""
        self._executor.shutdown()
        self.destroy_node()

    def _end(self, text: str) -> None:
        """Pause the simulator and announce ``text``; wait until it is delivered."""
        self._pause(True)
        self.announce(text)
        self.events.wait_for_all_acked(Duration(seconds=DELIVERY_TIMEOUT_S))


def _run(stop: StopRequest) -> int:
    player = ScenarioPlayer()
    try:
        player.prepare(stop)
        return player.play(stop)
    finally:
        player.close()


def main(args: Optional[List[str]] = None) -> int:
    """Play the scenario; exit 0 when it ended normally."""
    return run_node('scenario_player', _run, args)


if __name__ == '__main__':
    raise SystemExit(main())
