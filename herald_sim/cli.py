"""
Offline command-line runner ``herald-sim`` (also ``python -m herald_sim``); no ROS needed.

    herald-sim run SCENARIO [--out DIR] [--bag DIR] [--dt S] [--integrator rk4|pade]
                   [--set K=V ...]
    herald-sim runs [--out DIR] [--bags DIR] [--dt S] [--integrator rk4|pade] [--set K=V ...]
    herald-sim report RUN_DIR                               (report.md of a run)
    herald-sim replay SCENARIO --bag DIR [--realtime]     (through the ROS nodes)
"""

import argparse
import csv
import json
import math
from pathlib import Path
import sys
from typing import List, Optional, Sequence

from herald_sim.config import ConfigError, load_scenario
from herald_sim.model.dynamics import Inputs, Loads, STATE_NAMES, STATE_UNITS
from herald_sim.model.integrators import INTEGRATORS
from herald_sim.model.particulars import ModelConfig
from herald_sim.model.statics import static_capacity_kg, static_heel_rad
from herald_sim.model.trajectory import run, summary, Trajectory
from herald_sim.model.units import KNOT_M_S, TONNE_KG
from herald_sim.paper import PAPER_FINAL, REFERENCE_FINAL
import numpy as np

PAPER_RUNS = tuple(f'run{i:02d}' for i in range(1, 13))


def trajectory_columns(traj: Trajectory) -> dict:
    """Return the CSV columns of a run: time, every state, derived figures, loads."""
    columns = {'time_s': traj.time_s}
    for i, (name, unit) in enumerate(zip(STATE_NAMES, STATE_UNITS)):
        columns[f'{name}_{unit.replace("/", "_per_")}'] = traj.states[:, i]
    columns['speed_kn'] = traj.speed_m_s / KNOT_M_S
    columns['drift_deg'] = np.degrees(traj.drift_rad)
    heading = traj.column('psi')
    columns['turned_deg'] = np.degrees(heading - heading[0])
    columns['heel_to_port_deg'] = -np.degrees(traj.column('phi'))
    columns['water_t'] = traj.column('m_w') / TONNE_KG
    for name in Inputs._fields:
        columns[f'input_{name}'] = traj.column(name)
    for name in Loads._fields:
        unit = 'N_m' if name.startswith('roll') or name == 'yaw_hull' else 'N'
        columns[f'{name}_{unit}'] = traj.column(name)
    return columns


def write_run(traj: Trajectory, out: Path) -> dict:
    """Write summary.json, trajectory.csv and figure.png of a run into ``out``."""
    from herald_sim.figures import draw_run_figure
    from herald_sim.series import RunSeries

    out.mkdir(parents=True, exist_ok=True)
    result = summary(traj)
    (out / 'summary.json').write_text(json.dumps(result, indent=2) + '\n')
    columns = trajectory_columns(traj)
    with open(out / 'trajectory.csv', 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        writer.writerows(zip(*(np.asarray(c).tolist() for c in columns.values())))
    draw_run_figure(RunSeries.from_trajectory(traj), out / 'figure')
    return result


def _cell(value, digits: int = 1) -> str:
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    text = f'{value:.{digits}f}'
    return text[1:] if text.startswith('-') and float(text) == 0.0 else text


TABLE_FIGURES = (
    # (header, key in summary['final'] or summary, digits)
    ('capsized', 'capsized', 0), ('t(50°) s', 'time_to_capsize_s', 1),
    ('V kn', 'speed_kn', 1), ('u kn', 'surge_speed_kn', 1), ('turned °', 'turned_deg', 1),
    ('r °/s', 'turning_rate_deg_s', 2), ('drift °', 'drift_deg', 1), ('water t', 'water_t', 0),
    ('ingress stop s', 'ingress_stop_s', 1),
)


def runs_table(results: Sequence[dict]) -> str:
    """Return a Markdown table: each figure as 'ours (P paper, R MODEL.md §9 reference)'."""
    header = ['run'] + [h for h, _, _ in TABLE_FIGURES] + ['max heel °', 'heel pause']
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for result in results:
        name = result['scenario']
        row = [name]
        for _, key, digits in TABLE_FIGURES:
            ours = result['final'].get(key, result.get(key))
            text = _cell(ours, digits)
            extra = [_cell(table[name][key], digits) if key in table.get(name, {}) else ''
                     for table in (PAPER_FINAL, REFERENCE_FINAL)]
            if any(extra):
                text += f' (P {extra[0] or "-"}, R {extra[1] or "-"})'
            row.append(text)
        pause = result['heel_pause']
        row.append(_cell(result['max_heel_deg']))
        row.append('-' if pause is None else
                   f"{pause['angle_deg']:.1f}° for {pause['duration_s']:.1f} s")
        lines.append('| ' + ' | '.join(row) + ' |')
    lines.append('')
    lines.append('Cells: ours (P: Hua 1996 as printed, R: MODEL.md §9 reference reading); '
                 'speed printed by Hua may be u or V.')
    return '\n'.join(lines)


def time_step_s(text: str) -> float:
    """Parse --dt: a finite step in (0, 0.5] s (the RK4 rudder servo needs dt <= 0.5 s)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and 0.0 < value <= 0.5):
        raise argparse.ArgumentTypeError(f'{text!r}: expected a step in (0, 0.5] s')
    return value


def statics_text(config: ModelConfig) -> str:
    """Return the static heels for 100-700 t and the static capacity (Hua §3, Run 1)."""
    heels = []
    for tonnes in range(100, 800, 100):
        heel = static_heel_rad(config, tonnes * TONNE_KG)
        text = 'capsize' if heel is None else f'{math.degrees(heel):.1f}°'
        heels.append(f'{tonnes} t: {text}')
    capacity_t = static_capacity_kg(config) / TONNE_KG
    return (f'Static heel ({config.options.water_formula}): ' + ', '.join(heels)
            + f'; static capacity {capacity_t:.0f} t (Hua: about 750 t).')


def _add_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--dt', type=time_step_s, default=0.05,
                        help='time step in s, (0, 0.5] (default 0.05)')
    parser.add_argument('--integrator', choices=INTEGRATORS, default='rk4')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                        help='override a scenario or model key, e.g. options.water_formula=box')
    parser.add_argument('--model-file', type=Path, default=None,
                        help='model file (default: the packaged config/herald.yaml)')


def _run_one(args, name: str) -> dict:
    scenario = load_scenario(name, args.model_file, args.set)
    traj = run(scenario, args.dt, args.integrator)
    out = Path(args.out) / scenario.name if args.command == 'runs' else Path(args.out)
    bag = args.bag if args.command == 'run' else (
        Path(args.bags) / scenario.name if args.bags else None)
    if bag is not None:
        from herald_sim.ros.offline_bag import write_offline_bag
        if Path(bag).exists():
            raise ConfigError(str(bag), '--bag', 'exists already; bags are never overwritten')
        write_offline_bag(name, Path(bag), rate_hz=1.0 / args.dt, integrator=args.integrator,
                          model_file=args.model_file, overrides=args.set)
    return write_run(traj, out)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``herald-sim``."""
    parser = argparse.ArgumentParser(prog='herald-sim', description=__doc__.strip().split('\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    one = sub.add_parser('run', help='run one scenario offline')
    one.add_argument('scenario', help='scenario name (run02) or path to a YAML file')
    one.add_argument('--out', default=None, help='output directory (default out/<scenario>)')
    one.add_argument('--bag', type=Path, default=None,
                     help='also write the run as a rosbag2 MCAP bag (the live format)')
    _add_model_arguments(one)
    every = sub.add_parser('runs', help="run the paper's twelve runs and print a table")
    every.add_argument('--out', default='out/runs', help='output directory')
    every.add_argument('--bags', type=Path, default=None,
                       help='also write each run as a bag DIR/<scenario>')
    _add_model_arguments(every)
    report = sub.add_parser('report', help='write report.md of a run directory')
    report.add_argument('run_dir', type=Path, help='a directory written by herald-sim run')
    try:
        from herald_sim.replay import add_replay_arguments
    except ImportError:
        add_replay_arguments = None
    if add_replay_arguments is not None:
        add_replay_arguments(sub.add_parser('replay', help='replay a scenario through the '
                                            'ROS 2 nodes into a bag and draw its figure'))
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    """Run the command line; return the exit code."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == 'run':
            if args.out is None:
                args.out = str(Path('out') / Path(args.scenario).stem)
            result = _run_one(args, args.scenario)
            print(json.dumps(result, indent=2))
        elif args.command == 'runs':
            from herald_sim.report import progress
            results = []
            for i, name in enumerate(PAPER_RUNS, 1):
                progress(f'[{i}/{len(PAPER_RUNS)}] {name} ...')
                results.append(_run_one(args, name))
            table = runs_table(results) + '\n\n' + statics_text(
                load_scenario(PAPER_RUNS[0], args.model_file, args.set).config)
            Path(args.out, 'runs.md').write_text(table + '\n')
            print(table)
            from herald_sim.report import write_runs_report
            print(write_runs_report(Path(args.out), results))
        elif args.command == 'report':
            from herald_sim.report import write_report
            print(write_report(args.run_dir))
        else:
            from herald_sim.replay import replay_from_args
            return replay_from_args(args)
    except (ConfigError, FileNotFoundError) as error:
        print(f'herald-sim: error: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
