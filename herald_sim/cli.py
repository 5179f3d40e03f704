"""
The command line ``herald-sim`` (also ``python -m herald_sim``).

Building the parser imports nothing heavy: each command imports what it needs when it
runs (matplotlib for figures, rosbags for bags, rclpy for the ROS nodes), and a missing
one is reported in one line naming it.
"""

import argparse
import importlib
import json
import math
import os
from pathlib import Path
import signal
import sys
import time
from typing import Any, Dict, List, Optional

from herald_sim import __version__
from herald_sim.config import (
    ConfigError, describe, format_keys, load_scenario, sweep_names)
from herald_sim.interface.exit_codes import ExitCode, stopped_by
from herald_sim.interface.topics import COMPRESSIONS
from herald_sim.model.integrators import (
    DEFAULT_INTEGRATOR, DEFAULT_STEP_S, INTEGRATORS, integrators_text, MAX_STEP_S, MIN_STEP_S)
from herald_sim.sweep.files import RESULTS_NAME

PAPER_RUNS = tuple(f'run{i:02d}' for i in range(1, 13))
DESCRIPTION = """\
Simulate the capsize of the ro-ro ferry Herald of Free Enterprise (Zeebrugge, 1987):
Hua's (1996) 4-DOF model with the heel-turning coupling of Hirano & Takashina (1980).
'run', 'runs' and 'report' work offline; 'replay' runs the ROS 2 nodes."""
SCENARIO_HELP = 'scenario name (run02, accident1987) or path to a scenario YAML file'


class MissingDependency(Exception):
    """A command needs a Python package that is not installed."""


def _module(name: str, what: str) -> Any:
    """Import a module a command needs; a missing package raises MissingDependency."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as error:
        package = (error.name or name).split('.')[0]
        raise MissingDependency(f'{what} needs the Python package {package!r}, which is not '
                                'installed (bash scripts/setup.sh installs it)') from None


def progress(text: str) -> None:
    """Print a progress line to stderr, only on a terminal."""
    stream = sys.stderr
    if stream is not None and stream.isatty():
        print(text, file=stream, flush=True)


def time_step_s(text: str) -> float:
    """Parse --dt: a finite step in [MIN_STEP_S, MAX_STEP_S] s."""
    try:
        value = float(text[:40])
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text[:40]!r} is not a number') from None
    if not (math.isfinite(value) and MIN_STEP_S <= value <= MAX_STEP_S):
        raise argparse.ArgumentTypeError(
            f'{text[:40]!r}: expected a step in [{MIN_STEP_S:g}, {MAX_STEP_S:g}] s')
    return value


def new_output(path: Path, force: bool, what: str = '--out') -> Path:
    """
    Check that a run may be written to ``path``; return it.

    A directory that holds a run (summary.json) is refused unless ``force``; a path that
    is not a directory is refused always.
    """
    if path.exists() and not path.is_dir():
        raise ConfigError(str(path), what, 'exists and is not a directory')
    if (path / 'summary.json').exists() and not force:
        raise ConfigError(str(path), what, 'holds a run already; choose another directory '
                                           'or pass --force to replace it')
    return path


def _add_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--dt', type=time_step_s, default=DEFAULT_STEP_S,
                        help=f'integration time step in s, in [{MIN_STEP_S:g}, {MAX_STEP_S:g}]')
    parser.add_argument('--force', action='store_true',
                        help='replace runs already in the output directory')
    parser.add_argument('--integrator', choices=INTEGRATORS, default=DEFAULT_INTEGRATOR,
                        help=integrators_text())
    _add_scenario_arguments(parser)


def _add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='change a scenario or model key (VALUE is YAML), e.g. '
                             'options.water_formula=box, initial.speed_kn=16 or '
                             "timeline.3.time_s=110; repeatable; 'herald-sim keys' lists them")
    parser.add_argument('--model-file', type=Path, default=None,
                        help='model file (default: the packaged config/herald.yaml)')


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``herald-sim``."""
    formatter = argparse.ArgumentDefaultsHelpFormatter
    parser = argparse.ArgumentParser(prog='herald-sim', description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    one = sub.add_parser('run', formatter_class=formatter, help='run one scenario offline',
                         description='Run one scenario offline: summary.json and '
                                     'trajectory.csv in --out, optionally its figure and bag.')
    one.add_argument('scenario', help=SCENARIO_HELP)
    one.add_argument('--out', type=Path, default=None,
                     help='output directory (default: out/<scenario>)')
    one.add_argument('--figure', action='store_true', help='also draw figure.png')
    one.add_argument('--bag', type=Path, default=None,
                     help='also write the run as a rosbag2 MCAP bag in this new directory '
                          "(the live recorder's format)")
    _add_model_arguments(one)
    every = sub.add_parser('runs', formatter_class=formatter,
                           help="run Hua's twelve runs: table and reports",
                           description="Run Hua's twelve runs: each in DIR/<run> with its "
                                       'report, the comparison table in DIR/runs.md and '
                                       'DIR/report.md.')
    every.add_argument('--out', type=Path, default=Path('out/runs'), help='output directory')
    every.add_argument('--bags', type=Path, default=None,
                       help='also write each run as a bag DIR/<run>')
    _add_model_arguments(every)
    report = sub.add_parser('report', formatter_class=formatter,
                            help='write report.md of a run directory or a bag',
                            description='Write report.md with its figures into a directory '
                                        "written by 'herald-sim run' or into a bag "
                                        "directory (from 'run --bag', 'replay' or the "
                                        'recorder).  A bag whose recording stops before '
                                        'the run ended gets a report that says so and '
                                        'gives no result, and exit status 1.')
    report.add_argument('run_dir', type=Path, help='a run directory or a bag directory')
    sub.add_parser('compile', formatter_class=formatter,
                   help="compile the model kernel into numba's cache",
                   description="Compile every function of the model kernel into numba's "
                               'cache beside the installed package (20 s to a minute), so '
                               'that no later command or node compiles it. scripts/setup.sh '
                               'and colcon build / setup.py install do it; run it after a '
                               'pip install of a wheel, or once where the package cannot '
                               'be written (the cache then goes to $TMPDIR).')
    keys = sub.add_parser('keys', formatter_class=formatter,
                          help='list every scenario and model key: unit, range, default',
                          description='List every key a scenario file, a model file or '
                                      '--set takes, in file units, with its range, its '
                                      'default and what it means (model keys under model.; '
                                      'with --set, ship.X stands for model.ship.X).')
    keys.add_argument('prefix', nargs='?', default='',
                      help="only the keys that start with this: a section such as 'options' "
                           "(as --set writes it) or 'model.options', or a key's start")
    replay = sub.add_parser('replay', formatter_class=formatter,
                            help='replay a scenario through the ROS 2 nodes into a bag',
                            description='Replay a scenario through the ROS 2 nodes '
                                        '(sim_node, scenario_player, recorder) into a bag, '
                                        'and draw its figure.')
    replay.add_argument('scenario', help=SCENARIO_HELP)
    replay.add_argument('--bag', type=Path, required=True,
                        help='bag directory to create (must not exist)')
    replay.add_argument('--realtime', action='store_true',
                        help='run at wall-clock pace (default: free-running, paced by the '
                             'recorder)')
    replay.add_argument('--rate-hz', type=float, default=50.0,
                        help='simulator ticks per sim second')
    replay.add_argument('--substeps', type=int, default=1, help='integration steps per tick')
    replay.add_argument('--compression', choices=COMPRESSIONS, default='none',
                        help='MCAP chunk compression')
    replay.add_argument('--timeout', type=float, default=None,
                        help='wall-clock limit of the run in s (default: scenario end + 720: '
                             'start-up, a first compile of the model kernel, shutdown)')
    replay.add_argument('--isolated', action='store_true',
                        help='run the nodes in a private ROS domain on this host, one of '
                             '1-100 reserved with domain_coordinator (it is named); '
                             'default: your ROS_DOMAIN_ID and discovery range')
    _add_scenario_arguments(replay)
    _add_bag_parser(sub)
    _add_live_parser(sub, formatter)
    _add_sweep_command(sub)
    return parser


# ---------------------------------------------------------------- herald-sim live

def port_number(text: str) -> int:
    """Parse --port: a TCP port, 0 (any free port) to 65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a port number') from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f'{text!r}: expected a port in [0, 65535]')
    return value


def real_time_factor(text: str) -> float:
    """Parse --real-time-factor: a finite factor in (0, 100]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and 0.0 < value <= 100.0):
        raise argparse.ArgumentTypeError(f'{text!r}: expected a factor in (0, 100]')
    return value


def _add_live_parser(sub: Any, formatter: Any) -> None:
    live = sub.add_parser('live', formatter_class=formatter,
                          help='run a scenario live through the ROS 2 nodes, optionally '
                               'with the Foxglove bridge',
                          description='Run a scenario live in your ROS domain (sim_node '
                                      'and scenario_player) until Ctrl-C; with --foxglove '
                                      'also serve it to Foxglove over its WebSocket '
                                      'protocol, starting the run when a client connects.')
    live.add_argument('scenario', help=SCENARIO_HELP)
    live.add_argument('--foxglove', action='store_true',
                      help='serve the run to Foxglove (foxglove_bridge in this process)')
    live.add_argument('--port', type=port_number, default=8765, help='Foxglove WebSocket port')
    live.add_argument('--host', default='127.0.0.1',
                      help='address to listen on (another than 127.0.0.1 opens the view '
                           'to your network)')
    live.add_argument('--real-time-factor', type=real_time_factor, default=1.0,
                      help='sim seconds per wall second')
    _add_scenario_arguments(live)


def _command_live(args: argparse.Namespace) -> int:
    live = _module('herald_sim.ros.live', 'herald-sim live')
    return live.live(args.scenario, args.foxglove, args.host, args.port,
                     args.real_time_factor, args.set, args.model_file)


# --- end of herald-sim live ---------------------------------------------------------


def _run_one(args: argparse.Namespace, name: str, out: Path,
             bag: Optional[Path]) -> Dict[str, Any]:
    """Run a scenario, write its files (and bag); return its summary."""
    scenario = load_scenario(name, args.model_file, args.set)
    out.mkdir(parents=True, exist_ok=True)  # an output that cannot be made fails before the run
    if bag is not None:
        offline_bags = _module('herald_sim.ros.offline', 'writing a bag')
        try:
            trajectory = offline_bags.run_with_bag(scenario, bag, args.dt, args.integrator)
        except FileExistsError as error:
            raise ConfigError(str(bag), '--bag', str(error)) from None
    else:
        trajectory = _module('herald_sim.runtime.offline', 'a run').run(
            scenario, args.dt, args.integrator)
    run_files = _module('herald_sim.analysis.run_files', 'writing a run')
    figure = getattr(args, 'figure', False) or args.command == 'runs'
    return run_files.write_run(trajectory, out, figure=figure)


def _command_run(args: argparse.Namespace) -> int:
    out = new_output(args.out if args.out is not None else
                     Path('out') / load_scenario(args.scenario, args.model_file, args.set).name,
                     args.force)
    result = _run_one(args, args.scenario, out, args.bag)
    print(json.dumps(result, indent=2))
    if result['error']:
        print(f'herald-sim run: error: {result["error"]}', file=sys.stderr)
        return ExitCode.FAILURE
    return ExitCode.OK


def _command_runs(args: argparse.Namespace) -> int:
    report = _module('herald_sim.analysis.report', 'a report')
    run_files = _module('herald_sim.analysis.run_files', 'reading a run')
    tables = _module('herald_sim.analysis.tables', 'the runs table')
    if any(assignment.partition('=')[0].strip() == 'name' for assignment in args.set):
        raise ConfigError('--set name', 'name', 'the twelve runs keep their own names in '
                                                "'runs' (their output directories)")
    for name in PAPER_RUNS:
        new_output(args.out / name, args.force)
    results = []
    for i, name in enumerate(PAPER_RUNS, 1):
        progress(f'[{i}/{len(PAPER_RUNS)}] {name} ...')
        out = args.out / name
        bag = args.bags / name if args.bags else None
        _run_one(args, name, out, bag)
        result, series = run_files.read_run(out)
        report.write_report(out, result, series, 'trajectory.csv')
        results.append(result)
    config = load_scenario(PAPER_RUNS[0], args.model_file, args.set).config
    table = tables.runs_table(results) + '\n\n' + tables.statics_text(config)
    (args.out / 'runs.md').write_text(table + '\n')
    print(table)
    print(report.write_runs_report(args.out, results))
    return ExitCode.OK


def _is_bag(directory: Path) -> bool:
    """Whether a directory is a bag (metadata.yaml or an MCAP file in it) to ``report``."""
    try:
        return os.path.lexists(directory / 'metadata.yaml') or any(
            entry.name.endswith('.mcap') for entry in os.scandir(directory))
    except OSError:
        return False


def _command_report(args: argparse.Namespace) -> int:
    if _is_bag(args.run_dir):
        # Check (and refuse) the bag before the reader imports the model.
        checked = _module('herald_sim.bags.bag_files', 'reading a bag').check_bag(args.run_dir)
        result, series = _module('herald_sim.bags.reader', 'reading a bag').read_bag(
            args.run_dir, checked=checked)
        source = 'the bag'
    else:
        result, series = _module('herald_sim.analysis.run_files', 'reading a run').read_run(
            args.run_dir)
        source = 'trajectory.csv'
    report = _module('herald_sim.analysis.report', 'a report')
    print(report.write_report(args.run_dir, result, series, source))
    recording = result.get('recording', {})
    if not recording.get('complete', True):
        print(f'herald-sim report: error: {args.run_dir}: an incomplete recording, no '
              f"result: it stops at t = {recording['stops_at_s']:.2f} s; {recording['why']}",
              file=sys.stderr)
        return ExitCode.FAILURE
    return ExitCode.OK


MODEL_PREFIX = 'model.'
"""What --set's short model keys leave out: ship.kg_m is model.ship.kg_m."""


def _command_keys(args: argparse.Namespace) -> int:
    prefixes = (args.prefix, MODEL_PREFIX + args.prefix)
    rows = [row for row in describe() if row.key.startswith(prefixes)]
    if not rows:
        keys = [row.key.split(',')[0] for row in describe()]
        sections = sorted({key.split('.')[key.startswith(MODEL_PREFIX)] for key in keys})
        raise ConfigError('keys', args.prefix[:40], 'no key starts with this; the sections '
                                                    'and keys: ' + ', '.join(sections))
    print(format_keys(rows))
    return ExitCode.OK


def _command_compile(_args: argparse.Namespace) -> int:
    import time
    from herald_sim.config import load_scenario
    from herald_sim.model import kernel
    from herald_sim.model.dynamics import model_parameters
    from herald_sim.model.jit import cache_location
    from herald_sim.sweep.batch import warm_up
    started = time.monotonic()
    warm_up(option_sets=((),))  # the default option set: what every documented run uses
    codes = model_parameters(load_scenario('run02').config)[1]
    location = cache_location(kernel.specialised(codes).advance)
    where = f"in numba's cache, {location}" if location else 'in no cache (none writable)'
    print(f'herald-sim compile: the model kernel is compiled for the default options, '
          f'{where} ({time.monotonic() - started:.1f} s)')
    return ExitCode.OK


def _command_replay(args: argparse.Namespace) -> int:
    replay = _module('herald_sim.ros.replay', 'herald-sim replay')
    return replay.replay(args.scenario, args.bag, args.realtime, args.set, args.rate_hz,
                         args.substeps, args.model_file, args.compression,
                         timeout_s=args.timeout, isolated=args.isolated)


# ---------------------------------------------------------------- bag tools
def _add_bag_parser(sub: Any) -> None:
    bag = sub.add_parser('bag', help='bag tools: recover a bag a recorder left incomplete',
                         description='Tools for the bags of the recorder and of run --bag.')
    tools = bag.add_subparsers(dest='bag_command', required=True, metavar='TOOL',
                               help='the tool to run')
    recover = tools.add_parser(
        'recover', help='rebuild a bag a killed recorder or damage left incomplete',
        description='Make a complete bag (metadata.yaml and an indexed, finished MCAP '
                    'file) of what a killed recorder, one stopped by a full disk, or a '
                    'damaged file left in DIR: every chunk whose CRC checks out, before '
                    'and after any damage, with the custom_data kept.  The original '
                    'files are kept beside it as *.damaged; a bag that reads through is '
                    'left as it is.  Needs free space for a copy of the bag.')
    recover.add_argument('bag_dir', type=Path, metavar='DIR', help='the bag directory')


def _command_bag(args: argparse.Namespace) -> int:
    from herald_sim.bags.bag_files import BagError

    recover = _module('herald_sim.bags.recover', 'herald-sim bag recover')
    try:
        recovery = recover.recover(args.bag_dir)
    except (recover.RecoveryError, BagError) as error:
        print(f'herald-sim bag recover: error: {error}', file=sys.stderr)
        return ExitCode.FAILURE
    if not recovery.rebuilt:
        print(f'herald-sim bag recover: {args.bag_dir} is complete; nothing to do')
        return ExitCode.OK
    count = sum(recovery.messages.values())
    of = f' (of {recovery.expected} in its summary)' if recovery.expected else ''
    end = ('' if recovery.end_ns is None
           else f', the last at log time {recovery.end_ns / 1e9:.3f} s')
    why = (f'skipped or repaired {len(recovery.damage)}: ' + '; '.join(recovery.damage[:3])
           + (' ...' if len(recovery.damage) > 3 else '') if recovery.damage
           else f'it did not read through: {recovery.stopped_at}')
    kept = ', '.join(path.name for path in recovery.kept)
    print(f'herald-sim bag recover: {args.bag_dir}: {count} messages{of} on '
          f'{len(recovery.messages)} topics recovered{end}; {why}; the original is kept as '
          f'{kept}')
    return ExitCode.OK


# ---------------------------------------------------------------- sweep

SWEEP_DESCRIPTION = """\
Run a sweep file: a base scenario and grid or Monte Carlo axes over any --set key.
Chunks of cases run on every core (worker processes), or on Dask: --dask local starts
a LocalCluster, --dask tcp://HOST:8786 uses a running scheduler. Writes
DIR/results.parquet (one row per case), DIR/sweep.json, figures and DIR/report.md.
The sweep's size and estimated time are shown before it starts; one estimated to take
more than a day is refused unless --yes. An interrupted sweep (Ctrl-C: exit 130,
SIGTERM: exit 143, a killed worker: exit 1) keeps its finished chunks and those in
flight: run the same command again to finish it."""


def positive_int(text: str) -> int:
    """Parse a count >= 1."""
    try:
        value = int(text[:20])
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text[:20]!r} is not an integer') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'{value}: expected an integer >= 1')
    return value


def _add_sweep_command(sub: Any) -> None:
    sweep = sub.add_parser('sweep', formatter_class=argparse.RawDescriptionHelpFormatter,
                           help='run a sweep: many cases on every core or a Dask cluster',
                           description=SWEEP_DESCRIPTION)
    sweep.add_argument('sweep_file', metavar='SWEEP.yaml',
                       help='sweep file, or the name of a study in config/sweeps ('
                            + (', '.join(sweep_names()) or 'none found') + ')')
    sweep.add_argument('--out', type=Path, default=None,
                       help='output directory (default: out/sweeps/<sweep name>)')
    sweep.add_argument('--workers', type=positive_int, default=None,
                       help='worker processes (default: one per core; 1 runs in this '
                            "process); with --dask local, the LocalCluster's workers")
    sweep.add_argument('--dask', default=None, metavar='local|ADDRESS',
                       help="run the chunks on Dask: 'local' or a scheduler address")
    sweep.add_argument('--chunk-size', type=positive_int, default=None,
                       help='cases per task (default: a few tasks per worker)')
    sweep.add_argument('--yes', action='store_true',
                       help='run a sweep estimated to take more than a day')


def process_age_s() -> float:
    """Return how long this process has run, s (Linux /proc; else 0): the interpreter too."""
    try:
        fields = Path('/proc/self/stat').read_text().rpartition(')')[2].split()
        started_s = int(fields[19]) / os.sysconf('SC_CLK_TCK')
        return max(0.0, time.clock_gettime(time.CLOCK_BOOTTIME) - started_s)
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0


def _command_sweep(args: argparse.Namespace) -> int:
    started = time.monotonic() - process_age_s()  # sweep.json's wall time: the whole command
    spec_module = _module('herald_sim.sweep.spec', 'herald-sim sweep')
    name, studies = args.sweep_file, sweep_names()
    if ('/' not in name and not Path(name).suffix and name not in studies
            and not Path(name).is_file()):  # a study's name, misspelt
        raise ConfigError(name[:80], '(study)', 'neither a sweep file nor a study in '
                          'config/sweeps; the studies: ' + (', '.join(studies) or 'none'))
    spec = spec_module.load_sweep(args.sweep_file)  # before anything heavy is imported
    workers = args.workers or os.cpu_count() or 1
    if args.dask is None:
        spec.check_size(workers, args.yes)
    out = args.out if args.out is not None else Path('out') / 'sweeps' / spec.name
    if args.dask is None and workers > 1 and not (out / RESULTS_NAME).is_file():
        # The workers' fork server loads the kernel while the runner is imported.
        _module('herald_sim.sweep.worker_server', 'herald-sim sweep').worker_context()
    runner = _module('herald_sim.sweep.runner', 'herald-sim sweep')
    _module('matplotlib', 'herald-sim sweep')
    from concurrent.futures.process import BrokenProcessPool
    restore = runner.stop_on_signals()
    try:
        outcome = runner.run_sweep(spec, out, args.workers, args.dask, args.chunk_size,
                                   confirmed=args.yes, started=started)
    except KeyboardInterrupt as error:
        number = getattr(error, 'signal_number', signal.SIGINT)
        name = signal.Signals(number).name
        print(f'herald-sim sweep: stopped by {name}; the finished chunks (and those that '
              f'were running) are kept in {out}: run the same command again to finish',
              file=sys.stderr)
        return stopped_by(number)
    except BrokenProcessPool:
        print(f'herald-sim sweep: error: a worker process died; the finished chunks are kept '
              f'in {out}: run the same command again to finish', file=sys.stderr)
        return ExitCode.FAILURE
    finally:
        restore()
    counts = outcome.counts
    print(f'{out}: {counts["cases"]} cases, {counts["capsized"]} capsized, '
          f'{counts["survived"]} survived, {counts["error"]} errors, {counts["invalid"]} '
          f'invalid, {outcome.wall_time_s:.1f} s; report {out / "report.md"}')
    return ExitCode.OK


COMMANDS = {'run': _command_run, 'runs': _command_runs, 'report': _command_report,
            'keys': _command_keys, 'compile': _command_compile, 'replay': _command_replay,
            'bag': _command_bag, 'live': _command_live, 'sweep': _command_sweep}


def main(argv: Optional[List[str]] = None) -> int:
    """Run the command line; return the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except MissingDependency as error:
        print(f'herald-sim {args.command}: error: {error}', file=sys.stderr)
        return ExitCode.FAILURE
    except ConfigError as error:
        print(f'herald-sim {args.command}: error: {error}', file=sys.stderr)
        return ExitCode.BAD_CONFIGURATION
    except BrokenPipeError:  # the reader went away (herald-sim keys | head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return ExitCode.FAILURE
    except OSError as error:  # cannot write: read-only, full, not a directory ...
        where = f' {error.filename}' if error.filename else ''
        print(f'herald-sim {args.command}: error:{where}: {error.strerror or error}',
              file=sys.stderr)
        return ExitCode.FAILURE


if __name__ == '__main__':
    sys.exit(main())
