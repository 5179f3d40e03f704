"""
``herald-sim live SCENARIO [--foxglove [--port 8765] [--host 127.0.0.1]]``: a live run.

It starts ``sim_node`` (paused) and ``scenario_player`` as child processes in the user's
ROS domain (``ROS_DOMAIN_ID``, this host only), at the real-time factor asked for, and
keeps the simulator up after the run has ended (it then repeats its last diagnostics)
until Ctrl-C.  With ``--foxglove`` it also runs the Foxglove bridge
(``herald_sim.ros.foxglove_bridge``) in this process, and starts the player, and so the
run, only once a Foxglove client has subscribed: the whole run is seen.  Every child
is stopped (SIGINT, then SIGKILL) and reaped, also on errors.
"""

import os
from pathlib import Path
import sys
import time
from typing import List, Optional, Sequence

from herald_sim.bags.replay import NodeProcesses, ros_environment
from herald_sim.config import ConfigError, load_scenario, scenario_path
from herald_sim.config.errors import clip
from herald_sim.ros.node_main import (
    EXIT_BAD_CONFIGURATION, EXIT_OK, NodeError, run_node, StopRequest)
from rclpy.parameter import Parameter

POLL_S = 0.1


def live(scenario: str, foxglove: bool = False, host: str = '127.0.0.1', port: int = 8765,
         real_time_factor: float = 1.0, overrides: Sequence[str] = (),
         model_file: Optional[Path] = None) -> int:
    """Run a scenario through the nodes (see the module docstring) until Ctrl-C; exit code."""
    try:
        load_scenario(scenario, model_file, overrides)
        scenario_file = str(scenario_path(scenario))
    except (ConfigError, FileNotFoundError) as error:
        print(f'herald-sim live: error: {error}', file=sys.stderr)
        return EXIT_BAD_CONFIGURATION
    common = {'scenario': scenario_file, 'overrides': list(overrides),
              'model_file': str(model_file) if model_file else ''}
    domain = os.environ.get('ROS_DOMAIN_ID', '').strip() or '0'
    if not (domain.isdigit() and domain.isascii()):
        print(f'herald-sim live: error: ROS_DOMAIN_ID: expected a whole number, got '
              f"'{clip(domain)}'", file=sys.stderr)
        return EXIT_BAD_CONFIGURATION
    env = ros_environment(int(domain))
    os.environ.update(env)  # the bridge, in this process, joins the children's domain

    def body(stop: StopRequest) -> int:
        with NodeProcesses(env) as nodes:
            nodes.start('sim_node', {**common, 'real_time_factor': float(real_time_factor),
                                     'start_paused': True})
            if foxglove:
                _with_bridge(nodes, common, stop, host, port, Path(scenario_file).stem)
            else:
                nodes.start('scenario_player', common)
                _watch(nodes, stop)
        return EXIT_OK

    return run_node('herald-sim live', body)


def _with_bridge(nodes: NodeProcesses, common: dict, stop: StopRequest, host: str,
                 port: int, name: str) -> None:
    """Run the bridge here; start the player once a Foxglove client subscribes."""
    from herald_sim.ros.foxglove_bridge import FoxgloveBridge, spin
    viewers: List[bool] = []
    bridge = FoxgloveBridge(on_subscribed=lambda: viewers.append(True), parameter_overrides=[
        Parameter('host', value=host), Parameter('port', value=port)])
    try:
        print(f'herald-sim live: {name} starts when a Foxglove client connects to '
              f'ws://{host}:{bridge.port} (Foxglove: Open connection, Foxglove WebSocket); '
              'Ctrl-C ends', flush=True)

        def running() -> bool:
            if viewers and 'scenario_player' not in nodes.processes:
                nodes.start('scenario_player', common)
            return not _failure(nodes)

        spin(bridge, stop, running)
        _watch(nodes, stop)
    finally:
        bridge.close()
        bridge.destroy_node()


def _failure(nodes: NodeProcesses) -> str:
    """Return what went wrong with the children ('' while all is well)."""
    for node, process in nodes.processes.items():
        code = process.poll()
        if code is None or (node == 'scenario_player' and code == EXIT_OK):
            continue
        return f'{node} exited with {code} (its error is above)'
    return ''


def _watch(nodes: NodeProcesses, stop: StopRequest) -> None:
    """Wait for Ctrl-C while the children run; a child's failure raises NodeError."""
    while not stop:
        failure = _failure(nodes)
        if failure:
            raise NodeError(failure)
        time.sleep(POLL_S)
