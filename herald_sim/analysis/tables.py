"""
The comparison tables of the paper's runs: our figures beside Hua's and MODEL.md §9's.

``runs_table`` is the table of ``herald-sim runs`` (and of README), ``statics_text``
the static heels and capacity of a configuration (Hua §3, Run 1).
"""

import math
from typing import Any, Dict, Optional, Sequence, Tuple

from herald_sim.analysis.paper import PAPER_FINAL, REFERENCE_FINAL
from herald_sim.model.particulars import ModelConfig
from herald_sim.model.statics import static_capacity_kg, static_heel_rad
from herald_sim.model.units import TONNE_KG

TABLE_FIGURES: Tuple[Tuple[str, str, int], ...] = (
    # (header, key in summary['final'] or summary, digits)
    ('capsized', 'capsized', 0), ('t(50°) s', 'time_to_capsize_s', 1),
    ('V kn', 'speed_kn', 1), ('u kn', 'surge_speed_kn', 1), ('turned °', 'turned_deg', 1),
    ('r °/s', 'turning_rate_deg_s', 2), ('drift °', 'drift_deg', 1), ('water t', 'water_t', 0),
    ('ingress stop s', 'ingress_stop_s', 1),
)
STATIC_WATER_T = tuple(range(100, 800, 100))
"""Water masses of the statics line (Hua §3 and MODEL.md §9)."""


def cell(value: Any, digits: int = 1) -> str:
    """Return a table cell: '-' for none, yes/no, else the number rounded (no '-0.0')."""
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    text = f'{value:.{digits}f}'
    return text[1:] if text.startswith('-') and float(text) == 0.0 else text


def figure_of(result: Dict[str, Any], key: str) -> Any:
    """Return a figure of a summary: from its final state, else from its top level."""
    return result['final'].get(key, result.get(key))


def pause_cell(pause: Optional[Dict[str, float]]) -> str:
    """Return the heel pause as 'angle for duration', or '-'."""
    if pause is None:
        return '-'
    return f"{pause['angle_deg']:.1f}° for {pause['duration_s']:.1f} s"


def runs_table(results: Sequence[Dict[str, Any]]) -> str:
    """Return a Markdown table: each figure as 'ours (P paper, R MODEL.md §9 reference)'."""
    header = ['run'] + [h for h, _, _ in TABLE_FIGURES] + ['max heel °', 'heel pause']
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for result in results:
        name = result['scenario']
        row = [name]
        for _, key, digits in TABLE_FIGURES:
            text = cell(figure_of(result, key), digits)
            extra = [cell(table[name][key], digits) if key in table.get(name, {}) else ''
                     for table in (PAPER_FINAL, REFERENCE_FINAL)]
            if any(extra):
                text += f' (P {extra[0] or "-"}, R {extra[1] or "-"})'
            row.append(text)
        row.append(cell(result['max_heel_deg']))
        row.append(pause_cell(result['heel_pause']))
        lines.append('| ' + ' | '.join(row) + ' |')
    lines.append('')
    lines.append('Cells: ours (P: Hua 1996 as printed, R: MODEL.md §9 reference reading); '
                 'speed printed by Hua may be u or V.')
    return '\n'.join(lines)


def statics_text(config: ModelConfig) -> str:
    """Return the static heels for 100-700 t and the static capacity (Hua §3, Run 1)."""
    heels = []
    for tonnes in STATIC_WATER_T:
        heel = static_heel_rad(config, tonnes * TONNE_KG)
        text = 'capsize' if heel is None else f'{math.degrees(heel):.1f}°'
        heels.append(f'{tonnes} t: {text}')
    capacity_t = static_capacity_kg(config) / TONNE_KG
    return (f'Static heel ({config.options.water_formula}): ' + ', '.join(heels)
            + f'; static capacity {capacity_t:.0f} t (Hua: about 750 t).')
