"""
Bad configuration gives a clear ``ConfigError`` naming the source and the key.

Every kind of mistake is made once in a model file (``load_model_config``) and once
in a scenario file (``load_scenario``): an unknown key, a wrong type, a duplicate key,
a non-finite or out-of-range number, a bad option choice, a missing required entry,
a cross-field inconsistency, invalid YAML and a missing file.  ``--set`` overrides
are validated the same way but name ``--set KEY`` as their source, and can address
list entries.  The command line ``python -m herald_sim run`` reports the same errors
on stderr, exits non-zero and prints no traceback.  Finally the shipped
``herald.yaml`` is exactly the dataclass defaults, derived values computed.

Messages are checked for the source and the dotted key only, never their wording.
"""

import dataclasses
import math
import os
from pathlib import Path
import subprocess
import sys

from herald_sim.config import (
    ConfigError, edge_key, load_model_config, load_scenario, scenario_names)
from herald_sim.model.particulars import ModelConfig, resolve_derived
import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
MODEL_TEXT = (REPO / 'config' / 'herald.yaml').read_text()
SCENARIO_TEXT = (REPO / 'config' / 'scenarios' / 'run02.yaml').read_text()
ACCIDENT_TEXT = (REPO / 'config' / 'scenarios' / 'accident1987.yaml').read_text()


def edited(text, old, new):
    """Return ``text`` with the one occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, old
    return text.replace(old, new)


def timeline(*entries):
    """Return run02's text with a timeline of flow-style entries."""
    body = ''.join(f'  - {entry}\n' for entry in entries)
    return edited(SCENARIO_TEXT, 'timeline: []', 'timeline:\n' + body)


# (id, file text, dotted key expected in the error)
MODEL_CASES = [
    ('unknown-key', edited(MODEL_TEXT, '  gm_m: 1.7\n', '  gm_m: 1.7\n  gm_typo: 1.7\n'),
     'ship.gm_typo'),
    ('unknown-section', edited(MODEL_TEXT, '\nhull:', '\nhul:'), 'hul'),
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
    ('trim-by-the-stern', edited(MODEL_TEXT, 'trim_by_head_m: 0.8', 'trim_by_head_m: -0.8'),
     'ship.trim_by_head_m'),
    ('bad-choice', edited(MODEL_TEXT, 'water_formula: eq16', 'water_formula: eq17'),
     'options.water_formula'),
    ('number-for-choice', edited(MODEL_TEXT, 'water_formula: eq16', 'water_formula: 16'),
     'options.water_formula'),
    ('duplicate-key', edited(MODEL_TEXT, '  gm_m: 1.7\n', '  gm_m: 1.7\n  gm_m: 1.8\n'),
     'ship.gm_m'),
    ('duplicate-section', MODEL_TEXT + 'hull:\n  y_r: 0.1\n', 'hull'),
    ('deck-longer-than-ship', edited(MODEL_TEXT, 'deck_length_m: 113.0',
                                     'deck_length_m: 130.0'), 'ship.deck_length_m'),
    # gamma_R = -22.2 x^2 + 0.02 x + 0.68 < 0 for C_b B / L = 1 * 100 / 10 = 10
    ('derived-out-of-range', edited(edited(edited(MODEL_TEXT, 'length_m: 126.1', 'length_m: 10.0'),
                                           'breadth_m: 22.7', 'breadth_m: 100.0'),
                                    'deck_length_m: 113.0', 'deck_length_m: 10.0'),
     'rudder.flow_straightening_gamma_r'),
    ('not-a-mapping', '- ship\n- hull\n', '(top level)'),
    ('section-not-a-mapping', 'ship: 3\n', 'ship'),
    ('invalid-yaml', edited(MODEL_TEXT, '\nship:', '\nship: ['), '(file)'),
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
    ('inf', edited(SCENARIO_TEXT, 'rate_t_s: 8.0', 'rate_t_s: .inf'), 'ingress.0.rate_t_s'),
    ('nan-timeline', timeline('{time_s: 1.0, rudder_deg: .nan}'), 'timeline.0.rudder_deg'),
    ('out-of-range', edited(SCENARIO_TEXT, 'drift_deg: 4.8 ', 'drift_deg: 90.0 '),
     'initial.drift_deg'),
    ('out-of-range-end', edited(SCENARIO_TEXT, 't_end_s: 60.0', 't_end_s: -1.0'), 't_end_s'),
    ('end-beyond-maximum', edited(SCENARIO_TEXT, 't_end_s: 60.0', 't_end_s: 100000.0'),
     't_end_s'),
    ('bad-choice', SCENARIO_TEXT + 'model:\n  options:\n    gz_curve: cubic\n',
     'model.options.gz_curve'),
    ('missing-initial', edited(SCENARIO_TEXT, 'initial:\n' + _INITIAL, ''), 'initial'),
    ('missing-speed', edited(SCENARIO_TEXT, '  speed_kn: 18.0\n', ''), 'initial.speed_kn'),
    ('missing-time', timeline('{rudder_deg: 10.0}'), 'timeline.0.time_s'),
    ('missing-rate', edited(SCENARIO_TEXT, '  - rate_t_s: 8.0\n    start_s: 0.0\n',
                            '  - start_s: 0.0\n'), 'ingress.0.rate_t_s'),
    ('duplicate-top-key', SCENARIO_TEXT + 't_end_s: 30.0\n', 't_end_s'),
    ('duplicate-initial-key', edited(SCENARIO_TEXT, '  water_t: 200.0\n',
                                     '  water_t: 200.0\n  water_t: 100.0\n'),
     'initial.water_t'),
    ('duplicate-entry-key', timeline('{time_s: 1.0}', '{time_s: 2.0, time_s: 3.0}'),
     'timeline.1.time_s'),
    ('number-label', timeline('{time_s: 1.0, label: 5}'), 'timeline.0.label'),
    ('date-label', timeline('{time_s: 1.0, label: 2024-01-01}'), 'timeline.0.label'),
    ('list-description', edited(SCENARIO_TEXT, 'description: "Run 2: base case"',
                                'description: [Run 2]'), 'description'),
    ('number-name', edited(SCENARIO_TEXT, 'name: run02', 'name: 2'), 'name'),
    ('path-name', edited(SCENARIO_TEXT, 'name: run02', 'name: ../..'), 'name'),
    ('absolute-name', edited(SCENARIO_TEXT, 'name: run02', 'name: /tmp/x'), 'name'),
    ('long-name', edited(SCENARIO_TEXT, 'name: run02', 'name: ' + 'a' * 256), 'name'),
    ('long-label', timeline('{time_s: 1.0, label: ' + 'x' * 300 + '}'), 'timeline.0.label'),
    ('non-string-note', edited(SCENARIO_TEXT, '  - "MODEL.md §6.1', '  - 3\n  - "MODEL.md §6.1'),
     'sources.1'),
    ('heel-at-stop', edited(edited(SCENARIO_TEXT, '  water_t: 200.0\n',
                                   '  water_t: 200.0\n  heel_deg: -20.0\n'),
                            'stop_heel_deg: 50.0', 'stop_heel_deg: 20.0'), 'initial.heel_deg'),
    ('rudder-beyond-limit', edited(SCENARIO_TEXT, '  water_t: 200.0\n',
                                   '  water_t: 200.0\n  rudder_deg: 40.0\n'),
     'initial.rudder_deg'),
    ('entry-after-end', timeline('{time_s: 10.0}', '{time_s: 61.0, rudder_deg: 5.0}'),
     'timeline.1.time_s'),
    ('phases-out-of-order', edited(SCENARIO_TEXT, '    stop_speed_fraction: 0.9 ',
                                   '    stop_speed_fraction: 0.9\n  - {rate_t_s: 2.0, '
                                   'start_s: 10.0}\n  - {rate_t_s: 1.0, start_s: 5.0}\n#'),
     'ingress.2.start_s'),
    ('phase-after-end', edited(SCENARIO_TEXT, '    start_s: 0.0\n', '    start_s: 70.0\n'),
     'ingress.0.start_s'),
    ('too-many-entries', timeline(*[f'{{time_s: {i * 0.05:.2f}}}' for i in range(1001)]),
     'timeline'),
    ('too-many-phases', edited(SCENARIO_TEXT, 'ingress:\n', 'ingress:\n'
                               + '  - {rate_t_s: 1.0}\n' * 100), 'ingress'),
    ('integer-beyond-float', edited(SCENARIO_TEXT, 't_end_s: 60.0', 't_end_s: 1' + '0' * 400),
     't_end_s'),
    ('overflow-on-conversion', edited(SCENARIO_TEXT, 'water_t: 200.0', 'water_t: 1.0e+308'),
     'initial.water_t'),
    ('anchor', edited(SCENARIO_TEXT, 'water_t: 200.0', 'water_t: &w 200.0'), 'initial.water_t'),
    ('python-tag', edited(SCENARIO_TEXT, 'water_t: 200.0',
                          'water_t: !!python/object/apply:os.getpid []'), 'initial.water_t'),
    ('invalid-yaml', edited(SCENARIO_TEXT, 'initial:', 'initial: {'), '(file)'),
]


def check_error(error, source, key):
    """Assert that a ConfigError names the source and the dotted key."""
    message = str(error)
    assert str(source) in message
    assert key in message
    assert error.key == key
    assert error.source == str(source)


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


def test_cases_are_valid_before_the_mistake(tmp_path):
    """The texts the cases edit load: each case fails by its own mistake only."""
    for name, text in (('model', MODEL_TEXT), ('run02', SCENARIO_TEXT),
                       ('accident', ACCIDENT_TEXT)):
        path = tmp_path / f'{name}.yaml'
        path.write_text(text)
        if name == 'model':
            load_model_config(path)
        else:
            load_scenario(str(path))
    path = tmp_path / 'edge.yaml'
    path.write_text(timeline(*[f'{{time_s: {i * 0.06:.2f}}}' for i in range(1000)]))
    assert len(load_scenario(str(path)).timeline) == 1000


def test_missing_model_file(tmp_path):
    """A model file that does not exist raises ConfigError naming it."""
    path = tmp_path / 'no_such_model.yaml'
    with pytest.raises(ConfigError) as info:
        load_model_config(path)
    check_error(info.value, path, '(file)')


def test_missing_scenario_file_lists_the_scenarios(tmp_path):
    """A scenario that is neither a file nor packaged raises ConfigError listing the names."""
    for given in (str(tmp_path / 'no_such_scenario.yaml'), 'run99'):
        with pytest.raises(ConfigError) as info:
            load_scenario(given)
        check_error(info.value, given, '(file)')
        assert ', '.join(scenario_names()) in str(info.value)


def test_bad_model_file_under_a_scenario(tmp_path):
    """A bad model file given to load_scenario is reported against the model file."""
    path = tmp_path / 'herald.yaml'
    path.write_text(edited(MODEL_TEXT, 'gm_m: 1.7', 'gm_m: .inf'))
    with pytest.raises(ConfigError) as info:
        load_scenario('run02', model_file=path)
    check_error(info.value, path, 'ship.gm_m')


def test_ranges_are_per_key():
    """Each key has its own range: 15 deg/s is a legal roll rate, not a legal yaw rate."""
    assert load_scenario('run02', overrides=['initial.roll_rate_deg_s=15']).initial \
        .roll_rate_rad_s == pytest.approx(math.radians(15.0))
    with pytest.raises(ConfigError) as info:
        load_scenario('run02', overrides=['initial.yaw_rate_deg_s=15'])
    assert info.value.key == 'initial.yaw_rate_deg_s'


# ------------------------------------------------------------------------- --set

def set_error(scenario, *overrides):
    """Return the ConfigError of loading ``scenario`` with ``overrides``."""
    with pytest.raises(ConfigError) as info:
        load_scenario(scenario, overrides=list(overrides))
    return info.value


@pytest.mark.parametrize('override, key', [
    ('options.heel_coupling=quadratic', 'model.options.heel_coupling'),
    ('initial.water_t=.nan', 'initial.water_t'),
    ('t_end_s=1' + '0' * 400, 't_end_s'),
    ('ingress.0.rate_t_s=-1', 'ingress.0.rate_t_s'),
    ('timeline=[{time_s: 1.0, label: 7}]', 'timeline.0.label'),
    ('name=../..', 'name'),
    ('name=' + 'x' * 300, 'name'),
    ('description=[1]', 'description'),
    ('initial={speed_kn: 18.0, heel_deg: 50.0}', 'initial.heel_deg'),
    ('ship.unknown_m=1', 'model.ship.unknown_m'),
])
def test_set_errors_name_the_override(override, key):
    """A bad --set value names ``--set KEY`` as its source and the dotted key."""
    error = set_error('run02', override)
    given = override.partition('=')[0]
    check_error(error, f'--set {given}', key)
    assert 'run02.yaml' not in str(error)


def test_set_addresses_list_entries():
    """``ingress.1.rate_t_s`` and ``timeline.3.time_s`` set one entry of a list."""
    base = load_scenario('accident1987')
    changed = load_scenario('accident1987', overrides=[
        'ingress.1.rate_t_s=6', 'timeline.3.time_s=110', 'timeline.0.label=start'])
    assert changed.ingress[1].rate_kg_s == 6000.0
    assert changed.ingress[0] == base.ingress[0]
    helm = [c for c in changed.timeline if c.rudder_rad is not None]
    assert [c.time_s for c in helm] == [110.0]
    assert helm[0].rudder_rad == base.timeline[3].rudder_rad
    assert changed.timeline[0].label == 'start'
    assert base.timeline[0].label != 'start'


def test_set_entry_is_validated_like_the_file():
    """An entry set by --set is range- and cross-checked; an error names --set KEY."""
    check_error(set_error('accident1987', 'timeline.3.time_s=400'),
                '--set timeline.3.time_s', 'timeline.3.time_s')
    check_error(set_error('accident1987', 'timeline.3.rudder_deg=90'),
                '--set timeline.3.rudder_deg', 'timeline.3.rudder_deg')
    check_error(set_error('accident1987', 'ingress.1.start_s=10'),
                '--set ingress.1.start_s', 'ingress.1.start_s')


@pytest.mark.parametrize('override', ['ingress.2.rate_t_s=1', 'timeline.4.time_s=1',
                                      'timeline.99999.time_s=1'])
def test_set_index_out_of_range(override):
    """An index beyond the list is a clear error naming --set KEY (no entry is added)."""
    given = override.partition('=')[0]
    check_error(set_error('accident1987', override), f'--set {given}', given)


@pytest.mark.parametrize('override, key', [
    ('initial.0.speed_kn=1', 'initial.0.speed_kn'),     # a mapping, not a list
    ('t_end_s.x=1', 't_end_s.x'),                        # a number, not a mapping
    ('timeline.-1.time_s=1', 'timeline.-1.time_s'),      # not an index
    ('0.x=1', '0.x'),
])
def test_set_path_must_fit_the_data(override, key):
    """A key that does not fit the scenario's structure names --set KEY."""
    error = set_error('accident1987', override)
    assert error.source == f'--set {override.partition("=")[0]}'
    assert error.key == key


def test_set_without_equals_names_set():
    """A malformed override names ``--set`` and what was given."""
    error = set_error('run02', 'gz_curve')
    assert error.source == '--set'
    assert error.key == 'gz_curve'


def test_cross_check_blames_the_override(tmp_path):
    """An inconsistency between a file value and a --set value names the --set key."""
    # run01 starts at heel -1 deg: a stop angle of 1 deg is at that heel.
    check_error(set_error('run01', 'stop_heel_deg=1'), '--set stop_heel_deg', 'stop_heel_deg')
    check_error(set_error('run02', 't_end_s=10', 'timeline=[{time_s: 5}, {time_s: 20}]'),
                '--set timeline', 'timeline.1.time_s')
    path = tmp_path / 'helm.yaml'
    path.write_text(edited(SCENARIO_TEXT, '  water_t: 200.0\n',
                           '  water_t: 200.0\n  rudder_deg: 12.0\n'))
    check_error(set_error(str(path), 'rudder.max_angle_deg=10'),
                '--set rudder.max_angle_deg', 'model.rudder.max_angle_deg')


def test_later_override_wins_and_is_named():
    """Of two overrides of one key the later applies, and errors name it."""
    scenario = load_scenario('run02', overrides=['t_end_s=30', 't_end_s=40'])
    assert scenario.t_end_s == 40.0
    error = set_error('run02', 'timeline=[{time_s: 1}]', 'timeline.0.time_s=5',
                      'timeline=[{time_s: 100}]')
    check_error(error, '--set timeline', 'timeline.0.time_s')


# --------------------------------------------------------------- derived values

def derived_by_hand(length, breadth, draught, cb, kg, freeboard):
    """Return A_R, a_H, gamma_R, z_R, G_g by MODEL.md §3.4 and §3.6."""
    fullness = cb * breadth / length
    return (length * draught / 56.5, 0.627 * cb - 0.153,
            -22.2 * fullness ** 2 + 0.02 * fullness + 0.68, kg - draught / 2, -freeboard)


def derived_of(config):
    """Return A_R, a_H, gamma_R, z_R, G_g of a loaded config."""
    rudder = config.rudder
    return (rudder.area_m2, rudder.hull_interaction_a_h, rudder.flow_straightening_gamma_r,
            rudder.z_r_m, config.options.g_g_m)


def test_derived_particulars_of_the_reference():
    """The packaged model derives A_R, a_H, gamma_R, z_R and G_g from the ship."""
    config = load_model_config()
    expected = derived_by_hand(126.1, 22.7, 5.7, 0.525, 9.73, 1.11)
    assert derived_of(config) == pytest.approx(expected, rel=1e-15)
    # MODEL.md §3.4 prints them rounded: 12.7 m2, 0.176, 0.48, 6.88 m.
    assert derived_of(config) == pytest.approx((12.7, 0.176, 0.48, 6.88, -1.11), abs=0.05)


@pytest.mark.parametrize('override, ship', [
    ('ship.kg_m=10', {'kg': 10.0}),
    ('ship.draught_m=6', {'draught': 6.0}),
    ('ship.block_coefficient=0.6', {'cb': 0.6}),
    ('ship.breadth_m=24', {'breadth': 24.0}),
    ('ship.length_m=140', {'length': 140.0}),
    ('ship.deck_freeboard_m=1.5', {'freeboard': 1.5}),
])
def test_set_ship_moves_the_derived_particulars(override, ship):
    """--set of a ship particular moves every derived value that depends on it."""
    values = {'length': 126.1, 'breadth': 22.7, 'draught': 5.7, 'cb': 0.525, 'kg': 9.73,
              'freeboard': 1.11}
    values.update(ship)
    config = load_scenario('run02', overrides=[override]).config
    assert derived_of(config) == pytest.approx(derived_by_hand(**values), rel=1e-15)


def test_a_number_overrides_the_rule(tmp_path):
    """A number given for a derived key is kept when the ship changes (file and --set)."""
    config = load_scenario('run02', overrides=['rudder.z_r_m=7', 'ship.kg_m=10']).config
    assert config.rudder.z_r_m == 7.0
    path = tmp_path / 'model.yaml'
    path.write_text(edited(MODEL_TEXT, 'area_m2: null', 'area_m2: 12.72'))
    config = load_scenario('run02', model_file=path, overrides=['ship.draught_m=6']).config
    assert config.rudder.area_m2 == 12.72
    assert config.rudder.z_r_m == pytest.approx(9.73 - 3.0, rel=1e-15)


def test_scenario_model_section_moves_derived(tmp_path):
    """A scenario's model section changing KG moves z_R, as --set does."""
    path = tmp_path / 'kg.yaml'
    path.write_text(SCENARIO_TEXT + 'model:\n  ship:\n    kg_m: 10.5\n')
    assert load_scenario(str(path)).config.rudder.z_r_m == pytest.approx(10.5 - 2.85)


@pytest.mark.parametrize('name', scenario_names())
def test_loaded_configs_hold_plain_numbers(name):
    """After loading, no field of the ModelConfig is None: the model sees numbers."""
    config = load_scenario(name).config
    for section in dataclasses.fields(config):
        part = getattr(config, section.name)
        for f in dataclasses.fields(part):
            value = getattr(part, f.name)
            assert value is not None, (section.name, f.name)
            if isinstance(value, float):
                assert math.isfinite(value)


def test_shipped_model_file_is_the_defaults():
    """config/herald.yaml loads to ModelConfig() (derived values computed), every key set."""
    assert load_model_config(REPO / 'config' / 'herald.yaml') == resolve_derived(ModelConfig())
    data = yaml.safe_load(MODEL_TEXT)
    defaults = ModelConfig()
    assert set(data) == {f.name for f in dataclasses.fields(defaults)}
    for section in data:
        fields = dataclasses.fields(getattr(defaults, section))
        assert set(data[section]) == {edge_key(f.name)[0] for f in fields}, section
        for f in fields:   # derived values are null in the file (so that they follow the ship)
            if getattr(getattr(defaults, section), f.name) is None:
                assert data[section][edge_key(f.name)[0]] is None, f.name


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


CLI_CASES = ['unknown-key', 'nan', 'bad-choice', 'missing-initial', 'invalid-yaml',
             'duplicate-top-key', 'integer-beyond-float']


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
    """A bad ``--set`` value names ``--set KEY`` and the key; a malformed one ``--set``."""
    result = run_cli(tmp_path, 'run', 'run02', '--out', str(tmp_path / 'out'),
                     '--set', 'options.gz_curve=cubic')
    check_cli_failure(result, '--set options.gz_curve', 'model.options.gz_curve')
    assert 'run02.yaml' not in result.stderr
    result = run_cli(tmp_path, 'run', 'run02', '--out', str(tmp_path / 'out'),
                     '--set', 'gz_curve')
    check_cli_failure(result, '--set', 'gz_curve')


@pytest.mark.parametrize('case', ['nan', 'duplicate-key', 'not-a-mapping'])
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
