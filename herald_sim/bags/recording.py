"""
The recorder's decisions, without ROS: what goes into a bag, with which log time, and when it ends.

``Recording`` is the core of the recorder node (``herald_sim.ros.recorder``), as
``RunLoop`` is of the simulator: the node takes the CDR bytes of each message from its
subscriptions and hands them over with their DDS source timestamp and publication
sequence number (``arrive``); at its turns it asks the core to write what is due
(``release``), whether recorder/progress is due (``progress_due``), whether the
simulator or the player is gone (``look_around``), whether the recording is over
(``scenario_over``) and, at the end, how it ended (``finish``, ``report``).  The wall
clocks (monotonic for timeouts, the system clock the source timestamps are on) and
the graph (how many publishers a topic has) are given to it, so it is tested without
DDS and without waiting.

Order: messages are written in the order they were published (their source
timestamps): a message is held until a /clock published after it has arrived, or
until it is ``SKEW_S`` old, for different topics arrive out of order under load.

Stamps: the log time of a message is sim time: its header stamp, or else the stamp of
the last /clock published before it (the first /clock's for what came before it).  A
/rosout entry, which rcl stamps with the wall clock whatever the node's clock, is
written with that sim time as its ``stamp`` too (what a Log panel shows), and its
original wall-clock stamp as the MCAP record's publish time (rosbag2's send time), so
that live and offline bags show the same times for the same events.  Of /rosout only
the herald nodes' entries (``HERALD_NODES``, by logger name) are written.

Diagnostics: the simulator's entry is the one that counts its /clock messages.  A
diagnostics message identical to the last one written (same stamp, same count of
published diagnostics: the simulator repeats its last one while paused) is written
once; of the simulator's diagnostics from before the first /clock recorded only those
of the run recorded are written (its paused status at t = 0), not those of runs before
(a reset, a reload while the recorder waited); likewise the latched messages from
before the first /clock.

Drops: the bag is incomplete when it holds fewer messages of a topic than the
simulator's diagnostics say it published since the first diagnostics written (a
recorder that joined late has not missed what was published before it), or, when the
recorder has the run from its start, since the run began: a first tick lost counts.  The messages
written are counted by publication time, from the first diagnostics written to the
last: those the last diagnostics do not count yet (published after them: a recorder
stopped mid-run) would otherwise make up for ones lost before.

The end: after 'end' on scenario/events, or, when no player takes part, at the end of
the simulator's run, once everything in flight is written (``Ending.COMPLETE``, or
``INCOMPLETE`` when messages are missing); at a new run (the run counter of the
diagnostics changes, /clock jumps back, or a second publisher of the simulator's
topics appears: ``Ending.NEW_RUN``, nothing of it is written); or with a failure
(``look_around``): no diagnostics and no /clock for ``dead_timeout_s`` (a paused
simulator repeats its diagnostics), or the player gone before its 'end' while the
simulator is paused or its run over, for ``dead_timeout_s``: no one will resume it.
"""

from bisect import bisect_left, bisect_right, insort
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
import struct
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Protocol, Tuple

from herald_sim.bags.tf import TYPESTORE
from herald_sim.bags.writer import custom_data
from herald_sim.config import ConfigError, load_scenario, scenario_setup
from herald_sim.interface.topics import (
    HERALD_NODES, published_counts, ROSOUT_TOPIC, StatusKey)
from herald_sim.runtime.loop import CAPSIZED, ERROR, FINISHED
from herald_sim.runtime.timeline import END_EVENT, NANOSECONDS, START_EVENT_PREFIX

SKEW_S = 0.2
"""A message is held at most this long (wall) waiting for a later /clock."""
SKEW_NS = round(SKEW_S * NANOSECONDS)
PROGRESS_TICKS = 20
"""recorder/progress goes out once this many /clock messages more are written, two fifths
of sim_node's pacing window (PACING_WINDOW_TICKS, 50), which it seldom holds up."""
PROGRESS_PERIOD_S = 0.05
"""... or this long after the last one, when there is news (a publication costs about
25 us, more under load: every few ticks was 20 % of the recorder's time)."""
HELD_UNCOUNTED_LIMIT = 100_000
"""Most messages written before the simulator's first diagnostics whose counting waits
for them (a few seconds of ticks: the simulator publishes diagnostics every second)."""
SIM_TIME_KEEP = 1 << 14
"""/clock messages remembered for the sim time of late header-less messages."""
ORIGIN_SLACK_NS = NANOSECONDS // 1000
"""How far before a run's origin a stamp may be and still be of the run (the status
gives the model time in decimals: 1 ms covers their rounding)."""
CLOCK, HEADER, CLOCK_TIME = 'clock', 'header', 'clock time'
"""How a topic's log time is found: its own stamp, its header's, the last clock's."""
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
STRING_TYPE = 'std_msgs/msg/String'
Status = Tuple[int, Dict[str, str]]
"""The stamp (ns) and values of the simulator's status in a diagnostics message."""
RUN_OVER = (CAPSIZED, FINISHED, ERROR)
"""States of the simulator's status in which its run has ended (no tick follows)."""


def cdr_stamp_ns(data: bytes) -> int:
    """Return the builtin_interfaces/Time at the start of a CDR message, in ns."""
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * NANOSECONDS + nanosec


def log_name(data: bytes) -> str:
    """Return the logger name of a CDR rcl_interfaces/Log (after its stamp and level)."""
    (length,) = struct.unpack_from('<I' if data[1] & 1 else '>I', data, 16)
    return data[20:20 + max(length - 1, 0)].decode(errors='replace')


def with_stamp(data: bytes, stamp_ns: int) -> bytes:
    """Return a CDR message with its leading builtin_interfaces/Time set to ``stamp_ns``."""
    sec, nanosec = divmod(stamp_ns, NANOSECONDS)
    return data[:4] + struct.pack('<iI' if data[1] & 1 else '>iI', sec, nanosec) + data[12:]


def content_stamp_ns(data: bytes, msgtype: str) -> Optional[int]:
    """Return the stamp of a CDR message's header, or its first marker's (None if neither)."""
    msg: Any = TYPESTORE.deserialize_cdr(data, msgtype)
    header = getattr(msg, 'header', None)
    if header is None and getattr(msg, 'markers', None):
        header = msg.markers[0].header
    return None if header is None else header.stamp.sec * NANOSECONDS + header.stamp.nanosec


def is_herald_logger(name: str) -> bool:
    """Whether a logger name is a herald node's (``ns.sim_node`` or ``sim_node``)."""
    return name.rsplit('.', 1)[-1] in HERALD_NODES


def scenario_custom_data(name_or_path: str, model_file: str, overrides) -> Dict[str, str]:
    """Return the bag's custom_data of a scenario: its name, resolved setup, model version."""
    scenario = load_scenario(name_or_path, Path(model_file) if model_file else None, overrides)
    return custom_data(scenario_setup(scenario))


class SimTimeLog:
    """The sim time at each /clock publication (the log time of header-less messages)."""

    def __init__(self) -> None:
        self.published_ns: List[int] = []
        """DDS source timestamps of the clock messages, in publishing order."""
        self.stamps_ns: List[int] = []

    def add_clock(self, published_ns: int, stamp_ns: int) -> None:
        """Record a clock message (clock messages arrive in the order published)."""
        self.published_ns.append(published_ns)
        self.stamps_ns.append(stamp_ns)
        if len(self.published_ns) > 2 * SIM_TIME_KEEP:
            del self.published_ns[:SIM_TIME_KEEP], self.stamps_ns[:SIM_TIME_KEEP]

    def stamp_at(self, published_ns: int) -> int:
        """Return the sim time of the last clock published before ``published_ns``."""
        if not self.stamps_ns:
            return 0
        return self.stamps_ns[max(bisect_right(self.published_ns, published_ns) - 1, 0)]

    def published_back(self, published_ns: int, clocks: int) -> Optional[int]:
        """Return when the ``clocks``-th last clock before ``published_ns`` was published."""
        index = bisect_left(self.published_ns, published_ns) - clocks
        return self.published_ns[index] if 0 <= index < len(self.published_ns) else None


@dataclass(eq=False)
class Feed:
    """One recorded topic: how its messages are stamped and checked."""

    topic: str
    msgtype: str
    stamp: str
    """CLOCK, HEADER or CLOCK_TIME."""
    single_publisher: bool = False
    """One of the simulator's topics with one publisher: sequence numbers are checked."""
    latched: bool = False
    """One of the simulator's latched (transient local) topics: its history may come from
    an earlier run."""
    last_sequence: Optional[int] = None


@dataclass(frozen=True)
class Timeouts:
    """The recorder's wall-clock limits (its parameters), in s."""

    dead_s: float = 10.0
    """Simulator silent this long, or the player gone this long with it stopped: failure."""
    drain_idle_s: float = 0.5
    """After 'end', stop once nothing arrived this long."""
    drain_s: float = 10.0
    """After 'end', stop after this long anyway."""


class Ending(Enum):
    """How a recording that was not stopped by a failure ended."""

    COMPLETE = 'complete'
    INCOMPLETE = 'incomplete'
    """Fewer messages written than the simulator published."""
    NEW_RUN = 'new run'
    """A new run began: the bag holds the first one up to that moment."""


class BagSink(Protocol):
    """Where the decisions go: ``herald_sim.bags.writer.BagWriter``'s methods used here."""

    counts: Dict[str, int]

    def write(self, topic: str, stamp_ns: int, data: bytes,
              publish_ns: Optional[int] = None) -> None:
        """Write a CDR message with log time ``stamp_ns``."""

    def set_custom_data(self, data: Dict[str, str]) -> None:
        """Set the bag's custom_data."""


class Graph(Protocol):
    """The ROS graph as the recording asks it (an rclpy ``Node`` is one)."""

    def count_publishers(self, topic: str) -> int:
        """Return how many publishers ``topic`` has."""


class Log(Protocol):
    """A logger (an rclpy node's, or any with these methods)."""

    def info(self, message: str) -> Any:
        """Log at INFO."""

    def warning(self, message: str) -> Any:
        """Log at WARN."""

    def error(self, message: str) -> Any:
        """Log at ERROR."""


@dataclass
class Clocks:
    """The wall clocks a recording reads: monotonic (s) for timeouts, the system's (ns)."""

    monotonic: Callable[[], float] = time.monotonic
    wall_ns: Callable[[], int] = time.time_ns
    """The clock of the DDS source timestamps."""


class Recording:
    """The recorder's decisions on one bag (see the module docstring)."""

    def __init__(self, writer: BagSink, feeds: Iterable[Feed], clock_topic: str,
                 status_topic: str, events_topic: str, graph: Graph, log: Log,
                 timeouts: Timeouts = Timeouts(), clocks: Clocks = Clocks(),
                 scenario_data: Optional[Dict[str, str]] = None) -> None:
        self.writer = writer
        self.feeds: Dict[str, Feed] = {feed.topic: feed for feed in feeds}
        self.clock_topic, self.status_topic, self.events_topic = (
            clock_topic, status_topic, events_topic)
        self.graph, self.log, self.timeouts, self.clocks = graph, log, timeouts, clocks
        self.custom_data: Dict[str, str] = dict(scenario_data or {})
        self.sim_counts: Dict[str, int] = {}
        """The 'published' counts of the simulator's last diagnostics."""
        self.sim_time = SimTimeLog()
        self._clock_count_key = StatusKey.PUBLISHED_PREFIX + clock_topic
        """The key that marks the simulator's entry of a diagnostics message."""
        self.pending: List[tuple] = []
        """(published ns, arrival number, feed, CDR data, decoded status) not yet written."""
        self._arrivals = 0
        self.newest_clock_ns: Optional[int] = None
        """Source timestamp of the newest /clock taken."""
        self.first_clock_ns: Optional[int] = None
        """Source timestamp of the first /clock written."""
        self.clock_stamp_ns: Optional[int] = None
        """Stamp of the last /clock written."""
        self._clock_published_ns = 0
        self._clocks_written = 0
        self._first_stamp_ns = 0
        """The stamp of the first /clock, for what was published before it."""
        self.run: Optional[str] = None
        """The run counter of the run being recorded (None until its first diagnostics)."""
        self.cut_ns: Optional[int] = None
        """Nothing published at or after this instant is written (a new run began)."""
        self.new_run = ''
        """How a new run showed ('' while none did)."""
        self._last_status_key: Optional[tuple] = None
        self._baseline: Optional[Tuple[int, Dict[str, int]]] = None
        """When the first diagnostics after the first /clock were published, and the counts
        drops are counted from (``_set_baseline``), by publication time."""
        self._unstarted_runs: set = set()
        """Runs whose diagnostics came before their first tick (no /clock published)."""
        self._held_uncounted = 0
        """Messages written before the first diagnostics were accepted."""
        self._before_first_clock: List[tuple] = []
        """The simulator's diagnostics from before the first /clock: (key, run, stamp, CDR,
        the run's origin in ns)."""
        self._latched_before_first_clock: List[Tuple[int, str, bytes, Optional[int]]] = []
        """Latched messages from before the first /clock: (log time, topic, CDR, their own
        stamp if they have one)."""
        self.first_clock_stamp_ns: Optional[int] = None
        self._status_published_ns = 0
        """When the last diagnostics accepted were published."""
        self._written_counted: Dict[str, int] = dict.fromkeys(self.feeds, 0)
        """Messages written of each topic published after the first diagnostics accepted
        and before the last: those the last one's counts include."""
        self._written_later: Dict[str, List[int]] = {topic: [] for topic in self.feeds}
        """When the messages written of each topic after the last diagnostics accepted were
        published (sorted): counted once diagnostics published after them come."""
        self.end_seen_at: Optional[float] = None
        self.sim_state: Dict[str, str] = {}
        """The state and paused values of the simulator's last diagnostics taken."""
        self.player_seen = False
        """Whether the player's events had a publisher (a player takes part)."""
        self.player_gone_at: Optional[float] = None
        """Since when (monotonic) the player is gone before its 'end', the simulator stopped."""
        now = clocks.monotonic()
        self.last_arrival = now
        """Wall time (monotonic) a message other than a repeat last arrived."""
        self.last_alive = now
        """Wall time (monotonic) diagnostics or a /clock last arrived."""
        self._progress_sent_ns: Optional[int] = None
        self._progress_at = 0.0
        self._progress_clocks = 0

    # ---------------------------------------------------------------- taking messages

    def arrive(self, topic: str, data: bytes, published_ns: int,
               sequence: Optional[int] = None) -> None:
        """Take a message (checking its publisher, taking note of clocks and diagnostics)."""
        feed = self.feeds[topic]
        if feed.single_publisher:
            last = feed.last_sequence
            feed.last_sequence = sequence
            if sequence is not None and last is not None and sequence != last + 1:
                self._irregular(feed, last, sequence, published_ns)
        status = None
        if feed.stamp == CLOCK:
            self.newest_clock_ns = published_ns
            self.last_alive = self.last_arrival = self.clocks.monotonic()
        elif topic == self.status_topic:
            status = self._simulator_status(data)
            if status is not None:
                self.last_alive = self.clocks.monotonic()
                self.sim_state = {key: status[1].get(key, '')
                                  for key in (StatusKey.STATE, StatusKey.PAUSED)}
                if self._status_key(status) == self._last_status_key:
                    return  # a repeat of the last one written: taken note of, not kept
            self.last_arrival = self.clocks.monotonic()
        elif topic == ROSOUT_TOPIC:
            if not is_herald_logger(log_name(data)):
                return
        else:
            self.last_arrival = self.clocks.monotonic()
        self._arrivals += 1
        self.pending.append((published_ns, self._arrivals, feed, data, status))

    def _irregular(self, feed: Feed, last: int, sequence: int, published_ns: int) -> None:
        """Handle a sequence number out of order: a second publisher (a new run), or losses."""
        publishers = self.graph.count_publishers(feed.topic)
        if sequence <= last or publishers > 1:
            self._cut(published_ns, f'a second publisher of {feed.topic} appeared '
                                    f'({publishers} publishers)')
        else:
            self.log.error(f'{sequence - last - 1} messages on {feed.topic} lost '
                           'before they reached the recorder')

    def _simulator_status(self, data: bytes) -> Optional[Status]:
        """Return the stamp and values of the simulator's status in diagnostics, if any."""
        array: Any = TYPESTORE.deserialize_cdr(data, DIAGNOSTICS_TYPE)
        for status in array.status:
            values = {pair.key: pair.value for pair in status.values}
            if self._clock_count_key in values:  # it counts the clocks: the simulator's
                return cdr_stamp_ns(data), values
        return None

    def _status_key(self, status: Status) -> tuple:
        """Return what tells a repeat: the stamp and the count of published diagnostics."""
        stamp_ns, values = status
        return stamp_ns, values.get(StatusKey.PUBLISHED_PREFIX + self.status_topic)

    # ---------------------------------------------------------------- writing

    def release(self, final: bool = False) -> None:
        """
        Write, in publishing order, the held messages whose sim time is known.

        That is those published before the newest /clock taken, or ``SKEW_S`` ago
        (all of them if ``final``); none before the first /clock (their sim time is
        that clock's), unless final.
        """
        pending = self.pending
        if not pending:
            return
        if final:
            limit = None
        elif self.newest_clock_ns is None:
            return
        else:
            limit = max(self.newest_clock_ns, self.clocks.wall_ns() - SKEW_NS)
        pending.sort()
        if self.clock_stamp_ns is None:  # what came before the first clock gets its stamp
            first = next((item for item in pending if item[2].stamp == CLOCK), None)
            self._first_stamp_ns = 0 if first is None else cdr_stamp_ns(first[3])
        count = len(pending) if limit is None else bisect_left(pending, (limit,))
        if count:
            batch = pending[:count]
            del pending[:count]
            for item in batch:
                self._write(*item)

    def _write(self, published_ns: int, _arrival: int, feed: Feed, data: bytes,
               status: Optional[Status]) -> None:
        if self.cut_ns is not None and published_ns >= self.cut_ns:
            return
        kind = feed.stamp
        if kind == HEADER:
            stamp_ns = cdr_stamp_ns(data)
        elif kind == CLOCK:
            stamp_ns = cdr_stamp_ns(data)
            if self.clock_stamp_ns is not None and stamp_ns <= self.clock_stamp_ns:
                self._cut(published_ns, f'{feed.topic} went back from '
                                        f'{self.clock_stamp_ns / NANOSECONDS:.3f} s to '
                                        f'{stamp_ns / NANOSECONDS:.3f} s')
                return
            self.clock_stamp_ns, self._clock_published_ns = stamp_ns, published_ns
            self._clocks_written += 1
            self.sim_time.add_clock(published_ns, stamp_ns)
            if self.first_clock_ns is None:
                self.first_clock_ns, self.first_clock_stamp_ns = published_ns, stamp_ns
        elif self.clock_stamp_ns is None:
            stamp_ns = self._first_stamp_ns
        elif published_ns > self._clock_published_ns:  # after the last clock, as is usual
            stamp_ns = self.clock_stamp_ns
        else:
            stamp_ns = self.sim_time.stamp_at(published_ns)
        if status is not None:
            if not self._accept_status(published_ns, status, data):
                return
        elif feed.latched and self.clock_stamp_ns is None:
            # Latched history: of this run, or of one before (a reload): told by the run.
            own_ns = content_stamp_ns(data, feed.msgtype)
            self._latched_before_first_clock.append((stamp_ns, feed.topic, data, own_ns))
            return
        elif feed.topic != self.status_topic and self._counted(published_ns):
            self._count_written(feed.topic, published_ns)
        if feed.topic == self.events_topic:
            self._note_event(data)
        elif feed.topic == ROSOUT_TOPIC:  # rcl stamps it with the wall clock: keep that
            self.writer.write(feed.topic, stamp_ns, with_stamp(data, stamp_ns),
                              publish_ns=cdr_stamp_ns(data))
            return
        self.writer.write(feed.topic, stamp_ns, data)

    def _accept_status(self, published_ns: int, status: Status, data: bytes) -> bool:
        """
        Check the simulator's diagnostics in publishing order; whether to write them.

        Those from before the first /clock recorded are held until the diagnostics after
        it tell the run being recorded: the ones of that run are then written (the
        paused status at the start of the run), those of earlier runs not.
        """
        key = self._status_key(status)
        if key == self._last_status_key:
            return False
        stamp_ns, values = status
        run = values.get(StatusKey.RUN)
        origin_ns = stamp_ns - round(float(values.get(StatusKey.MODEL_TIME, '0')) * NANOSECONDS)
        if self.first_clock_ns is None or published_ns < self.first_clock_ns:
            self._before_first_clock.append((key, run, stamp_ns, data, origin_ns))
            if values.get(self._clock_count_key) == '0':
                self._unstarted_runs.add(run)
            return False
        if self.run is None:
            self.run = run
            self._write_before_first_clock(run, origin_ns)
        elif run != self.run:
            clocks = int(values.get(StatusKey.PUBLISHED_PREFIX + self.clock_topic, '1'))
            started_ns = self.sim_time.published_back(published_ns, clocks)
            self._cut(published_ns if started_ns is None else started_ns,
                      f'the run counter of the diagnostics went from {self.run} to {run}')
            return False
        self._last_status_key = key
        self.sim_counts = published_counts(values)
        if self._baseline is None:
            self._set_baseline(published_ns, run)
        else:
            self._written_counted[self.status_topic] += 1
        self._status_published_ns = published_ns
        for topic, later in self._written_later.items():
            counted = bisect_right(later, published_ns)
            self._written_counted[topic] += counted
            del later[:counted]
        return True

    def _counted(self, published_ns: int) -> bool:
        """Whether a message written now counts against the simulator's counts."""
        if self._baseline is not None:
            return published_ns > self._baseline[0]
        # Held for the first diagnostics to decide (``_set_baseline``), within a bound.
        self._held_uncounted += 1
        return self.status_topic in self.feeds and self._held_uncounted <= HELD_UNCOUNTED_LIMIT

    def _set_baseline(self, published_ns: int, run: Optional[str]) -> None:
        """
        Take the first diagnostics of the run recorded as the baseline of the counts.

        A recorder that has the run from its start (it saw the run paused before its first
        tick, or has written every /clock the diagnostics count) must hold every message
        of the simulator's ticks from the first on, those of the first tick too: their
        topics count from 0.  Otherwise (it joined later) and for the latched topics and
        the diagnostics, the counts start at these diagnostics.
        """
        counts = dict(self.sim_counts)
        from_start = self._held_uncounted <= HELD_UNCOUNTED_LIMIT and (
            run in self._unstarted_runs or self._clocks_written == counts.get(self.clock_topic))
        for topic, later in self._written_later.items():
            feed = self.feeds[topic]
            if from_start and feed.single_publisher and not feed.latched:
                counts[topic] = 0
            else:
                del later[:bisect_right(later, published_ns)]
        self._baseline = (published_ns, counts)

    def _count_written(self, topic: str, published_ns: int) -> None:
        """Count a message written: at once if the last diagnostics count it, else later."""
        if published_ns <= self._status_published_ns:  # written late, out of order
            self._written_counted[topic] += 1
        else:
            insort(self._written_later[topic], published_ns)

    def _write_before_first_clock(self, run: Optional[str], origin_ns: int) -> None:
        """
        Write what was held from before the first /clock that belongs to ``run``.

        That is its diagnostics, once each, and the latched messages stamped within
        it: from its origin ``origin_ns`` to the first /clock (or its last diagnostics);
        a latched scene of the run the simulator had before is not.
        """
        written = set()
        end_ns = self.first_clock_stamp_ns
        for key, held_run, stamp_ns, data, _ in self._before_first_clock:
            if held_run == run and key not in written:
                self.writer.write(self.status_topic, stamp_ns, data)
                written.add(key)
                end_ns = stamp_ns if self.first_clock_stamp_ns is None else end_ns
        for log_ns, topic, data, own_ns in self._latched_before_first_clock:
            if own_ns is None or (end_ns is not None
                                  and origin_ns - ORIGIN_SLACK_NS <= own_ns <= end_ns):
                self.writer.write(topic, log_ns, data)
        self._before_first_clock.clear()
        self._latched_before_first_clock.clear()

    def _cut(self, published_ns: int, how: str) -> None:
        """Note a new run that began at ``published_ns``: nothing from then is written."""
        if self.cut_ns is None or published_ns < self.cut_ns:
            self.cut_ns = published_ns
        if not self.new_run:
            self.new_run = how

    def _note_event(self, data: bytes) -> None:
        text = TYPESTORE.deserialize_cdr(data, STRING_TYPE).data  # type: ignore[attr-defined]
        if text.startswith(START_EVENT_PREFIX) and not self.custom_data:
            name = text[len(START_EVENT_PREFIX):]
            try:
                self.custom_data = scenario_custom_data(name, '', ())
            except (ConfigError, FileNotFoundError) as error:
                self.log.warning(f'custom_data: scenario {name!r}: {error}')
                self.custom_data = custom_data({'name': name})
            self.writer.set_custom_data(self.custom_data)
        elif text == END_EVENT and self.end_seen_at is None:
            self.end_seen_at = self.clocks.monotonic()
            self.log.info("'end' received: writing what is in flight")

    # ---------------------------------------------------------------- the node's turns

    def progress_due(self) -> Optional[int]:
        """
        Return the sim time (ns) to send on recorder/progress now, if one is due.

        Due when /clock messages were written since the last one sent, ``PROGRESS_TICKS``
        of them or ``PROGRESS_PERIOD_S`` after it; the caller publishes it.
        """
        now = self.clocks.monotonic()
        if (self.clock_stamp_ns is None or self.clock_stamp_ns == self._progress_sent_ns
                or (self._clocks_written - self._progress_clocks < PROGRESS_TICKS
                    and now - self._progress_at < PROGRESS_PERIOD_S)):
            return None
        self._progress_sent_ns, self._progress_at = self.clock_stamp_ns, now
        self._progress_clocks = self._clocks_written
        return self.clock_stamp_ns

    def look_around(self) -> Optional[str]:
        """
        Check the graph for a second simulator, the simulator and the player for life.

        Return why the recording fails (a dead simulator, the player gone while no one
        will resume the simulator), or None.
        """
        publishers = self.graph.count_publishers(self.clock_topic)
        if publishers > 1:
            self._cut(self.clocks.wall_ns(), f'a second publisher of {self.clock_topic} '
                                             'appeared (a second simulator)')
        now = self.clocks.monotonic()
        dead_timeout_s = self.timeouts.dead_s
        silent_s = now - self.last_alive
        if silent_s > dead_timeout_s and not self.new_run:
            return (f'no diagnostics and no {self.clock_topic} from the simulator for '
                    f'{silent_s:.1f} s (dead_timeout_s {dead_timeout_s:g}): it is not running')
        if self.end_seen_at is not None:
            return None
        player = (self.events_topic in self.feeds
                  and self.graph.count_publishers(self.events_topic))
        self.player_seen = self.player_seen or bool(player)
        stopped = (self.sim_state.get(StatusKey.STATE) in RUN_OVER
                   or self.sim_state.get(StatusKey.PAUSED) == 'true')
        if player or not self.player_seen:
            self.player_gone_at = None
            if not player and self.sim_state.get(StatusKey.STATE) in RUN_OVER:
                self.end_seen_at = now  # no player: the bag ends with the run
                self.log.info(f'the run is over ({self.sim_state[StatusKey.STATE]}) '
                              'and no player takes part: writing what is in flight')
        elif not stopped:
            self.player_gone_at = None  # the simulator runs on: someone else drives it
        elif self.player_gone_at is None:
            self.player_gone_at = now
        elif now - self.player_gone_at > dead_timeout_s:
            return (f'the player (the publisher of {self.events_topic}) left the graph '
                    f"before its 'end', and the simulator has been stopped for "
                    f'{now - self.player_gone_at:.1f} s (dead_timeout_s '
                    f'{dead_timeout_s:g}): the run cannot end')
        return None

    def missing_counts(self) -> Dict[str, Tuple[int, int]]:
        """
        Return {topic: (written, published)} where the simulator published more.

        Counted from the first diagnostics written (a recorder that joined late has not
        missed what was published before it) to the last, by publication time.
        """
        if self._baseline is None:
            return {}
        _, first = self._baseline
        written = self._written_counted
        return {topic: (written[topic], count - first.get(topic, 0))
                for topic, count in self.sim_counts.items()
                if topic in written and written[topic] < count - first.get(topic, 0)}

    def scenario_over(self) -> bool:
        """Whether 'end' was seen (or the run is over) and everything in flight is written."""
        if self.end_seen_at is None:
            return False
        now = self.clocks.monotonic()
        if now - self.end_seen_at >= self.timeouts.drain_s:
            return True
        if now - self.last_arrival < self.timeouts.drain_idle_s:
            return False
        self.release(final=True)  # the simulator is paused: no clock will follow
        return not self.missing_counts()

    def finish(self) -> None:
        """Write what is left (everything taken has been handed over); before the close."""
        self.release(final=True)
        if self._before_first_clock and self.run is None:  # no run began: the last one's
            _, run, _, _, origin_ns = self._before_first_clock[-1]
            self._write_before_first_clock(run, origin_ns)
        self.writer.set_custom_data(self.custom_data)

    def report(self, output: Path) -> Ending:
        """Log the counts written and what is missing (the bag closed); return the ending."""
        written = self.writer.counts
        self.log.info(f'wrote {sum(written.values())} messages to {output}: '
                      + ', '.join(f'{topic} {count}' for topic, count in written.items()))
        missing = self.missing_counts()
        if missing:
            self.log.error('fewer messages written than the simulator published: '
                           + ', '.join(f'{topic} {written} of {published}'
                                       for topic, (written, published) in missing.items()))
        if self.new_run:
            return Ending.NEW_RUN
        return Ending.INCOMPLETE if missing else Ending.COMPLETE
