"""
Markdown reports of runs made by ``herald-sim run`` and ``herald-sim runs``.

A run's report (``report.md`` in its run directory) holds the scenario, the run's
figure (``report_figure.png`` and ``.svg``), its summary beside Hua's printed
figures and the MODEL.md §9 reference reading where ``herald_sim.paper`` gives
them, the model options used and the sources and assumptions behind the run.
The figure is drawn from ``trajectory.csv``, read back into a ``RunSeries``.
"""

import csv
import json
import math
from pathlib import Path
import sys
from typing import List, Optional, Sequence, Tuple

from herald_sim.cli import _cell, runs_table, TABLE_FIGURES
from herald_sim.config import ConfigError, edge_key, load_scenario
from herald_sim.figures import draw_run_figure
from herald_sim.model.dynamics import STATE_NAMES, STATE_UNITS
from herald_sim.model.particulars import ModelConfig, resolve_derived, ShipParticulars
from herald_sim.model.simulation import Scenario
from herald_sim.model.units import KNOT_M_S, TONNE_KG
from herald_sim.paper import PAPER_FINAL, REFERENCE_FINAL
from herald_sim.series import RunSeries
import matplotlib
import numpy as np

REPORT_NAME = 'report.md'
FIGURE_STEM = 'report_figure'
FIGURE_FORMATS = ('png', 'svg')

ROW_LABELS = {
    # Row labels of the run's summary table, by key of summary['final'] or summary.
    'capsized': 'capsized (stop heel reached)',
    'time_to_capsize_s': 't(50°) [s]',
    'speed_kn': 'speed through the water V [kn]',
    'surge_speed_kn': 'surge speed u [kn]',
    'turned_deg': 'turned to starboard [°]',
    'turning_rate_deg_s': 'turning rate r [°/s]',
    'drift_deg': 'drift angle [°]',
    'water_t': 'water on G deck [t]',
    'ingress_stop_s': 'ingress stop [s]',
}

TEXT_FIGURES = {
    # Figures the project material gives only in its text (not in herald_sim.paper):
    # run -> key -> (Hua as stated, MODEL.md §9 reference reading).
    'run01': {'heel_deg': ('≈ 23 (§6.3)', '23.0 (§9)'), 'max_heel_deg': ('', '24.1 (§9)')},
    'run02': {'heel_pause': ('about 22° for about 5 s (§6.3)', '18-20° for about 7 s (§9)')},
    'run04': {'heel_deg': ('', '25 (§9)'), 'max_heel_deg': ('', '32.6 at 44 s (§9)')},
}

REFERENCE_OPTIONS = resolve_derived(ModelConfig()).options
"""The reference reading of MODEL.md §8, derived values (G_g) computed."""

MODELLING_CHOICES = (
    # (choice of the reference reading, MODEL.md section, key in summary['options'] or
    # a Scenario attribute, reference value)
    ('G_g = −1.11 m in eq. (16): minus the G-deck freeboard, the added-buoyancy couple '
     '(g_g_m null: derived from ship.deck_freeboard_m)', '§3.6', 'g_g_m',
     REFERENCE_OPTIONS.g_g_m),
    ('small heel: the free-surface regime, K_w linear in tan φ below φ_t, so an upright '
     'ship with water on deck stays upright unless disturbed', '§3.6', None, None),
    ('GZ: the smooth C¹ curve (linear to 25°, peak 0.875 m at 34°, zero at 57°)',
     '§3.5', 'gz_curve', 'smooth'),
    ('K_turn = −Z_h·Y_h0, from the lift force (not the full Y_h of eq. (7))',
     '§2.1', 'turning_force', 'lift'),
    ("heel coupling: the N'_r ratio 1 + κ_r|φ°| clipped at 0, κ_β linear",
     '§3.3', 'heel_coupling', 'clip'),
    ('rudder: no force at δ = 0 (no MMG inflow angle)', '§3.4', 'rudder_inflow', False),
    ("Y'_rr = −0.0248 and N'_rr = −0.0427 filled from the Kijima (1990) regression "
     '(the illegible third row of Table 2)', '§5.2', None, None),
    ('the tidal current enters only as the initial drift angle 4.8° '
     '(1.5 kn from port at 18 kn)', '§4.3', 'track_current', False),
    ('ingress latch: the inflow stops for good when V first drops to 0.9 V0',
     '§4.1', 'ingress_latch_speed', 'V'),
    ('Run 1 seed φ0 = −1° (K_w(0) = 0); Run 5 sudden heel p0 = −2°/s (value not given)',
     '§6.1', None, None),
    ('Run 12 H_h/d_e = 0.81 assumed (not stated by Hua)', '§6.1', None, None),
)


class ReportError(ConfigError):
    """
    A run directory cannot be reported: one of its files is malformed.

    A ConfigError, so that the ``herald-sim`` command line reports it as one.
    """

    def __init__(self, source, problem: str) -> None:
        super().__init__(str(source), '(file)', problem)


def _column_name(state: str) -> str:
    """Return the trajectory.csv column of a state, as cli.trajectory_columns names it."""
    unit = STATE_UNITS[STATE_NAMES.index(state)]
    return f'{state}_{unit.replace("/", "_per_")}'


SERIES_COLUMNS = {
    # RunSeries field -> trajectory.csv column
    'time_s': 'time_s', 'heel_rad': _column_name('phi'),
    'yaw_rate_rad_s': _column_name('r'), 'water_kg': _column_name('m_w'),
    'north_m': _column_name('x0'), 'east_m': _column_name('y0'),
    'roll_water_n_m': 'roll_water_N_m', 'roll_turning_n_m': 'roll_turning_N_m',
    'roll_restoring_n_m': 'roll_restoring_N_m', 'rudder_rad': _column_name('delta'),
}
SPEED_COLUMNS = (_column_name('u'), _column_name('v'))


def read_series(csv_path: Path, name: str, restoring_scale_n_m: float) -> RunSeries:
    """Read a run's ``trajectory.csv`` back into a RunSeries (speed V = hypot(u, v))."""
    csv_path = Path(csv_path)
    with open(csv_path, newline='') as stream:
        reader = csv.reader(stream)
        try:
            header = next(reader)
        except StopIteration:
            raise ReportError(csv_path, 'empty file') from None
        rows = [row for row in reader if row]
    needed = list(SERIES_COLUMNS.values()) + list(SPEED_COLUMNS)
    missing = [c for c in needed if c not in header]
    if missing:
        raise ReportError(csv_path, f'missing columns {missing}')
    if not rows:
        raise ReportError(csv_path, 'no samples')
    try:
        data = np.array(rows, dtype=float)
    except ValueError as error:
        raise ReportError(csv_path, f'not a table of numbers: {error}') from None
    if data.ndim != 2 or data.shape[1] != len(header):
        raise ReportError(csv_path, 'rows of unequal length')
    columns = {c: data[:, header.index(c)] for c in needed}
    fields = {f: columns[c] for f, c in SERIES_COLUMNS.items()}
    speed = np.hypot(columns[SPEED_COLUMNS[0]], columns[SPEED_COLUMNS[1]])
    return RunSeries(name=name, speed_m_s=speed, restoring_scale_n_m=restoring_scale_n_m,
                     **fields)


def _load_summary(run_dir: Path) -> dict:
    path = run_dir / 'summary.json'
    if not path.is_file():
        raise FileNotFoundError(f'{path}: no such file (is {run_dir} a herald-sim run '
                                'directory?)')
    try:
        result = json.loads(path.read_text())
    except ValueError as error:
        raise ReportError(path, f'invalid JSON: {error}') from None
    if not isinstance(result, dict) or 'scenario' not in result or 'final' not in result:
        raise ReportError(path, 'not a herald-sim run summary')
    return result


def _try_load_scenario(name: str) -> Tuple[Optional[Scenario], str]:
    """Return (the packaged scenario of that name or None, why it could not be loaded)."""
    try:
        return load_scenario(name), ''
    except (ConfigError, FileNotFoundError) as error:
        return None, str(error)


def _ship_context(scenario: Optional[Scenario]) -> Tuple[ShipParticulars, str]:
    """Return the ship particulars for W·GM and a sentence saying where they come from."""
    if scenario is not None:
        return scenario.config.ship, (f'from the ship particulars of scenario '
                                      f'`{scenario.name}` as loaded now')
    return ModelConfig().ship, ('from the **default ModelConfig** (the scenario could not '
                                'be loaded)')


def _ours(result: dict, key: str):
    return result['final'].get(key, result.get(key))


def _pause_text(pause: Optional[dict]) -> str:
    if pause is None:
        return 'none'
    return (f"{pause['angle_deg']:.1f}° for {pause['duration_s']:.1f} s "
            f"from {pause['start_s']:.1f} s")


def _summary_table(result: dict) -> List[str]:
    """Return the run's summary table: ours | Hua printed | MODEL.md §9 reference."""
    name = result['scenario']
    paper = PAPER_FINAL.get(name, {})
    reference = REFERENCE_FINAL.get(name, {})
    text = TEXT_FIGURES.get(name, {})
    compared = bool(paper or reference or text)
    rows: List[Tuple[str, str, str, str]] = []
    for header, key, digits in TABLE_FIGURES:
        printed = _cell(paper[key], digits) if key in paper else ''
        if key == 'surge_speed_kn' and 'speed_kn' in paper:
            printed = _cell(paper['speed_kn'], digits)
        if printed and key in ('speed_kn', 'surge_speed_kn'):
            printed += ' ¹'
        rows.append((ROW_LABELS.get(key, header), _cell(_ours(result, key), digits), printed,
                     _cell(reference[key], digits) if key in reference else ''))
    for key, label, ours in (
            ('max_heel_deg', 'max heel [°]', _cell(result.get('max_heel_deg'))),
            ('heel_deg', 'heel at the end [°]', _cell(result['final'].get('heel_deg'))),
            ('heel_pause', 'heel pause ²', _pause_text(result.get('heel_pause')))):
        printed, ref = text.get(key, ('', ''))
        rows.append((label, ours, printed, ref))
    if compared:
        lines = ['| figure | ours | Hua 1996 (printed) | MODEL.md §9 reference |',
                 '|---|---|---|---|']
        lines += [f'| {a} | {b} | {c or "-"} | {d or "-"} |' for a, b, c, d in rows]
    else:
        lines = ['| figure | ours |', '|---|---|']
        lines += [f'| {a} | {b} |' for a, b, _, _ in rows]
    lines.append('')
    if compared:
        lines.append('¹ Hua prints one "ship speed", which may be V or u (MODEL.md §6.2); '
                     'it is shown against both.  ')
    else:
        lines.append(f"Hua's final figures for {name} are not in the project material "
                     '(MODEL.md §6.2 withholds them as an independent check).  ')
    lines.append('² The longest interval before the maximum heel over which |heel| stays '
                 'at or above 10° within a 3° band, if at least 2 s '
                 '(herald_sim.model.trajectory.heel_pause); angle = mean |heel| over it.')
    if text:
        lines.append('')
        lines.append('Figures marked § are stated only in the text of MODEL.md '
                     '(§6.3: Hua as quoted, §9: the reference reading).')
    return lines


def _option_text(key: str, value) -> Tuple[str, str]:
    """Return an option's file key (as for --set options.KEY) and its value in file units."""
    file_key, factor = edge_key(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return file_key, str(value).lower() if isinstance(value, bool) else str(value)
    return file_key, f'{value / factor:.6g}'


def _options_table(options: dict) -> List[str]:
    reference = REFERENCE_OPTIONS
    lines = ['| option | this run | reference (MODEL.md §8) |', '|---|---|---|']
    for key, value in options.items():
        file_key, shown = _option_text(key, value)
        if hasattr(reference, key):
            _, ref = _option_text(key, getattr(reference, key))
        else:
            ref = '?'
        if ref != shown:
            shown = f'**{shown}**'
        lines.append(f'| `{file_key}` | {shown} | {ref} |')
    lines.append('')
    lines.append('Values in bold differ from the reference reading.')
    return lines


def _choices_list(options: dict, scenario: Optional[Scenario]) -> List[str]:
    lines = []
    for text, section, key, reference in MODELLING_CHOICES:
        line = f'- {text} (MODEL.md {section})'
        if key in options and options[key] != reference:
            file_key, shown = _option_text(key, options[key])
            line += f'; **differs in this run**: `options.{file_key}` = {shown}'
        elif key is not None and key not in options and scenario is not None:
            value = getattr(scenario, key, reference)
            if value != reference:
                shown = _option_text(key, value)[1]
                line += f'; **differs in this run**: scenario `{key}` = {shown}'
        lines.append(line)
    return lines


def _scenario_lines(name: str, scenario: Optional[Scenario], why: str,
                    options: dict) -> List[str]:
    lines = []
    if scenario is None:
        lines.append(f'The scenario `{name}` could not be loaded by name, so its sources and '
                     'notes are not shown: the run was probably made from a scenario file '
                     f'given by path. ({why})')
        return lines
    lines.append(f'Scenario file sources and notes (`{name}`):')
    lines.append('')
    lines += [f'- {note}' for note in scenario.notes] or ['- (none given)']
    file_options = {k: getattr(scenario.config.options, k) for k in options
                    if hasattr(scenario.config.options, k)}
    differ = sorted(k for k, v in file_options.items() if options[k] != v)
    if differ:
        lines.append('')
        lines.append('The run used options that differ from the scenario file '
                     f"({', '.join(f'`{edge_key(k)[0]}`' for k in differ)}): it was made with "
                     '`--set` or another model file, which summary.json does not record; '
                     'the ship particulars used for W·GM are those of the file.')
    return lines


def _initial_lines(scenario: Optional[Scenario]) -> List[str]:
    if scenario is None:
        return []
    init = scenario.initial
    parts = [f'V0 = {init.speed_m_s / KNOT_M_S:.1f} kn',
             f'β0 = {math.degrees(init.drift_rad):.1f}°',
             f'W0 = {init.water_kg / TONNE_KG:.0f} t']
    if init.heel_rad:
        parts.append(f'φ0 = {math.degrees(init.heel_rad):.1f}°')
    if init.roll_rate_rad_s:
        parts.append(f'p0 = {math.degrees(init.roll_rate_rad_s):.1f}°/s')
    for phase in scenario.ingress:
        text = f'ingress {phase.rate_kg_s / TONNE_KG:.1f} t/s from {phase.start_s:.0f} s'
        if phase.duration_s is not None:
            text += f' for {phase.duration_s:.0f} s'
        if phase.stop_speed_fraction is not None:
            text += f' until V < {phase.stop_speed_fraction:.2f} V0'
        parts.append(text)
    if scenario.freeze_turning:
        parts.append('turning frozen (roll only)')
    return ['Initial state and flooding: ' + '; '.join(parts) + '.', '']


def write_report(run_dir: Path) -> Path:
    """
    Write ``report.md`` and ``report_figure.png/.svg`` into a run directory or a bag.

    A run directory is one written by ``herald-sim run`` (summary.json, trajectory.csv);
    a bag directory (metadata.yaml) is read back with ``bag_series.BagRun``.
    """
    run_dir = Path(run_dir)
    if (run_dir / 'metadata.yaml').is_file():
        from herald_sim.bag_series import BagRun
        recorded = BagRun(run_dir)
        result, series, source = recorded.summary(), recorded.series(), 'the bag'
        name = str(result['scenario'])
        scenario, why = _try_load_scenario(name)
        ship, ship_source = _ship_context(scenario)
        restoring_scale = series.restoring_scale_n_m
    else:
        result = _load_summary(run_dir)
        csv_path = run_dir / 'trajectory.csv'
        if not csv_path.is_file():
            raise FileNotFoundError(f'{csv_path}: no such file')
        name = str(result['scenario'])
        scenario, why = _try_load_scenario(name)
        ship, ship_source = _ship_context(scenario)
        restoring_scale = ship.weight_n * ship.gm_m
        series, source = read_series(csv_path, name, restoring_scale), 'trajectory.csv'

    with matplotlib.rc_context({'svg.fonttype': 'none', 'svg.hashsalt': 'herald_sim'}):
        figures = draw_run_figure(series, run_dir / FIGURE_STEM, FIGURE_FORMATS)
    options = result.get('options', {})

    lines = [f'# {name}: Herald of Free Enterprise capsize model (after Hua 1996)', '']
    if scenario is not None and scenario.description:
        lines += [scenario.description, '']
    if result.get('capsized'):
        outcome = ('Capsized: |heel| reached the stop angle at '
                   f"t = {_cell(result.get('time_to_capsize_s'))} s.")
    else:
        outcome = f"Did not capsize: the run ended at t = {_cell(result.get('t_end_s'))} s."
    lines += [f"{outcome} Model version {result.get('model_version', '?')}.", '']
    lines += _initial_lines(scenario)
    lines += ['## Figure', '',
              f'![{name}: heel, heeling moments, turning rate, speed, water and track]'
              f'({figures[0].name})', '',
              'Also as ' + ', '.join(f'[{p.suffix[1:].upper()}]({p.name})' for p in figures[1:])
              + f'.  Drawn from {source} ({len(series.time_s)} samples).', '',
              "The moments are drawn as equivalent heel K' = K / (W·GM) (MODEL.md §3.7) with "
              f'W·GM = {restoring_scale / 1e6:.1f} MN·m/rad (W = {ship.weight_n / 1e6:.1f} MN, '
              f'GM = {ship.gm_m:.2f} m), {ship_source}.', '']
    lines += ['## Summary', ''] + _summary_table(result) + ['']
    lines += ['## Model options', ''] + _options_table(options) + ['']
    lines += ['## Sources and assumptions', '']
    lines += _scenario_lines(name, scenario, why, options) + ['']
    lines += ['Modelling choices of the reference reading (MODEL.md §8), and where this run '
              'departs from them:', '']
    lines += _choices_list(options, scenario) + ['']
    path = run_dir / REPORT_NAME
    path.write_text('\n'.join(lines))
    return path


def progress(text: str) -> None:
    """Print a progress line to stderr, only on a terminal."""
    stream = sys.stderr
    if stream is not None and stream.isatty():
        print(text, file=stream, flush=True)


def write_runs_report(out_dir: Path, results: Sequence[dict]) -> Path:
    """Write each run's report and one ``report.md`` of all runs in ``out_dir``; return it."""
    out_dir = Path(out_dir)
    links: List[str] = []
    count = len(results)
    for i, result in enumerate(results, start=1):
        name = str(result['scenario'])
        progress(f'[{i}/{count}] {name} ...')
        write_report(out_dir / name)
        scenario, _ = _try_load_scenario(name)
        description = f': {scenario.description}' if scenario and scenario.description else ''
        links.append(f'- [{name}]({name}/{REPORT_NAME}){description}')
    lines = ["# Hua's (1996) runs: Herald of Free Enterprise capsize model", '',
             '## Comparison', '', runs_table(results), '', '## Runs', '']
    lines += links or ['(no runs)']
    lines.append('')
    path = out_dir / REPORT_NAME
    path.write_text('\n'.join(lines))
    return path
