"""
The field metadata is complete and consistent, and the file keys derive from it.

Every field of the configuration dataclasses carries a FieldSpec: a doc, and for a
number its unit and an inclusive SI range holding its default; for a choice its
set (defined once).  Units agree with the unit-suffix rule of the file keys.  The
``describe`` listing covers every key of the shipped files, in file units, and the
ranges are enforced at their bounds for every number key.
"""

import dataclasses
import math
from pathlib import Path

from herald_sim.config import (
    CHOICES, ConfigError, describe, edge_key, format_keys, load_scenario)
from herald_sim.config.schema import file_fields
from herald_sim.model import particulars
from herald_sim.model.display_particulars import DisplayParticulars
from herald_sim.model.fields import CHOICE, ENTRIES, NUMBER, SECTION, spec_of, TEXT, TEXTS
from herald_sim.model.particulars import ModelConfig, ModelOptions, resolve_derived
from herald_sim.model.simulation import Command, IngressPhase, InitialState, Scenario
import pytest
import yaml

CONFIG = Path(__file__).resolve().parent.parent / 'config'
CLASSES = (particulars.ShipParticulars, particulars.HullDerivatives,
           particulars.RudderParticulars, ModelOptions, DisplayParticulars, ModelConfig,
           InitialState, IngressPhase, Command, Scenario)


def all_fields():
    """Yield (class, field, spec) of every configuration field."""
    for cls in CLASSES:
        for f in dataclasses.fields(cls):
            yield cls, f, spec_of(f)


@pytest.mark.parametrize('cls, f, spec', list(all_fields()),
                         ids=[f'{c.__name__}.{f.name}' for c, f, _ in all_fields()])
def test_every_field_is_described(cls, f, spec):
    """A doc for every field; unit, finite range holding the default for every number."""
    assert spec.doc and len(spec.doc) < 200
    default = f.default
    if spec.kind == NUMBER:
        assert spec.unit
        assert math.isfinite(spec.low) and math.isfinite(spec.high) and spec.low < spec.high
        if isinstance(default, float):
            assert spec.low <= default <= spec.high
        else:
            assert default is None or default is dataclasses.MISSING
            assert default is not None or spec.optional
        assert (spec.rule is None) == (spec.formula == '')
    if spec.kind == CHOICE:
        assert default in spec.choices
    if spec.kind in (TEXT, TEXTS):
        assert spec.max_length > 0
    if spec.kind in (ENTRIES, TEXTS):
        assert spec.max_items > 0
    if spec.kind in (SECTION, ENTRIES):
        assert spec.item in CLASSES


def test_units_agree_with_the_file_key_rule():
    """A field in rad, kg, m/s, rad/s or kg/s is named so, and its file key says deg, t ..."""
    table = {ff.name: ff for cls in CLASSES for ff in file_fields(cls).fields}
    assert table['heel_rad'].key == 'heel_deg' and table['heel_rad'].unit == 'deg'
    assert table['mass_kg'].key == 'mass_t' and table['mass_kg'].factor == 1000.0
    assert table['rate_kg_s'].key == 'rate_t_s'
    assert table['speed_m_s'].key == 'speed_kn'
    assert table['max_rate_rad_s'].key == 'max_rate_deg_s'
    assert table['max_rate_rad_s'].factor == pytest.approx(math.pi / 180.0, rel=1e-15)
    for name, ff in table.items():
        if ff.spec.kind == NUMBER:
            assert edge_key(name)[0] == ff.key
            assert (ff.factor == 1.0) == (ff.unit == ff.spec.unit), name


def test_choices_are_defined_once():
    """CHOICES is the metadata; the module tuples are the same objects; typos raise."""
    assert CHOICES == {'water_formula': particulars.WATER_FORMULAS,
                       'gz_curve': particulars.GZ_CURVES,
                       'turning_force': particulars.TURNING_FORCES,
                       'heel_coupling': particulars.HEEL_COUPLINGS,
                       'resistance_speed': particulars.SPEED_MEASURES,
                       'ingress_latch_speed': particulars.SPEED_MEASURES}
    for name in CHOICES:
        with pytest.raises(ValueError, match=name):
            ModelOptions(**{name: 'no-such-choice'})


def test_derived_fields_are_the_documented_ones():
    """Exactly A_R, a_H, gamma_R, z_R and G_g are derived; the default config has None."""
    derived = {(cls.__name__, f.name) for cls, f, spec in all_fields() if spec.rule}
    assert derived == {('RudderParticulars', 'area_m2'),
                       ('RudderParticulars', 'hull_interaction_a_h'),
                       ('RudderParticulars', 'flow_straightening_gamma_r'),
                       ('RudderParticulars', 'z_r_m'), ('ModelOptions', 'g_g_m')}
    resolved = resolve_derived(ModelConfig())
    assert resolved.rudder.area_m2 == pytest.approx(12.7216, abs=1e-4)
    assert resolve_derived(resolved) is resolved


def listed_keys(rows):
    """Return the set of keys of describe() rows."""
    return {key for row in rows for key in row.key.split(', ')}


def file_keys(data, prefix=''):
    """Return the dotted keys of the values of a loaded YAML file, list indices as N."""
    keys = set()
    for key, value in data.items():
        if isinstance(value, dict):
            keys |= file_keys(value, f'{prefix}{key}.')
            continue
        keys.add(prefix + key)
        if isinstance(value, list) and value and isinstance(value[0], dict):
            for item in value:
                keys |= file_keys(item, f'{prefix}{key}.N.')
    return keys


def test_describe_covers_the_shipped_files():
    """Every key of herald.yaml and of every scenario file is listed, nothing else is."""
    model_rows = describe(ModelConfig)
    model_keys = file_keys(yaml.safe_load((CONFIG / 'herald.yaml').read_text()))
    assert listed_keys(model_rows) == model_keys
    scenario_keys = set()
    for path in (CONFIG / 'scenarios').glob('*.yaml'):
        scenario_keys |= file_keys(yaml.safe_load(path.read_text()))
    listed = listed_keys(describe())
    assert scenario_keys <= listed
    assert {f'model.{k}' for k in listed_keys(model_rows)} <= listed
    assert len(format_keys(describe()).splitlines()) == len(describe())


def test_describe_is_in_file_units():
    """Ranges and defaults are listed in file units (deg, t, kn), each key its own."""
    rows = {row.key: row for row in describe()}
    assert rows['model.rudder.max_angle_deg'].high == pytest.approx(45.0)
    assert rows['model.rudder.max_angle_deg'].default == '35'
    assert rows['initial.speed_kn'].unit == 'kn'
    assert rows['initial.speed_kn'].high == pytest.approx(30.0)
    assert rows['ingress.N.rate_t_s'].high == pytest.approx(100.0)
    assert rows['t_end_s'].high == 3600.0
    assert rows['initial.yaw_rate_deg_s'].high != rows['initial.roll_rate_deg_s'].high
    assert rows['model.rudder.z_r_m'].default.startswith('null')


def number_keys():
    """Return (file key, low, high) of every number key a scenario can set."""
    keys = []
    for row in describe():
        if row.low is not None and '.N.' not in row.key:
            keys.append((row.key, row.low, row.high))
    return keys


@pytest.mark.parametrize('key, low, high', number_keys(), ids=[k for k, _, _ in number_keys()])
def test_ranges_are_enforced_beyond_the_bounds(key, low, high):
    """Just beyond either bound of a key is rejected, naming that key."""
    for beyond in (low - max(abs(low), 1.0) * 1e-6, high + max(abs(high), 1.0) * 1e-6):
        text = f'{beyond:.12e}'
        assert isinstance(yaml.safe_load(text), float)   # YAML 1.1 reads 1e-06 as a string
        with pytest.raises(ConfigError) as info:
            load_scenario('run02', overrides=[f'{key}={text}'])
        assert info.value.key == key


@pytest.mark.parametrize('override', ['initial.heel_deg=45', 'initial.heel_deg=-45',
                                      't_end_s=3600', 'initial.water_t=2000',
                                      'rudder.max_angle_deg=45', 'throttle=-1',
                                      'ship.trim_by_head_m=0', 'stop_heel_deg=80'])
def test_bounds_are_inclusive(override):
    """A value on a bound is accepted."""
    load_scenario('run02', overrides=[override])
