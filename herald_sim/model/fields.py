"""
Field metadata of the model's dataclasses: unit, range, choices and a one-line doc.

Every field of the particulars (``particulars.py``) and of the scenario dataclasses
(``simulation.py``) is declared with one of the helpers below.  Each puts a
``FieldSpec`` into ``dataclasses.field(metadata=...)``, so that the facts about a
field are written once, next to it.  The configuration loader derives file keys,
validation, error messages and its ``describe`` listing from them; the model reads
the choices (to reject an unknown option) and the rules of derived particulars.

Units and ranges are SI; a range is inclusive.  Pure Python.
"""

from dataclasses import dataclass, Field, field, fields, MISSING
import math
from typing import Any, Callable, Optional, Tuple

METADATA_KEY = 'herald_sim'
"""Key of the FieldSpec in a dataclass field's metadata."""

NUMBER, FLAG, CHOICE, TEXT, TEXTS, SECTION, ENTRIES = (
    'number', 'flag', 'choice', 'text', 'texts', 'section', 'entries')
"""Kinds of field: a float, a bool, one of a set of strings, a string, a list of
strings, a nested dataclass, a list of dataclasses."""


@dataclass(frozen=True)
class FieldSpec:
    """What a configuration field holds and which values it admits."""

    kind: str
    doc: str
    unit: str = ''
    """SI unit of a number ('1' for a pure number)."""
    low: float = -math.inf
    high: float = math.inf
    """Inclusive SI range of a number."""
    optional: bool = False
    """None is admitted (its meaning is given in ``doc``)."""
    choices: Tuple[str, ...] = ()
    max_length: int = 0
    """Most characters of a text, or of each text of a list."""
    max_items: int = 0
    """Most entries of a list."""
    pattern: str = ''
    """Regular expression a text must match in full ('' = any)."""
    item: Optional[type] = None
    """Dataclass of a section, or of the entries of a list."""
    keys: Tuple[str, ...] = ()
    """File keys, when not the field name with the unit rule of the loader."""
    rule: Optional[Callable[[Any], float]] = None
    """Derived particular: computes the value from the ship particulars when None."""
    formula: str = ''
    """The rule as written in MODEL.md, for listings and file comments."""

    def in_range(self, value: float) -> bool:
        """Return whether a finite number lies in the field's range."""
        return math.isfinite(value) and self.low <= value <= self.high


def _field(spec: FieldSpec, default: Any = MISSING,
           default_factory: Any = MISSING) -> Any:
    metadata = {METADATA_KEY: spec}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=metadata)
    if default is MISSING:
        return field(metadata=metadata)
    return field(default=default, metadata=metadata)


def quantity(doc: str, unit: str, low: float, high: float, default: Any = MISSING,
             optional: bool = False) -> Any:
    """Declare a number in ``unit`` within [low, high] (no default: required)."""
    return _field(FieldSpec(NUMBER, doc, unit, low, high, optional), default)


def derived(doc: str, unit: str, low: float, high: float, formula: str,
            rule: Callable[[Any], float]) -> Any:
    """Declare a particular that is ``rule(ship)`` unless given (default None)."""
    return _field(FieldSpec(NUMBER, doc, unit, low, high, optional=True, rule=rule,
                            formula=formula), None)


def flag(doc: str, default: bool) -> Any:
    """Declare a true/false switch."""
    return _field(FieldSpec(FLAG, doc), default)


def choice(doc: str, choices: Tuple[str, ...], default: str) -> Any:
    """Declare one of ``choices``."""
    if default not in choices:
        raise ValueError(f'default {default!r} is not one of {choices}')
    return _field(FieldSpec(CHOICE, doc, choices=choices), default)


def text(doc: str, max_length: int, default: Any = MISSING, pattern: str = '') -> Any:
    """Declare a string of at most ``max_length`` characters matching ``pattern``."""
    return _field(FieldSpec(TEXT, doc, max_length=max_length, pattern=pattern), default)


def texts(doc: str, max_items: int, max_length: int, keys: Tuple[str, ...] = ()) -> Any:
    """Declare a tuple of strings (default empty); ``keys``: file keys, concatenated."""
    return _field(FieldSpec(TEXTS, doc, max_length=max_length, max_items=max_items,
                            keys=keys), ())


def section(doc: str, item: type, required: bool = False, key: str = '') -> Any:
    """Declare a nested dataclass (default ``item()`` unless required)."""
    spec = FieldSpec(SECTION, doc, item=item, keys=(key,) if key else ())
    return _field(spec) if required else _field(spec, default_factory=item)


def entries(doc: str, item: type, max_items: int) -> Any:
    """Declare a tuple of ``item`` dataclasses (default empty)."""
    return _field(FieldSpec(ENTRIES, doc, max_items=max_items, item=item), ())


def spec_of(f: 'Field[Any]') -> FieldSpec:
    """Return the FieldSpec of a dataclass field declared with these helpers."""
    spec = f.metadata.get(METADATA_KEY)
    if not isinstance(spec, FieldSpec):
        raise TypeError(f'field {f.name} has no FieldSpec')
    return spec


def check_choices(obj: Any) -> None:
    """Raise ValueError if a choice field of the dataclass ``obj`` is not one of its set."""
    for f in fields(obj):
        spec = spec_of(f)
        value = getattr(obj, f.name)
        if spec.kind == CHOICE and value not in spec.choices:
            raise ValueError(f'{f.name} = {value!r}: expected one of {spec.choices}')
