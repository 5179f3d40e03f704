"""
Many variants of one scenario, by ``--set`` keys, without loading it again each time.

A sweep builds up to millions of scenarios that differ from one base in a few keys.
``load_scenario`` reads and validates both files every time (about 1 ms);
``ScenarioVariants`` reads them once and builds each variant from the base's
field-checked scenario: each assigned value is validated by the loader's own
``field_value`` at its key (the same ranges and choices), put in place, and the
loader's cross-field checks then run on the whole scenario, with the derived
particulars computed anew when the model changed (``checked_model``, cached per
distinct model).  ``variant(assignments)`` therefore equals ``load_scenario(base,
model_file, overrides + assignments)`` (test/test_batch).

Whatever this fast path does not cover takes the loader's general path, the
overrides applied to the file data and the scenario validated from it as
``load_scenario`` does: a key that is not a single number, flag, choice or text (a
whole section or list), a list entry that does not exist, and every bad value (so that
the error is ``load_scenario``'s, word for word).
"""

from dataclasses import replace
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

from herald_sim.config.errors import ConfigError, FILE_KEY
from herald_sim.config.loader import (
    checked_model, checked_scenario, cross_checked_scenario, field_value, Origin,
    unchecked_scenario, unresolved_model)
from herald_sim.config.overrides import apply_overrides, Assignment, parse_overrides
from herald_sim.config.resources import scenario_path
from herald_sim.config.schema import file_fields, FileField
from herald_sim.config.yaml_safe import excerpt_path, parse_yaml, read_text
from herald_sim.model.fields import CHOICE, ENTRIES, FLAG, NUMBER, SECTION, TEXT
from herald_sim.model.particulars import ModelConfig
from herald_sim.model.scenario import Scenario

LEAF_KINDS = (NUMBER, FLAG, CHOICE, TEXT)
"""Kinds of field a variant assigns in place (any other key takes the general path)."""
MAX_CACHED_MODELS = 4096
"""Distinct models whose resolved configuration is kept (a Monte Carlo sweep over the
ship has one per case: the cache is then cleared whenever it is full)."""

Step = Tuple[str, Optional[int]]
"""A field name on the way to a key, with the list index that follows it, if any."""


class Leaf:
    """Where a ``--set`` key's value goes: the fields on the way, and its file field."""

    def __init__(self, steps: Tuple[Step, ...], field: FileField) -> None:
        self.steps = steps
        self.field = field


def leaf_of(path: Sequence[Union[str, int]]) -> Optional[Leaf]:
    """Return where a parsed ``--set`` key (``overrides.Assignment.path``) goes, or None."""
    cls: Any = Scenario
    steps: List[Step] = []
    i = 0
    while i < len(path):
        part = path[i]
        if not isinstance(part, str):
            return None
        ff = file_fields(cls).by_key.get(part)
        if ff is None or ff.key != part:
            return None
        kind = ff.spec.kind
        if kind in LEAF_KINDS:
            if i != len(path) - 1:
                return None
            steps.append((ff.name, None))
            return Leaf(tuple(steps), ff)
        if kind == SECTION and ff.spec.item is not None:
            steps.append((ff.name, None))
            cls = ff.spec.item
            i += 1
        elif kind == ENTRIES and ff.spec.item is not None and i + 1 < len(path) \
                and isinstance(path[i + 1], int):
            steps.append((ff.name, int(path[i + 1])))
            cls = ff.spec.item
            i += 2
        else:
            return None
    return None


def _replace_at(obj: Any, steps: Sequence[Step], value: Any) -> Any:
    """Return ``obj`` with the field at the end of ``steps`` set to ``value``."""
    name, index = steps[0]
    if len(steps) == 1:
        return replace(obj, **{name: value})
    child = getattr(obj, name)
    if index is None:
        return replace(obj, **{name: _replace_at(child, steps[1:], value)})
    items = list(child)
    items[index] = _replace_at(items[index], steps[1:], value)
    return replace(obj, **{name: tuple(items)})


class ScenarioVariants:
    """A base scenario (name or path, model file, fixed ``--set`` overrides) and its variants."""

    def __init__(self, name_or_path: Union[str, Path],
                 model_file: Optional[Union[str, Path]] = None,
                 overrides: Iterable[str] = ()) -> None:
        self._fixed = parse_overrides(overrides)
        try:
            path = scenario_path(str(name_or_path))
        except FileNotFoundError as error:
            raise ConfigError(excerpt_path(name_or_path), FILE_KEY, str(error)) from None
        self._model = unresolved_model(model_file)
        self.source = str(path)
        self._stem = path.stem
        self._raw = parse_yaml(read_text(path), self.source)
        data, overridden = apply_overrides(self._raw, self._fixed)
        origin = Origin(self.source, data, overridden)
        self._unchecked = unchecked_scenario(data, origin, self._model, self._stem)
        self.base = checked_scenario(self._unchecked, origin)
        """The base scenario: ``load_scenario(name_or_path, model_file, overrides)``."""
        self._resolved: Dict[ModelConfig, ModelConfig] = {}
        """Resolved configurations of the distinct models met (the base's is ``base``)."""
        self._leaves: Dict[Tuple[Union[str, int], ...], Optional[Leaf]] = {}

    def variant_of(self, overrides: Iterable[str]) -> Scenario:
        """Return the base with further ``KEY=VALUE`` overrides (``--set``)."""
        return self.variant(parse_overrides(overrides))

    def variant(self, assignments: Sequence[Assignment]) -> Scenario:
        """Return the base with further parsed assignments (``overrides.parse_overrides``)."""
        if not assignments:
            return self.base
        try:
            fast = self._in_place(assignments)
        except ConfigError:  # the general path gives load_scenario's very error
            fast = None
        if fast is not None:
            return fast
        data, overridden = apply_overrides(self._raw, [*self._fixed, *assignments])
        origin = Origin(self.source, data, overridden)
        return checked_scenario(unchecked_scenario(data, origin, self._model, self._stem),
                                origin)

    def _in_place(self, assignments: Sequence[Assignment]) -> Optional[Scenario]:
        """Return the variant built key by key, or None where the general path is needed."""
        origin = Origin(self.source)
        scenario = self._unchecked
        for assignment in assignments:
            if assignment.path not in self._leaves:
                self._leaves[assignment.path] = leaf_of(assignment.path)
            leaf = self._leaves[assignment.path]
            if leaf is None or not _entries_exist(scenario, leaf.steps):
                return None
            ff = leaf.field
            value = field_value(ff, {ff.key: assignment.value}, origin, assignment.path[:-1],
                                None)
            scenario = _replace_at(scenario, leaf.steps, value)
        if scenario.config is self._unchecked.config:
            config = self.base.config
        else:
            found = self._resolved.get(scenario.config)
            if found is None:
                found = checked_model(scenario.config, origin, ('model',))
                if len(self._resolved) >= MAX_CACHED_MODELS:
                    self._resolved = {}
                self._resolved[scenario.config] = found
            config = found
        return cross_checked_scenario(replace(scenario, config=config), origin)


def _entries_exist(obj: Any, steps: Sequence[Step]) -> bool:
    """Whether every list entry on the way to a key exists."""
    for name, index in steps[:-1]:
        obj = getattr(obj, name)
        if index is not None:
            if index >= len(obj):
                return False
            obj = obj[index]
    return True
