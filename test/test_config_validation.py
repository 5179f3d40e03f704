"""
Bad configuration files give a clear ``ConfigError`` naming the file and the key.

Every kind of mistake is made once in a model file (``herald.yaml`` layout, read by
``load_model_config``) and once in a scenario file (``load_scenario``): an unknown
key, a wrong type, a non-finite or out-of-range number, a bad option choice, a
missing required entry, invalid YAML and a missing file.  The command line
``python -m herald_sim run`` must report the same errors on stderr, exit non-zero
and print no traceback.  Finally the shipped ``herald.yaml`` must be exactly the
dataclass defaults (``ModelConfig()``).
"""

import dataclasses
import os
from pathlib import Path
import subprocess
import sys

from herald_sim.config import ConfigError, edge_key, load_model_config, load_scenario
from herald_sim.model.particulars import ModelConfig
import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
MODEL_TEXT = (REPO / 'config' / 'herald.yaml').read_text()
SCENARIO_TEXT = (REPO / 'config' / 'scenarios' / 'run02.yaml').read_text()


def edited(text, old, new):
    """Return ``text`` with the one occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, old
    return text.replace(old, new)


# (id, file text, dotted key expected in the message)
MODEL_CASES = [
    ('unknown-key', edited(MODEL_TEXT, '      gm_m: 1.7\n',
                           '      gm_m: 1.7\n      gm_typo: 1.7\n'), 'ship.gm_typo'),
    ('unknown-section', edited(MODEL_TEXT, '    hull:', '    hul:'), 'hul'),
    ('string-for-number', edited(MODEL_TEXT, 'gm_m: 1.7', "gm_m: '1.7'"), 'ship.gm_m'),
    ('number-for-bool', edited(MODEL_TEXT, 'cosphi_in_kw: true', 'cosphi_in_kw: 1'),
     'options.cosphi_in_kw'),
    ('bool-for-number', edited(MODEL_TEXT, 'n_phi: -0.0076', 'n_phi: true'), 'hull.n_phi'),
    ('nan', edited(MODEL_TEXT, 'gm_m: 1.7', 'gm_m: .nan'), 'ship.gm_m'),
    ('inf', edited(MODEL_TEXT, 'x_a_m: 5.0', 'x_a_m: .inf'), 'ship.x_a_m'),
    ('minus-inf', edited(MODEL_TEXT, 'g_g_m: null', 'g_g_m: -.inf'), 'options.g_g_m'),
    ('out-of-range', edited(MODEL_TEXT, 'hh_over_de: 0.81', 'hh_over_de: 5.0'),
     'ship.hh_over_de'),
    ('negative-mass', edited(MODEL_TEXT, 'mass_t: 8600.0', 'mass_t: -8600.0'), 'ship.mass_t'),
    ('bad-choice', edited(MODEL_TEXT, 'water_formula: eq16', 'water_formula: eq17'),
     'options.water_formula'),
    ('missing-parameters', '/**: {}\n', '/**.ros__parameters'),
    ('missing-root', '# nothing here\n', '/**'),
    ('invalid-yaml', edited(MODEL_TEXT, '    ship:', '    ship: ['), '(file)'),
]

_INITIAL = ('  speed_kn: 18.0\n'
            '  drift_deg: 4.8             # tidal current from port (Hua §3): '
            '4.8 deg = 1.5 kn at 18 kn\n'
            '  water_t: 200.0\n')

SCENARIO_CASES = [
    ('unknown-key', edited(SCENARIO_TEXT, 'speed_kn: 18.0', 'speed_knots: 18.0'),
     'initial.speed_knots'),
    ('unknown-top-key', SCENARIO_TEXT + 't_end: 5.0\n', 't_end'),
    ('unknown-model-key', SCENARIO_TEXT + 'model:\n  hull:\n    y_betta: 0.3\n',
     'model.hull.y_betta'),
    ('string-for-number', edited(SCENARIO_TEXT, 'speed_kn: 18.0', "speed_kn: '18'"),
     'initial.speed_kn'),
    ('number-for-bool', SCENARIO_TEXT + 'freeze_turning: 1\n', 'freeze_turning'),
    ('number-for-bool-option', SCENARIO_TEXT + 'model:\n  options:\n    shallow_water: 1\n',
     'model.options.shallow_water'),
    ('nan', edited(SCENARIO_TEXT, 'water_t: 200.0', 'water_t: .nan'), 'initial.water_t'),
    ('inf', edited(SCENARIO_TEXT, 'rate_t_s: 8.0', 'rate_t_s: .inf'), 'ingress[0].rate_t_s'),
    ('nan-timeline', edited(SCENARIO_TEXT, 'timeline: []',
                            'timeline:\n  - time_s: 1.0\n    rudder_deg: .nan'),
     'timeline[0].rudder_deg'),
    ('out-of-range', edited(SCENARIO_TEXT, 'drift_deg: 4.8 ', 'drift_deg: 90.0 '),
     'initial.drift_deg'),
    ('out-of-range-end', edited(SCENARIO_TEXT, 't_end_s: 60.0', 't_end_s: -1.0'), 't_end_s'),
    ('bad-choice', SCENARIO_TEXT + 'model:\n  options:\n    gz_curve: cubic\n',
     'model.options.gz_curve'),
    ('missing-initial', edited(SCENARIO_TEXT, 'initial:\n' + _INITIAL, ''), 'initial'),
    ('missing-time', edited(SCENARIO_TEXT, 'timeline: []', 'timeline:\n  - rudder_deg: 10.0'),
     'timeline[0].time_s'),
    ('missing-rate', edited(SCENARIO_TEXT, '  - rate_t_s: 8.0\n    start_s: 0.0\n',
                            '  - start_s: 0.0\n'), 'ingress[0].rate_t_s'),
    ('invalid-yaml', edited(SCENARIO_TEXT, 'initial:', 'initial: {'), '(file)'),
]


def check_error(error, path, key):
    """Assert that a ConfigError names the file and the dotted key."""
    message = str(error)
    assert str(path) in message
    assert key in message
    assert error.key == key
    assert Path(error.source) == Path(path)


@pytest.mark.parametrize('text, key', [c[1:] for c in MODEL_CASES],
                         ids=[c[0] for c in MODEL_CASES])
def test_bad_model_file(tmp_path, text, key):
    """Each kind of bad model file raises ConfigError naming the file and the key."""
    path = tmp_path / 'herald.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_model_config(path)
    check_error(info.value, path, key)


@pytest.mark.parametrize('text, key', [c[1:] for c in SCENARIO_CASES],
                         ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario_file(tmp_path, text, key):
    """Each kind of bad scenario file raises ConfigError naming the file and the key."""
    path = tmp_path / 'scenario.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_scenario(str(path))
    check_error(info.value, path, key)


def test_missing_model_file(tmp_path):
    """A model file that does not exist raises ConfigError naming it."""
    path = tmp_path / 'no_such_model.yaml'
    with pytest.raises(ConfigError) as info:
        load_model_config(path)
    check_error(info.value, path, '(file)')


def test_missing_scenario_file(tmp_path):
    """A scenario file that does not exist raises ConfigError naming it."""
    path = tmp_path / 'no_such_scenario.yaml'
    with pytest.raises(ConfigError) as info:
        load_scenario(str(path))
    check_error(info.value, path, '(file)')


def test_bad_model_file_under_a_scenario(tmp_path):
    """A bad model file given to load_scenario is reported against the model file."""
    path = tmp_path / 'herald.yaml'
    path.write_text(edited(MODEL_TEXT, 'gm_m: 1.7', 'gm_m: .inf'))
    with pytest.raises(ConfigError) as info:
        load_scenario('run02', model_file=path)
    check_error(info.value, path, 'ship.gm_m')


def test_override_values_are_validated():
    """A --set style override is validated like a file value."""
    with pytest.raises(ConfigError) as info:
        load_scenario('run02', overrides=['options.heel_coupling=quadratic'])
    assert 'model.options.heel_coupling' in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_scenario('run02', overrides=['initial.water_t=.nan'])
    assert 'initial.water_t' in str(info.value)


def test_shipped_model_file_is_the_defaults():
    """config/herald.yaml loads to exactly ModelConfig() and sets every field."""
    assert load_model_config(REPO / 'config' / 'herald.yaml') == ModelConfig()
    params = yaml.safe_load(MODEL_TEXT)['/**']['ros__parameters']
    defaults = ModelConfig()
    for section in ('ship', 'hull', 'rudder', 'options'):
        fields = dataclasses.fields(getattr(defaults, section))
        assert set(params[section]) == {edge_key(f.name)[0] for f in fields}, section


# ------------------------------------------------------------------------------- CLI

def run_cli(tmp_path, *args):
    """Run ``python -m herald_sim`` with args; return the completed process."""
    env = dict(os.environ)
    env['PYTHONPATH'] = str(REPO) + os.pathsep + env.get('PYTHONPATH', '')
    env['MPLBACKEND'] = 'Agg'
    return subprocess.run([sys.executable, '-m', 'herald_sim', *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)


def check_cli_failure(result, *expected):
    """Assert a non-zero exit with each expected text on stderr and no traceback."""
    assert result.returncode != 0
    assert 'Traceback' not in result.stderr
    for text in expected:
        assert text in result.stderr, (text, result.stderr)


CLI_CASES = ['unknown-key', 'nan', 'bad-choice', 'missing-initial', 'invalid-yaml']


@pytest.mark.parametrize('case', CLI_CASES)
def test_cli_bad_scenario_file(tmp_path, case):
    """``herald-sim run BAD.yaml`` names file and key on stderr and exits non-zero."""
    text, key = next(c[1:] for c in SCENARIO_CASES if c[0] == case)
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    result = run_cli(tmp_path, 'run', str(path), '--out', str(tmp_path / 'out'))
    check_cli_failure(result, str(path), key)
    assert not (tmp_path / 'out' / 'summary.json').exists()


def test_cli_missing_scenario_file(tmp_path):
    """``herald-sim run`` of a missing file names it on stderr, without a traceback."""
    path = tmp_path / 'absent.yaml'
    result = run_cli(tmp_path, 'run', str(path), '--out', str(tmp_path / 'out'))
    check_cli_failure(result, str(path))


def test_cli_bad_override(tmp_path):
    """A bad ``--set`` value names the key; a malformed one names ``--set``."""
    result = run_cli(tmp_path, 'run', 'run02', '--out', str(tmp_path / 'out'),
                     '--set', 'options.gz_curve=cubic')
    check_cli_failure(result, 'run02.yaml', 'model.options.gz_curve')
    result = run_cli(tmp_path, 'run', 'run02', '--out', str(tmp_path / 'out'),
                     '--set', 'gz_curve')
    check_cli_failure(result, '--set', 'gz_curve')


@pytest.mark.parametrize('case', ['nan', 'missing-root'])
def test_cli_bad_model_file(tmp_path, case):
    """A bad ``--model-file`` names file and key on stderr, without a traceback."""
    text, key = next(c[1:] for c in MODEL_CASES if c[0] == case)
    path = tmp_path / 'model.yaml'
    path.write_text(text)
    result = run_cli(tmp_path, 'run', 'run02', '--model-file', str(path),
                     '--out', str(tmp_path / 'out'))
    check_cli_failure(result, str(path), key)


@pytest.mark.parametrize('dt', ['0', '0.6', 'nan'])
def test_cli_bad_step(tmp_path, dt):
    """A step outside (0, 0.5] s is refused with a message, not a traceback."""
    result = run_cli(tmp_path, 'run', 'run02', '--dt', dt, '--out', str(tmp_path / 'out'))
    check_cli_failure(result, 'dt')
