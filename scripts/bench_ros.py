#!/usr/bin/env python3
"""
Benchmark the ROS nodes; print one JSON object.

    .venv/bin/python scripts/bench_ros.py [--seconds 20]

wall_clock: sim_node at rate_hz 100, real_time_factor 1, with the recorder attached,
    on run04 (no capsize).  Tick jitter is the lateness of each tick against its wall
    time on sim_node's schedule, measured inside sim_node (written to its stats_file);
    CPU is the sim_node process's user + system time from /proc/<pid>/stat over the
    measuring window, as a share of one core.
free_running: replay-style run of run04 through sim_node (real_time_factor 0),
    recorder and scenario_player.  real_time_factor is sim time over the wall time the
    simulator ran (from its stats_file); end_to_end_real_time_factor is sim time over
    the wall time from the player's 'start' event to the recorder's closed bag
    (both from their log stamps); drops are the messages published (the simulator's
    counts) minus those in the bag; cpu_s is each process's CPU time (start-up included).
free_running_without_recorder: the simulator alone with the player, unpaced.
idle_after_end: sim_node at real_time_factor 0 on run02 (capsizes within about a
    second of wall time), then its CPU share over --seconds once the run is over (sim
    time stopped, diagnostics repeated), from /proc/<pid>/stat.
Targets: p99 jitter < 2 ms, CPU < 20 % of a core, free-running >= 50x, 0 drops,
idle after the end < 5 % of a core.
"""

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

from herald_sim.bags.replay import NodeProcesses, ros_environment
from herald_sim.ros.interface import SIM_TOPICS
from rosbags.rosbag2 import Reader

TARGETS = {'jitter_p99_ms': 2.0, 'cpu_share': 0.20, 'free_running_real_time_factor': 50.0,
           'drops': 0, 'idle_cpu_share': 0.05}
SCENARIO = 'run04'
START_TIMEOUT_S = 60.0


def cpu_seconds(pid: int) -> float:
    """Return a process's user + system CPU time from /proc/<pid>/stat."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait_for_text(path: Path, text: str, process) -> None:
    """Wait until a node's log contains ``text``; fail if it exits first."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while not (path.exists() and text in path.read_text()):
        if process.poll() is not None or time.monotonic() > deadline:
            sys.exit(f'bench_ros: {path.name} never logged {text!r}:\n'
                     f'{path.read_text() if path.exists() else ""}')
        time.sleep(0.05)


def watch_cpu(nodes: NodeProcesses, last: str) -> dict:
    """Sample each node's CPU time until ``last`` exits; return the last samples (s)."""
    cpu = {}
    while nodes.processes[last].poll() is None:
        for node, process in nodes.processes.items():
            try:
                cpu[node] = round(cpu_seconds(process.pid), 2)
            except (FileNotFoundError, ProcessLookupError, IndexError):
                pass  # exited between the poll and the read
        time.sleep(0.05)
    return cpu


def log_time(log: Path, text: str) -> float:
    """Return the wall time (s since the epoch) of the first rclpy log line with ``text``."""
    for line in log.read_text().splitlines():
        if text in line:
            return float(line.split('[')[2].split(']')[0])
    sys.exit(f'bench_ros: {log.name} has no line with {text!r}')


def bag_counts(bag: Path) -> dict:
    """Return the number of messages per topic in a bag."""
    with Reader(bag) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def wall_clock(work: Path, seconds: float) -> dict:
    """Measure jitter and CPU share at 100 Hz in wall-clock mode, recorder attached."""
    stats = work / 'wall_stats.json'
    with NodeProcesses(ros_environment()) as nodes:
        sim = nodes.start('sim_node', {'scenario': SCENARIO, 'rate_hz': 100.0,
                                       'real_time_factor': 1.0, 'stats_file': str(stats)},
                          work / 'wall_sim.log')
        recorder = nodes.start('recorder', {'output': str(work / 'wall_bag'),
                                            'topics': list(SIM_TOPICS)}, work / 'wall_rec.log')
        wait_for_text(work / 'wall_rec.log', 'recording', recorder)
        cpu_start, wall_start = cpu_seconds(sim.pid), time.monotonic()
        time.sleep(seconds)
        cpu = cpu_seconds(sim.pid) - cpu_start
        wall = time.monotonic() - wall_start
        nodes.stop('sim_node')
    lateness = json.loads(stats.read_text())['tick_lateness_ms']
    return {'rate_hz': 100.0, 'window_s': round(wall, 2),
            'jitter_p50_ms': round(lateness['p50'], 3),
            'jitter_p99_ms': round(lateness['p99'], 3), 'jitter_max_ms': round(lateness['max'], 3),
            'jitter_samples': lateness['samples'],
            'jitter_source': 'tick lateness against its wall time, inside sim_node (stats_file)',
            'cpu_share': round(cpu / wall, 4)}


def free_running(work: Path, with_recorder: bool) -> dict:
    """Measure the free-running real-time factor and the drops, recorder attached or not."""
    name = 'free' if with_recorder else 'alone'
    stats, bag = work / f'{name}_stats.json', work / f'{name}_bag'
    common = {'scenario': SCENARIO}
    with NodeProcesses(ros_environment()) as nodes:
        nodes.start('sim_node', {**common, 'real_time_factor': 0.0, 'start_paused': True,
                                 'stats_file': str(stats)}, work / f'{name}_sim_node.log')
        if with_recorder:
            nodes.start('recorder', {**common, 'output': str(bag)},
                        work / f'{name}_recorder.log')
        nodes.start('scenario_player', {**common, 'wait_for_recorder': with_recorder},
                    work / f'{name}_scenario_player.log')
        cpu = watch_cpu(nodes, 'recorder' if with_recorder else 'scenario_player')
        for node in ('scenario_player', 'recorder') if with_recorder else ('scenario_player',):
            if nodes.wait(node, 60.0) != 0:
                sys.exit(f'bench_ros: {node} failed:\n{(work / f"{name}_{node}.log").read_text()}')
        nodes.stop('sim_node')
    start_s = log_time(work / f'{name}_scenario_player.log', 'event: start')
    sim = json.loads(stats.read_text())
    result = {'scenario': SCENARIO, 'sim_time_s': sim['sim_time_s'],
              'real_time_factor': round(sim['real_time_factor'], 1),
              'ticks_per_s': round(sim['ticks'] / sim['running_wall_s'])}
    result['cpu_s'] = cpu
    if with_recorder:
        written = bag_counts(bag)
        written['/diagnostics'] -= written['/scenario/events']  # the player's, one per event
        published = sim['published']
        end_to_end_s = log_time(work / f'{name}_recorder.log', 'wrote') - start_s
        result.update({
            'end_to_end_real_time_factor': round(sim['sim_time_s'] / end_to_end_s, 1),
            'end_to_end_wall_s': round(end_to_end_s, 2),
            'published': sum(published.values()),
            'written': sum(written[topic] for topic in published),
            'drops': sum(published[topic] - written[topic] for topic in published),
            'messages_per_s': round(sum(published.values()) / sim['running_wall_s'])})
    return result


def idle_after_end(work: Path, seconds: float) -> dict:
    """Measure sim_node's CPU share once its free-running run is over (capsized)."""
    log = work / 'idle_sim.log'
    with NodeProcesses(ros_environment()) as nodes:
        sim = nodes.start('sim_node', {'scenario': 'run02', 'real_time_factor': 0.0}, log)
        wait_for_text(log, 'run over', sim)
        time.sleep(1.0)  # the end logged: let the last messages go
        cpu_start, wall_start = cpu_seconds(sim.pid), time.monotonic()
        time.sleep(seconds)
        cpu = cpu_seconds(sim.pid) - cpu_start
        wall = time.monotonic() - wall_start
    return {'scenario': 'run02', 'window_s': round(wall, 2),
            'idle_cpu_share': round(cpu / wall, 4)}


def main() -> int:
    """Run the benchmarks and print their JSON."""
    parser = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0,
                        help='wall-clock measuring window (default 20)')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix='bench_ros_') as work:
        work = Path(work)
        report = {'wall_clock': wall_clock(work, args.seconds),
                  'free_running': free_running(work, with_recorder=True),
                  'free_running_without_recorder': free_running(work, with_recorder=False),
                  'idle_after_end': idle_after_end(work, args.seconds)}
    report['targets'] = TARGETS
    report['met'] = {
        'jitter_p99_ms': report['wall_clock']['jitter_p99_ms'] < TARGETS['jitter_p99_ms'],
        'cpu_share': report['wall_clock']['cpu_share'] < TARGETS['cpu_share'],
        'free_running_real_time_factor': report['free_running']['real_time_factor']
        >= TARGETS['free_running_real_time_factor'],
        'drops': report['free_running']['drops'] == TARGETS['drops'],
        'idle_cpu_share': report['idle_after_end']['idle_cpu_share']
        < TARGETS['idle_cpu_share']}
    print(json.dumps(report, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
