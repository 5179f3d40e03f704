"""
Load and validate the model file (``herald.yaml``) and scenario files.

Files use the paper's units, named by suffix; the loader converts them to the model's
SI fields by one rule (``_t`` -> ``_kg``, ``_t_s`` -> ``_kg_s``, ``_kn`` -> ``_m_s``,
``_deg`` -> ``_rad``, ``_deg_s`` -> ``_rad_s``).  Every key is checked: an unknown
key, a wrong type, a non-finite or out-of-range value raises ``ConfigError`` naming
the file, the key and what was expected.
"""

import dataclasses
import math
from pathlib import Path
from typing import Any, Dict, Iterable, Optional, Tuple

from herald_sim.model.particulars import (
    GZ_CURVES, HEEL_COUPLINGS, HullDerivatives, ModelConfig, ModelOptions, RudderParticulars,
    ShipParticulars, SPEED_MEASURES, TURNING_FORCES, WATER_FORMULAS)
from herald_sim.model.simulation import Command, IngressPhase, InitialState, Scenario
from herald_sim.model.units import KNOT_M_S, TONNE_KG
from herald_sim.resources import config_dir, scenario_path
import yaml

# Edge suffix -> (SI suffix, factor edge -> SI); longest suffix first.
UNIT_SUFFIXES = (
    ('_deg_s', '_rad_s', math.pi / 180.0),
    ('_t_s', '_kg_s', TONNE_KG),
    ('_deg', '_rad', math.pi / 180.0),
    ('_kn', '_m_s', KNOT_M_S),
    ('_t', '_kg', TONNE_KG),
)

SECTIONS = {'ship': ShipParticulars, 'hull': HullDerivatives, 'rudder': RudderParticulars,
            'options': ModelOptions}
CHOICES = {'water_formula': WATER_FORMULAS, 'gz_curve': GZ_CURVES,
           'turning_force': TURNING_FORCES, 'heel_coupling': HEEL_COUPLINGS,
           'resistance_speed': SPEED_MEASURES, 'ingress_latch_speed': SPEED_MEASURES}

OPTIONAL_NUMBERS = ('g_g_m',)
"""Fields whose value may be null in a file (a derived default)."""
POSITIVE = (1e-9, math.inf)
ANY = (-math.inf, math.inf)
# Allowed ranges in file units; keys not listed must be positive.
RANGES = {
    'g_g_m': (-10.0, 10.0), 'trim_by_head_m': (-5.0, 5.0), 'x_a_m': (-30.0, 30.0),
    'heel_cap_deg': (0.0, 60.0), 'ingress_momentum_drag': (0.0, 2.0),
    'hh_over_de': (0.0, 3.0), 'roll_damping_ratio': (0.0, 2.0),
    'max_angle_deg': (0.0, 45.0), 'max_rate_deg_s': (0.1, 30.0),
    'x_h_over_length': (-1.0, 1.0), 'x_r_over_length': (-1.0, 1.0),
    'l_r_over_length': (-3.0, 3.0), 'flow_straightening_gamma_r': (0.0, 2.0),
    'thrust_deduction_t_r': (0.0, 1.0), 'hull_interaction_a_h': (0.0, 1.0),
    'z_r_m': ANY, 'block_coefficient': (0.3, 1.0), 'mx_over_m': (0.0, 1.0),
    'my_over_m': (0.0, 2.0), 'jzz_over_izz': (0.0, 2.0),
    # hull derivatives are signed
    **{name: (-10.0, 10.0) for name in HullDerivatives.__dataclass_fields__},
    'shallow_water_factor': (0.5, 3.0),
    # scenario
    'speed_kn': (0.0, 30.0), 'drift_deg': (-45.0, 45.0), 'heel_deg': (-45.0, 45.0),
    'roll_rate_deg_s': (-20.0, 20.0), 'yaw_rate_deg_s': (-10.0, 10.0),
    'heading_deg': (-360.0, 360.0), 'north_m': ANY, 'east_m': ANY, 'water_t': (0.0, 2000.0),
    'rudder_deg': (-45.0, 45.0), 'rate_t_s': (0.0, 100.0), 'start_s': (0.0, 1e5),
    'duration_s': (0.0, 1e5), 'stop_speed_fraction': (0.0, 1.0), 'throttle': (-1.0, 1.0),
    't_end_s': (0.0, 1e5), 'stop_heel_deg': (1.0, 80.0), 'time_s': (0.0, 1e5),
}


class ConfigError(ValueError):
    """A configuration file is malformed; the message names the file and the key."""

    def __init__(self, source: str, key: str, problem: str) -> None:
        super().__init__(f'{source}: {key}: {problem}')
        self.source, self.key, self.problem = source, key, problem


def edge_key(si_name: str) -> Tuple[str, float]:
    """Return the file key of an SI field name and the file-to-SI factor."""
    for edge, si, factor in UNIT_SUFFIXES:
        if si_name.endswith(si):
            return si_name[: -len(si)] + edge, factor
    return si_name, 1.0


def _number(source: str, key: str, value: Any, short: str,
            optional: bool = False) -> Optional[float]:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(source, key, f'expected a number, got {value!r}')
    value = float(value)
    low, high = RANGES.get(short, POSITIVE)
    if not math.isfinite(value) or not low <= value <= high:
        raise ConfigError(source, key, f'expected a finite number in [{low}, {high}], '
                                       f'got {value!r}')
    return value


def _mapping(source: str, key: str, value: Any) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(source, key, f'expected a mapping, got {value!r}')
    return value


def _check_keys(source: str, prefix: str, data: dict, allowed: Iterable[str]) -> None:
    allowed = sorted(allowed)
    for key in data:
        if key not in allowed:
            raise ConfigError(source, f'{prefix}{key}', f'unknown key; expected one of {allowed}')


def _dataclass_from(source: str, prefix: str, cls, data: dict, base=None):
    """Build a dataclass (or update ``base``) from file keys, converting units."""
    fields = {}
    for f in dataclasses.fields(cls):
        fields[edge_key(f.name)[0]] = f
    _check_keys(source, prefix, data, fields)
    values = {}
    for key, raw in data.items():
        f = fields[key]
        name = f'{prefix}{key}'
        default = getattr(base, f.name) if base is not None else f.default
        if f.name in OPTIONAL_NUMBERS:
            value = _number(source, name, raw, key, optional=True)
            values[f.name] = None if value is None else value * edge_key(f.name)[1]
        elif isinstance(default, bool):
            if not isinstance(raw, bool):
                raise ConfigError(source, name, f'expected true or false, got {raw!r}')
            values[f.name] = raw
        elif isinstance(default, str):
            allowed = CHOICES.get(key, ())
            if raw not in allowed:
                raise ConfigError(source, name, f'expected one of {list(allowed)}, got {raw!r}')
            values[f.name] = raw
        else:
            values[f.name] = _number(source, name, raw, key) * edge_key(f.name)[1]
    if base is not None:
        return dataclasses.replace(base, **values)
    return cls(**values)


def _read_yaml(path: Path) -> Any:
    try:
        with open(path, encoding='utf-8') as stream:
            return yaml.safe_load(stream)
    except OSError as error:
        raise ConfigError(str(path), '(file)', f'cannot read: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise ConfigError(str(path), '(file)', f'invalid YAML: {error}') from None


def model_config_from_dict(source: str, data: dict, base: ModelConfig = ModelConfig(),
                           prefix: str = '') -> ModelConfig:
    """Apply sections ship/hull/rudder/options of ``data`` on top of ``base``."""
    data = _mapping(source, prefix or '(top level)', data)
    _check_keys(source, prefix, data, SECTIONS)
    parts = {}
    for section, cls in SECTIONS.items():
        sub = _mapping(source, f'{prefix}{section}', data.get(section))
        parts[section] = _dataclass_from(source, f'{prefix}{section}.', cls, sub,
                                         getattr(base, section))
    try:
        return ModelConfig(**parts)
    except ValueError as error:
        raise ConfigError(source, f'{prefix}options', str(error)) from None


def load_model_config(path: Optional[Path] = None) -> ModelConfig:
    """Load ``herald.yaml`` (ROS parameters layout: ``/**: ros__parameters: {...}``)."""
    path = Path(path) if path is not None else config_dir() / 'herald.yaml'
    source = str(path)
    data = _mapping(source, '(top level)', _read_yaml(path))
    _check_keys(source, '', data, ['/**'])
    node = _mapping(source, '/**', _required(source, '/**', data, '/**'))
    _check_keys(source, '/**.', node, ['ros__parameters'])
    params = _mapping(source, '/**.ros__parameters',
                      _required(source, '/**.ros__parameters', node, 'ros__parameters'))
    return model_config_from_dict(source, params, prefix='')


def _required(source: str, key: str, data: dict, name: str) -> Any:
    if name not in data:
        raise ConfigError(source, key, 'missing')
    return data[name]


SCENARIO_KEYS = ('name', 'description', 'sources', 'notes', 't_end_s', 'stop_heel_deg',
                 'freeze_turning', 'track_current', 'throttle', 'initial', 'ingress',
                 'model', 'timeline')


def scenario_from_dict(source: str, data: Any, base: ModelConfig) -> Scenario:
    """Validate a scenario mapping and build the Scenario (model overrides on ``base``)."""
    data = _mapping(source, '(top level)', data)
    _check_keys(source, '', data, SCENARIO_KEYS)
    for key in ('name', 'description'):
        if not isinstance(data.get(key, ''), str):
            raise ConfigError(source, key, f'expected a string, got {data[key]!r}')
    for key in ('sources', 'notes'):
        items = data.get(key, [])
        if not isinstance(items, list) or not all(isinstance(i, str) for i in items):
            raise ConfigError(source, key, 'expected a list of strings')
    for key in ('freeze_turning', 'track_current'):
        if not isinstance(data.get(key, False), bool):
            raise ConfigError(source, key, f'expected true or false, got {data[key]!r}')
    if 'initial' not in data:
        raise ConfigError(source, 'initial', 'missing; expected at least speed_kn')
    initial = _dataclass_from(source, 'initial.', InitialState,
                              _mapping(source, 'initial', data['initial']),
                              InitialState(0.0))
    ingress = data.get('ingress', [])
    if not isinstance(ingress, list):
        raise ConfigError(source, 'ingress', 'expected a list of phases')
    phases = []
    for i, raw in enumerate(ingress):
        prefix = f'ingress[{i}].'
        raw = _mapping(source, prefix[:-1], raw)
        _check_keys(source, prefix, raw, ('rate_t_s', 'start_s', 'duration_s',
                                          'stop_speed_fraction'))
        if 'rate_t_s' not in raw:
            raise ConfigError(source, prefix + 'rate_t_s', 'missing')
        phases.append(IngressPhase(
            _number(source, prefix + 'rate_t_s', raw['rate_t_s'], 'rate_t_s') * TONNE_KG,
            _number(source, prefix + 'start_s', raw.get('start_s', 0.0), 'start_s'),
            _number(source, prefix + 'duration_s', raw.get('duration_s'), 'duration_s', True),
            _number(source, prefix + 'stop_speed_fraction', raw.get('stop_speed_fraction', 0.9),
                    'stop_speed_fraction', True)))
    timeline = []
    for i, raw in enumerate(_list(source, 'timeline', data.get('timeline', []))):
        prefix = f'timeline[{i}].'
        raw = _mapping(source, prefix[:-1], raw)
        _check_keys(source, prefix, raw, ('time_s', 'rudder_deg', 'throttle', 'label'))
        if 'time_s' not in raw:
            raise ConfigError(source, prefix + 'time_s', 'missing')
        rudder = _number(source, prefix + 'rudder_deg', raw.get('rudder_deg'), 'rudder_deg', True)
        timeline.append(Command(
            _number(source, prefix + 'time_s', raw['time_s'], 'time_s'),
            None if rudder is None else math.radians(rudder),
            _number(source, prefix + 'throttle', raw.get('throttle'), 'throttle', True),
            str(raw.get('label', ''))))
    config = model_config_from_dict(source, data.get('model', {}), base, prefix='model.')
    return Scenario(
        name=str(data.get('name', Path(source).stem)),
        config=config, initial=initial, ingress=tuple(phases),
        throttle=_number(source, 'throttle', data.get('throttle'), 'throttle', True),
        t_end_s=_number(source, 't_end_s', data.get('t_end_s', 60.0), 't_end_s'),
        stop_heel_rad=math.radians(_number(source, 'stop_heel_deg',
                                           data.get('stop_heel_deg', 50.0), 'stop_heel_deg')),
        freeze_turning=data.get('freeze_turning', False),
        track_current=data.get('track_current', False),
        timeline=tuple(sorted(timeline, key=lambda c: c.time_s)),
        description=data.get('description', ''),
        notes=tuple(data.get('sources', [])) + tuple(data.get('notes', [])))


def _list(source: str, key: str, value: Any) -> list:
    if not isinstance(value, list):
        raise ConfigError(source, key, f'expected a list, got {value!r}')
    return value


def apply_overrides(source: str, data: dict, assignments: Iterable[str]) -> dict:
    """
    Apply ``KEY=VALUE`` overrides (``--set``) to a raw scenario mapping.

    KEY is a scenario key (``t_end_s``), ``initial.X``, or a model key
    ``ship.X`` / ``hull.X`` / ``rudder.X`` / ``options.X``; VALUE is YAML.
    """
    data = dict(_mapping(source, '(top level)', data))
    for assignment in assignments:
        key, sep, text = assignment.partition('=')
        if not sep:
            raise ConfigError('--set', assignment, 'expected KEY=VALUE')
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError('--set', key, f'value {text!r} is not valid YAML') from None
        path = key.split('.')
        if path[0] in SECTIONS:
            path = ['model'] + path
        node = data
        for part in path[:-1]:
            child = node.get(part)
            node[part] = dict(child) if isinstance(child, dict) else {}
            node = node[part]
        node[path[-1]] = value
    return data


def load_scenario(name_or_path: str, model_file: Optional[Path] = None,
                  overrides: Iterable[str] = ()) -> Scenario:
    """Load a scenario by name (``run02``) or path, on top of the model file."""
    try:
        path = scenario_path(name_or_path)
    except FileNotFoundError as error:
        raise ConfigError(str(name_or_path), '(file)', str(error)) from None
    base = load_model_config(model_file)
    data = apply_overrides(str(path), _read_yaml(path), overrides)
    return scenario_from_dict(str(path), data, base)


def scenario_to_dict(scenario: Scenario) -> Dict[str, Any]:
    """Return the scenario's setup in file units (for reports and bag metadata)."""
    def edge(obj) -> dict:
        out = {}
        for f in dataclasses.fields(obj):
            key, factor = edge_key(f.name)
            value = getattr(obj, f.name)
            out[key] = value / factor if isinstance(value, float) else value
        return out

    return {'name': scenario.name, 'initial': edge(scenario.initial),
            'ingress': [edge(p) for p in scenario.ingress],
            'model': {s: edge(getattr(scenario.config, s)) for s in SECTIONS}}
