"""
File keys, file units and the key listing, derived from the dataclasses' field metadata.

Files use the paper's units, named by suffix; one rule maps an SI field name to its
file key and factor (``_kg`` -> ``_t``, ``_kg_s`` -> ``_t_s``, ``_m_s`` -> ``_kn``,
``_rad`` -> ``_deg``, ``_rad_s`` -> ``_deg_s``).  A field's unit in its FieldSpec
must agree with its name; ``file_fields`` checks that once per class.
"""

from dataclasses import fields, MISSING
import math
from typing import Any, Dict, List, NamedTuple, Optional, Tuple, Type

from herald_sim.model.fields import CHOICE, ENTRIES, FieldSpec, NUMBER, SECTION, spec_of
from herald_sim.model.particulars import ModelConfig, ModelOptions
from herald_sim.model.scenario import Scenario
from herald_sim.model.units import DEGREE_RAD, KNOT_M_S, TONNE_KG

UNIT_RULES = (
    # (SI suffix, file suffix, SI unit, file unit, factor file -> SI); longest first
    ('_rad_s', '_deg_s', 'rad/s', 'deg/s', DEGREE_RAD),
    ('_kg_s', '_t_s', 'kg/s', 't/s', TONNE_KG),
    ('_rad', '_deg', 'rad', 'deg', DEGREE_RAD),
    ('_m_s', '_kn', 'm/s', 'kn', KNOT_M_S),
    ('_kg', '_t', 'kg', 't', TONNE_KG),
)


class FileField(NamedTuple):
    """One field of a dataclass as it appears in a file."""

    name: str
    """Field name (SI)."""
    key: str
    """File key written (the last of ``keys``)."""
    keys: Tuple[str, ...]
    """File keys read (several keys of a list of texts are concatenated)."""
    factor: float
    """File unit -> SI factor."""
    unit: str
    """File unit of a number."""
    spec: FieldSpec
    default: Any
    """Default value (SI), MISSING if required."""

    @property
    def low(self) -> float:
        """Lower bound in file units."""
        return self.spec.low / self.factor

    @property
    def high(self) -> float:
        """Upper bound in file units."""
        return self.spec.high / self.factor


class FieldTable(NamedTuple):
    """The file fields of a dataclass, and which field each file key belongs to."""

    fields: Tuple[FileField, ...]
    by_key: Dict[str, FileField]


def edge_key(si_name: str) -> Tuple[str, float]:
    """Return the file key of an SI field name and the file-to-SI factor."""
    for si, edge, _, _, factor in UNIT_RULES:
        if si_name.endswith(si):
            return si_name[: -len(si)] + edge, factor
    return si_name, 1.0


def _file_unit(name: str, spec: FieldSpec) -> Tuple[str, float]:
    """Return (file unit, factor) of a number, checking its unit against its name."""
    for si, _, si_unit, file_unit, factor in UNIT_RULES:
        if name.endswith(si) or spec.unit == si_unit:
            if not (name.endswith(si) and spec.unit == si_unit):
                raise TypeError(f'field {name}: unit {spec.unit!r} disagrees with its name')
            return file_unit, factor
    return spec.unit, 1.0


_TABLES: Dict[Type[Any], FieldTable] = {}


def file_fields(cls: Type[Any]) -> FieldTable:
    """Return the file fields of a dataclass declared with ``herald_sim.model.fields``."""
    known = _TABLES.get(cls)
    if known is not None:
        return known
    table = []
    for f in fields(cls):
        spec = spec_of(f)
        unit, factor = _file_unit(f.name, spec) if spec.kind == NUMBER else ('', 1.0)
        keys = spec.keys or (edge_key(f.name)[0],)
        default = (f.default if f.default is not MISSING else
                   f.default_factory() if f.default_factory is not MISSING else MISSING)
        table.append(FileField(f.name, keys[-1], keys, factor, unit, spec, default))
    result = _TABLES[cls] = FieldTable(tuple(table), {key: ff for ff in table for key in ff.keys})
    return result


CHOICES = {ff.name: ff.spec.choices for ff in file_fields(ModelOptions).fields
           if ff.spec.kind == CHOICE}
"""Option name -> its choices (defined once, in the field metadata)."""


def to_file_number(value: float, factor: float) -> float:
    """
    Return an SI value in file units: the shortest number that converts back to it.

    ``value / factor`` may be a unit in the last place off the file number it came
    from (15.0 deg, not 14.999999999999998); its neighbours are tried, so that a
    setup reads as the file did and rebuilds the very same scenario.
    """
    guess = value / factor
    if factor == 1.0 or not math.isfinite(guess):
        return guess
    candidates = [guess]
    for direction in (math.inf, -math.inf):
        candidate = guess
        for _ in range(4):
            candidate = math.nextafter(candidate, direction)
            candidates.append(candidate)
    exact = [c for c in candidates if c * factor == value]
    return min(exact, key=lambda c: len(repr(c))) if exact else guess


class KeyInfo(NamedTuple):
    """One key of a file as ``describe`` lists it (file units)."""

    key: str
    unit: str
    low: Optional[float]
    high: Optional[float]
    default: str
    doc: str


def describe(root: Type[Any] = Scenario) -> List[KeyInfo]:
    """
    List every key of a scenario file, or of a model file with ``root=ModelConfig``.

    List entries appear once, with ``N`` for the index (``timeline.N.time_s``); the
    model sections of a scenario under ``model.`` (``--set`` also takes them without).
    """
    rows: List[KeyInfo] = []
    _describe(root, '', rows)
    return rows


def _describe(cls: Type[Any], prefix: str, rows: List[KeyInfo]) -> None:
    for ff in file_fields(cls).fields:
        spec = ff.spec
        keys = ', '.join(prefix + key for key in ff.keys)
        if spec.kind == SECTION and spec.item is not None:
            _describe(spec.item, f'{prefix}{ff.key}.', rows)
            continue
        if spec.kind == ENTRIES and spec.item is not None:
            rows.append(KeyInfo(keys, '', None, None, f'[] (at most {spec.max_items})',
                                spec.doc))
            _describe(spec.item, f'{prefix}{ff.key}.N.', rows)
            continue
        bounded = spec.kind == NUMBER
        rows.append(KeyInfo(keys, ff.unit, ff.low if bounded else None,
                            ff.high if bounded else None, _default_text(ff), _doc(ff)))


def _default_text(ff: FileField) -> str:
    if ff.spec.rule is not None:
        return f'null (derived: {ff.spec.formula})'
    if ff.default is MISSING:
        return 'required'
    value = ff.default
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f'{to_file_number(value, ff.factor):.6g}'
    if isinstance(value, tuple):
        return '[]'
    return repr(value) if isinstance(value, str) else str(value)


def _doc(ff: FileField) -> str:
    spec = ff.spec
    extra = []
    if spec.choices:
        extra.append('one of ' + ' | '.join(spec.choices))
    if spec.max_length:
        extra.append(f'at most {spec.max_length} characters')
    if spec.pattern:
        extra.append(f'matching {spec.pattern}')
    if spec.max_items:
        extra.append(f'at most {spec.max_items} entries')
    return spec.doc + (f' ({"; ".join(extra)})' if extra else '')


def format_keys(rows: List[KeyInfo]) -> str:
    """Return the listing as plain text lines: key [unit] range, default: doc."""
    lines = []
    for row in rows:
        head = row.key + (f' [{row.unit}]' if row.unit and row.unit != '1' else '')
        if row.low is not None and row.high is not None:
            head += f' in [{row.low:.6g}, {row.high:.6g}]'
        lines.append(f'{head}, default {row.default}: {row.doc}')
    return '\n'.join(lines)


MODEL_SECTIONS = tuple(ff.key for ff in file_fields(ModelConfig).fields)
"""Sections of a model file (ship, hull, rudder, options, display)."""
