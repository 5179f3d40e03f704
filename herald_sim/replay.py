"""
``herald-sim replay SCENARIO --bag DIR [--realtime]``: a scenario through the ROS 2 nodes.

It starts ``sim_node`` (paused), ``recorder`` and ``scenario_player`` as child
processes (``python -m herald_sim.ros.<node>``) in a private ROS domain on this host,
free-running unless ``--realtime``.  The player waits for the recorder, plays the
scenario and ends it; the recorder then closes the bag; the simulator is stopped last.
Every child is stopped (SIGINT, then SIGKILL after a timeout) and reaped, also on
errors and Ctrl-C.  The bag is then read back (``herald_sim.bag_series``) and its
figure drawn as ``DIR/figure.png``.
"""

import argparse
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional, Sequence

from herald_sim.bag_series import series_from_bag
from herald_sim.config import ConfigError, load_scenario, scenario_path
from herald_sim.figures import draw_run_figure
from herald_sim.ros.names import COMPRESSIONS
import yaml

REPLAY_DOMAIN_IDS = range(100, 200)
"""Private ROS_DOMAIN_IDs of replays (the tests use 40-99)."""
STOP_TIMEOUT_S = 10.0
RECORDER_TIMEOUT_S = 30.0
"""How long the recorder may take to close the bag after the player has ended."""
POLL_S = 0.1
PLAYER_MARGIN_S = 120.0
"""Start-up and shutdown allowance on top of the scenario's duration."""
STOP_HEEL_TOLERANCE_RAD = 1e-9
"""The capsize state is interpolated to the stop angle: equal to it up to rounding."""
EXIT_OK, EXIT_FAILURE, EXIT_BAD_CONFIGURATION = 0, 1, 2


def ros_environment(domain_id: Optional[int] = None) -> Dict[str, str]:
    """
    Return this process's environment for the nodes, in a private domain on this host.

    The rest is passed through unchanged: the ROS wheels' start-up guard needs the
    LD_LIBRARY_PATH it comes with.
    """
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(random.choice(REPLAY_DOMAIN_IDS) if domain_id is None
                               else domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    return env


class NodeProcesses:
    """Node child processes; leaving the ``with`` block stops and reaps every one."""

    def __init__(self, env: Dict[str, str]) -> None:
        self.env = env
        self.processes: Dict[str, subprocess.Popen] = {}
        self._parameter_dir = tempfile.TemporaryDirectory(prefix='herald_sim_params_')

    def start(self, node: str, parameters: dict, log: Optional[Path] = None) -> subprocess.Popen:
        """
        Start ``python -m herald_sim.ros.<node>`` with ``parameters`` (a params file).

        Its output goes to ``log`` if given, else to this process's stdout and stderr.
        """
        path = Path(self._parameter_dir.name) / f'{node}.yaml'
        # rcl cannot type an empty list: those parameters keep their (empty) defaults.
        values = {key: value for key, value in parameters.items() if value != []}
        path.write_text(yaml.safe_dump({node: {'ros__parameters': values}}))
        output = None if log is None else open(log, 'w')
        try:
            process = subprocess.Popen(
                [sys.executable, '-m', f'herald_sim.ros.{node}', '--ros-args',
                 '--params-file', str(path)],
                env=self.env, stdout=output, stderr=subprocess.STDOUT if output else None)
        finally:
            if output is not None:
                output.close()
        self.processes[node] = process
        return process

    def wait(self, node: str, timeout_s: float) -> Optional[int]:
        """Return the node's exit code, or None if it is still running after ``timeout_s``."""
        try:
            return self.processes[node].wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, node: str) -> int:
        """Stop a node: SIGINT, then SIGKILL after STOP_TIMEOUT_S; return its exit code."""
        process = self.processes[node]
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                print(f'herald-sim replay: {node} did not stop on SIGINT; killing it',
                      file=sys.stderr)
                process.kill()
        return process.wait()

    def __enter__(self) -> 'NodeProcesses':
        return self

    def __exit__(self, *_exc) -> None:
        try:
            for node in reversed(list(self.processes)):
                self.stop(node)
        finally:
            self._parameter_dir.cleanup()


def _fail(message: str, code: int = EXIT_FAILURE) -> int:
    print(f'herald-sim replay: error: {message}', file=sys.stderr)
    return code


def _wait_for_player(nodes: NodeProcesses, timeout_s: float) -> str:
    """Wait until the player exits; return what went wrong ('' if nothing did)."""
    deadline = time.monotonic() + timeout_s
    while True:
        for node, process in nodes.processes.items():
            code = process.poll()
            if node == 'scenario_player' and code is not None:
                return '' if code == EXIT_OK else f'scenario_player exited with {code}'
            if code not in (None, EXIT_OK):
                return f'{node} exited with {code} (its error is above)'
        if time.monotonic() > deadline:
            return f'the scenario did not end within {timeout_s:g} s'
        time.sleep(POLL_S)


def replay(scenario: str, bag: Path, realtime: bool = False, overrides: Sequence[str] = (),
           rate_hz: float = 50.0, substeps: int = 1, model_file: Optional[Path] = None,
           compression: str = 'none', domain_id: Optional[int] = None,
           timeout_s: Optional[float] = None) -> int:
    """Replay ``scenario`` through the nodes into ``bag`` and draw its figure; exit code."""
    bag = Path(bag)
    if bag.exists():
        return _fail(f'{bag} exists already; choose a new --bag directory',
                     EXIT_BAD_CONFIGURATION)
    try:
        loaded = load_scenario(scenario, model_file, overrides)
        scenario_file = str(scenario_path(scenario))
    except (ConfigError, FileNotFoundError) as error:
        return _fail(str(error), EXIT_BAD_CONFIGURATION)
    common = {'scenario': scenario_file, 'overrides': list(overrides),
              'model_file': str(model_file) if model_file else ''}
    player_timeout_s = timeout_s or loaded.t_end_s + PLAYER_MARGIN_S
    bag.parent.mkdir(parents=True, exist_ok=True)
    with NodeProcesses(ros_environment(domain_id)) as nodes:
        nodes.start('sim_node', {**common, 'rate_hz': float(rate_hz), 'substeps': int(substeps),
                                 'real_time_factor': 1.0 if realtime else 0.0,
                                 'start_paused': True})
        nodes.start('recorder', {**common, 'output': str(bag), 'compression': compression})
        nodes.start('scenario_player', {**common, 'wait_for_recorder': True})
        failure = _wait_for_player(nodes, player_timeout_s)
        if failure:
            return _fail(failure)
        recorder = nodes.wait('recorder', RECORDER_TIMEOUT_S)
        if recorder != EXIT_OK:
            return _fail('the recorder did not close the bag in time' if recorder is None
                         else f'recorder exited with {recorder}')
    series = series_from_bag(bag)
    figures = draw_run_figure(series, bag / 'figure')
    capsized = abs(series.heel_rad[-1]) >= loaded.stop_heel_rad - STOP_HEEL_TOLERANCE_RAD
    ending = 'capsized' if capsized else 'ended'
    print(f'herald-sim replay: {loaded.name} {ending} at {series.time_s[-1]:.2f} s; '
          f'bag {bag}; figure {", ".join(str(f) for f in figures)}')
    return EXIT_OK


def add_replay_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``herald-sim replay`` to ``parser``."""
    parser.add_argument('scenario', help='scenario name (run02, accident1987) or YAML file')
    parser.add_argument('--bag', type=Path, required=True,
                        help='bag directory to create (must not exist)')
    parser.add_argument('--realtime', action='store_true',
                        help='run at wall-clock pace (default: free-running, paced by '
                             'the recorder)')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='override a scenario or model key, e.g. options.water_formula=box')
    parser.add_argument('--model-file', type=Path, default=None,
                        help='model file (default: the packaged config/herald.yaml)')
    parser.add_argument('--rate-hz', type=float, default=50.0,
                        help='simulator ticks per sim second (default 50)')
    parser.add_argument('--substeps', type=int, default=1,
                        help='integration steps per tick (default 1)')
    parser.add_argument('--compression', choices=COMPRESSIONS, default='none',
                        help='MCAP chunk compression (default none)')
    parser.add_argument('--timeout', type=float, default=None,
                        help='wall-clock limit of the run in s (default: scenario end + 120)')


def replay_from_args(args: argparse.Namespace) -> int:
    """Run ``replay`` with parsed ``herald-sim replay`` arguments; return the exit code."""
    return replay(args.scenario, args.bag, args.realtime, args.set, args.rate_hz,
                  args.substeps, args.model_file, args.compression, timeout_s=args.timeout)


def main(argv: Optional[List[str]] = None) -> int:
    """Run ``herald-sim replay`` on its own (``python -m herald_sim.replay``)."""
    parser = argparse.ArgumentParser(prog='herald-sim replay', description=__doc__)
    add_replay_arguments(parser)
    return replay_from_args(parser.parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
