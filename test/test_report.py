"""Tests of the run reports, herald_sim.report."""

import io
import json
import sys
import xml.etree.ElementTree as ElementTree

from herald_sim import cli
from herald_sim.config import edge_key, load_scenario, scenario_path
from herald_sim.figures import PANEL_TITLES
from herald_sim.model.trajectory import run
from herald_sim.report import (
    MODELLING_CHOICES, read_series, ReportError, write_report, write_runs_report)
from herald_sim.series import RunSeries
import numpy as np
import pytest


class _Terminal(io.StringIO):
    """A stderr stand-in that claims to be a terminal."""

    def isatty(self) -> bool:
        """Say yes."""
        return True


class _Pipe(io.StringIO):
    """A stderr stand-in that is not a terminal."""

    def isatty(self) -> bool:
        """Say no."""
        return False


def _run(args) -> None:
    assert cli.main(args) == 0


@pytest.fixture(scope='module')
def run04_report(tmp_path_factory):
    """Run run04 as ``herald-sim run`` does, report it; return (run dir, markdown)."""
    out = tmp_path_factory.mktemp('report') / 'run04'
    _run(['run', 'run04', '--out', str(out)])
    path = write_report(out)
    assert path == out / 'report.md'
    return out, path.read_text()


def _row(markdown: str, label: str) -> list:
    """Return the cells of the table row whose first cell is ``label``."""
    for line in markdown.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if line.startswith('|') and cells[0] == label:
            return cells[1:]
    raise AssertionError(f'no table row {label!r}')


def test_report_writes_markdown_and_figures(run04_report):
    out, markdown = run04_report
    png = out / 'report_figure.png'
    svg = out / 'report_figure.svg'
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert svg.read_text().lstrip().startswith('<?xml')
    assert '](report_figure.png)' in markdown
    assert '](report_figure.svg)' in markdown
    assert markdown.startswith('# run04')
    assert 'Run 4: speed 16 kn' in markdown


def test_report_has_paper_and_reference_figures(run04_report):
    _, markdown = run04_report
    # ours | Hua printed | MODEL.md §9 reference
    assert _row(markdown, 'turned to starboard [°]') == ['121.5', '129.2', '121.5']
    assert _row(markdown, 'water on G deck [t]') == ['448', '448', '448']
    assert _row(markdown, 'turning rate r [°/s]') == ['2.39', '2.34', '2.39']
    assert _row(markdown, 'drift angle [°]') == ['25.7', '14.3', '25.7']
    assert _row(markdown, 'ingress stop [s]') == ['31.1', '31.0', '31.1']
    assert _row(markdown, 'capsized (stop heel reached)') == ['no', 'no', 'no']
    assert _row(markdown, 'speed through the water V [kn]') == ['8.1', '10.7 ¹', '8.1']
    assert _row(markdown, 'surge speed u [kn]') == ['7.3', '10.7 ¹', '7.3']
    assert _row(markdown, 'heel pause ²')[0].startswith('31.6° for 8.1 s')


def test_report_lists_options_sources_and_restoring_scale(run04_report):
    out, markdown = run04_report
    options = json.loads((out / 'summary.json').read_text())['options']
    assert options
    for key, value in options.items():
        assert f'| `{edge_key(key)[0]}` |' in markdown
    assert '| `water_formula` | eq16 | eq16 |' in markdown
    assert '| `heel_cap_deg` | 15 | 15 |' in markdown
    sources = markdown.split('## Sources and assumptions', 1)[1]
    for note in load_scenario('run04').notes:
        assert f'- {note}' in sources
    for text, section, _, _ in MODELLING_CHOICES:
        assert f'- {text} (MODEL.md {section})' in sources
    assert 'differs in this run' not in sources
    assert 'W·GM = 143.4 MN·m/rad' in markdown
    assert 'default ModelConfig' not in markdown


def test_report_figure_has_the_panels(run04_report):
    out, _ = run04_report
    root = ElementTree.parse(out / 'report_figure.svg').getroot()
    texts = [''.join(e.itertext()).strip() for e in root.iter() if e.tag.endswith('}text')]
    for title in PANEL_TITLES:
        assert title in texts
    assert any(t.startswith('run04:') for t in texts)


def test_series_from_csv_equals_the_trajectory(tmp_path):
    traj = run(load_scenario('run04'))
    cli.write_run(traj, tmp_path)
    expected = RunSeries.from_trajectory(traj)
    series = read_series(tmp_path / 'trajectory.csv', 'run04', expected.restoring_scale_n_m)
    assert series.name == expected.name
    assert series.time_s.shape == expected.time_s.shape == (len(traj.time_s),)
    np.testing.assert_allclose(series.heel_rad, traj.column('phi'), rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(series.water_kg, traj.column('m_w'), rtol=0.0, atol=1e-9)
    for field in ('time_s', 'yaw_rate_rad_s', 'speed_m_s', 'north_m', 'east_m',
                  'roll_water_n_m', 'roll_turning_n_m', 'roll_restoring_n_m', 'rudder_rad'):
        np.testing.assert_allclose(getattr(series, field), getattr(expected, field),
                                   rtol=1e-12, atol=1e-12, err_msg=field)


def test_read_series_rejects_a_csv_without_the_columns(tmp_path):
    path = tmp_path / 'trajectory.csv'
    path.write_text('time_s,phi_rad\n0.0,0.0\n')
    with pytest.raises(ReportError, match='missing columns'):
        read_series(path, 'x', 1.0)


def test_report_of_a_scenario_given_by_path(tmp_path):
    text = scenario_path('run04').read_text().replace('name: run04', 'name: trial_by_path')
    yaml_file = tmp_path / 'trial.yaml'
    yaml_file.write_text(text)
    out = tmp_path / 'trial'
    _run(['run', str(yaml_file), '--out', str(out)])
    markdown = write_report(out).read_text()
    assert 'could not be loaded by name' in markdown
    assert 'default ModelConfig' in markdown
    assert 'W·GM = 143.4 MN·m/rad' in markdown
    assert (out / 'report_figure.svg').is_file()


def test_report_marks_options_that_differ(tmp_path):
    out = tmp_path / 'linear'
    _run(['run', 'run04', '--out', str(out), '--set', 'options.gz_curve=linear'])
    markdown = write_report(out).read_text()
    assert '| `gz_curve` | **linear** | smooth |' in markdown
    assert '**differs in this run**: `options.gz_curve` = linear' in markdown
    assert 'differ from the scenario file (`gz_curve`)' in markdown


@pytest.fixture(scope='module')
def runs_dir(tmp_path_factory):
    """Run two scenarios into one ``runs`` layout; return (out dir, summaries)."""
    out = tmp_path_factory.mktemp('runs')
    results = []
    for name in ('run01', 'run12'):
        _run(['run', name, '--out', str(out / name)])
        results.append(json.loads((out / name / 'summary.json').read_text()))
    return out, results


def test_runs_report_table_links_and_progress(runs_dir, monkeypatch):
    out, results = runs_dir
    stderr = _Terminal()
    monkeypatch.setattr(sys, 'stderr', stderr)
    path = write_runs_report(out, results)
    assert path == out / 'report.md'
    markdown = path.read_text()
    assert cli.runs_table(results) in markdown
    for name in ('run01', 'run12'):
        assert f'[{name}]({name}/report.md)' in markdown
        assert (out / name / 'report.md').is_file()
        assert (out / name / 'report_figure.png').is_file()
    assert stderr.getvalue().splitlines() == ['[1/2] run01 ...', '[2/2] run12 ...']
    run12 = (out / 'run12' / 'report.md').read_text()
    assert 'H_h/d_e of Run 12 is not stated by Hua' in run12
    assert "Hua's final figures for run12 are not in the project material" in run12


def test_runs_report_is_quiet_off_a_terminal(runs_dir, monkeypatch):
    out, results = runs_dir
    stderr = _Pipe()
    monkeypatch.setattr(sys, 'stderr', stderr)
    write_runs_report(out, results[:1])
    assert stderr.getvalue() == ''
