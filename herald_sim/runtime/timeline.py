"""
A scenario's timeline: its commands, handed out in time order as they fall due.

One rule for every driver (the offline runner, the scenario player, the bag writer): an
entry at time t is due at the first tick whose sim time is at or after t, within
``TOLERANCE_NS``.  Times are integer nanoseconds from the start of the run, so the
comparison is exact whatever the sim-time origin.  The texts the player announces on its
events are written here too, once.
"""

from collections import deque
import math
from typing import Deque, Iterable, List, Optional

from herald_sim.model.simulation import Command, TIME_TOLERANCE_S

NANOSECONDS = 1_000_000_000
TOLERANCE_NS = round(TIME_TOLERANCE_S * NANOSECONDS)
"""Two instants this close are the same (the model's time tolerance, in ns)."""
START_EVENT_PREFIX = 'start '
END_EVENT = 'end'
"""The player's last event: the run is over and every command was sent."""
ERROR_EVENT_PREFIX = 'simulator error: '
"""Starts the event announcing that the simulator stopped on an error."""


def to_ns(time_s: float) -> int:
    """Return a time in seconds from the start as integer nanoseconds."""
    return round(time_s * NANOSECONDS)


class Timeline:
    """The entries of a timeline not yet due, in time order."""

    def __init__(self, commands: Iterable[Command]) -> None:
        self._pending: Deque[Command] = deque(sorted(commands, key=lambda c: c.time_s))

    def __len__(self) -> int:
        """Return the number of entries not yet handed out."""
        return len(self._pending)

    def next_ns(self) -> Optional[int]:
        """Return the time of the next entry (ns from the start), or None."""
        return to_ns(self._pending[0].time_s) if self._pending else None

    def due(self, time_ns: int) -> List[Command]:
        """Remove and return the entries due at ``time_ns`` (ns from the start)."""
        due = []
        while self._pending and to_ns(self._pending[0].time_s) <= time_ns + TOLERANCE_NS:
            due.append(self._pending.popleft())
        return due


def reached(time_ns: int, target_ns: int) -> bool:
    """Whether ``time_ns`` is at or after ``target_ns``, within the tolerance."""
    return time_ns >= target_ns - TOLERANCE_NS


def command_label(command: Command) -> str:
    """Return a timeline entry's label, or a description of its commands."""
    if command.label:
        return command.label
    parts = []
    if command.rudder_rad is not None:
        side = 'starboard' if command.rudder_rad > 0 else 'port'
        parts.append(f'rudder {abs(math.degrees(command.rudder_rad)):.1f} deg {side}')
    if command.throttle is not None:
        parts.append(f'throttle {command.throttle:g}')
    return ', '.join(parts) or f'event at {command.time_s:g} s'


def start_event(scenario_name: str) -> str:
    """Return the text announcing the start of a scenario."""
    return START_EVENT_PREFIX + scenario_name


def outcome_event(capsized: bool, time_s: float) -> str:
    """Return the text announcing how a run ended: capsize or its end time (s from start)."""
    if capsized:
        return f'capsized at {time_s:.1f} s'
    return f'end of the scenario at {time_s:.1f} s'


def error_event(error: str) -> str:
    """Return the text announcing that the simulator stopped on an error."""
    return ERROR_EVENT_PREFIX + error
