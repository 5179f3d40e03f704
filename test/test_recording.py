"""
The recorder's decisions (``herald_sim.bags.recording.Recording``) without DDS.

Messages are CDR bytes serialized by rosbags (not by the code under test), fed with
the source timestamps and sequence numbers DDS would give; the wall clocks and the
graph are set by the test, so that timeouts are reached without waiting.  Most tests
keep what is written in memory (``MemoryBag``); one writes a real bag and reads it back
with the mcap library.

A stream here: tick k (k >= 1) is published at wall time T0 + k * 10 ms: its /clock
(sim time k * 50 ms), then odom (header stamp k * 50 ms) and heel (no header), then,
at some ticks, the simulator's diagnostics.
"""

import json
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from herald_sim.bags.recording import (
    CLOCK, CLOCK_TIME, Clocks, Ending, Feed, HEADER, PROGRESS_PERIOD_S, PROGRESS_TICKS,
    Recording, SIM_TIME_KEEP, SimTimeLog, SKEW_NS, Timeouts)
from herald_sim.bags.tf import TYPESTORE
from herald_sim.bags.writer import BagWriter
from herald_sim.interface.topics import StatusKey
from herald_sim.runtime.timeline import END_EVENT, NANOSECONDS, START_EVENT_PREFIX
from hypothesis import given, settings, strategies as st
from mcap.reader import make_reader
import numpy as np
import pytest
from rosbags.interfaces import Nodetype

CLOCK_T, ODOM, HEEL, STATUS = '/clock', '/odom', '/heel', '/diagnostics'
SCENE, EVENTS, ROSOUT = '/markers/scene', '/scenario/events', '/rosout'
TYPES = {CLOCK_T: 'rosgraph_msgs/msg/Clock', ODOM: 'nav_msgs/msg/Odometry',
         HEEL: 'std_msgs/msg/Float64', STATUS: 'diagnostic_msgs/msg/DiagnosticArray',
         SCENE: 'visualization_msgs/msg/MarkerArray', EVENTS: 'std_msgs/msg/String',
         ROSOUT: 'rcl_interfaces/msg/Log'}
T0 = 1_766_390_400 * NANOSECONDS
"""Wall time (ns) of the stream's tick 0."""
TICK_WALL_NS = 10_000_000
DT_NS = 50_000_000
US = 1000
BAG = Path('bag')
"""The output the report names (the memory bags have no directory)."""
DTYPES = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'float32': np.float32,
          'float64': np.float64, 'int8': np.int8, 'uint8': np.uint8, 'int16': np.int16,
          'uint16': np.uint16, 'int32': np.int32, 'uint32': np.uint32, 'int64': np.int64,
          'uint64': np.uint64}


# ---------------------------------------------------------------- messages (rosbags)

def default(node: tuple):
    """Return the zero value of a rosbags field type (nested messages filled in)."""
    kind, detail = node
    if kind == Nodetype.BASE:
        name = detail[0]
        return '' if name == 'string' else False if name == 'bool' else DTYPES[name](0)
    if kind == Nodetype.NAME:
        return message(detail)
    element, size = detail
    size = size if kind == Nodetype.ARRAY else 0
    if element[0] == Nodetype.BASE and element[1][0] in DTYPES:
        return np.zeros(size, dtype=DTYPES[element[1][0]])
    return [default(element) for _ in range(size)]


def message(msgtype: str, **fields):
    """Return a rosbags message of ``msgtype``, zero but for ``fields``."""
    _, definitions = TYPESTORE.fielddefs[msgtype]
    return TYPESTORE.types[msgtype](**{
        name: fields[name] if name in fields else default(node)
        for name, node in definitions})


def cdr(msgtype: str, **fields) -> bytes:
    """Return the CDR of a message (little-endian, as rclpy sends it)."""
    return bytes(TYPESTORE.serialize_cdr(message(msgtype, **fields), msgtype))


def ros_time(ns: int):
    """Return builtin_interfaces/Time of ``ns``."""
    sec, nanosec = divmod(ns, NANOSECONDS)
    return message('builtin_interfaces/msg/Time', sec=sec, nanosec=nanosec)


def header(ns: int):
    """Return std_msgs/Header stamped ``ns``."""
    return message('std_msgs/msg/Header', stamp=ros_time(ns), frame_id='odom')


def clock_cdr(ns: int) -> bytes:
    """Return the CDR of /clock at sim time ``ns``."""
    return cdr(TYPES[CLOCK_T], clock=ros_time(ns))


def odom_cdr(ns: int) -> bytes:
    """Return the CDR of an Odometry stamped ``ns``."""
    return cdr(TYPES[ODOM], header=header(ns), child_frame_id='base_link')


def heel_cdr(value: float) -> bytes:
    """Return the CDR of a Float64 heel."""
    return cdr(TYPES[HEEL], data=value)


def status_cdr(ns: int, run: int, published: Dict[str, int], state: str = 'running',
               paused: bool = False) -> bytes:
    """Return the CDR of the simulator's diagnostics stamped ``ns`` (model time = stamp)."""
    values = {StatusKey.RUN: str(run), StatusKey.STATE: state,
              StatusKey.PAUSED: 'true' if paused else 'false',
              StatusKey.MODEL_TIME: f'{ns / NANOSECONDS:.6f}',
              **{StatusKey.PUBLISHED_PREFIX + topic: str(count)
                 for topic, count in published.items()}}
    status = message('diagnostic_msgs/msg/DiagnosticStatus', name='sim_node', values=[
        message('diagnostic_msgs/msg/KeyValue', key=key, value=value)
        for key, value in values.items()])
    return cdr(TYPES[STATUS], header=header(ns), status=[status])


def player_status_cdr(ns: int) -> bytes:
    """Return the CDR of the player's diagnostics (no count of /clock: not the simulator's)."""
    status = message('diagnostic_msgs/msg/DiagnosticStatus', name='scenario_player', values=[
        message('diagnostic_msgs/msg/KeyValue', key='event', value='helm')])
    return cdr(TYPES[STATUS], header=header(ns), status=[status])


def scene_cdr(ns: int) -> bytes:
    """Return the CDR of a one-marker scene stamped ``ns``."""
    return cdr(TYPES[SCENE], markers=[message('visualization_msgs/msg/Marker',
                                              header=header(ns))])


def event_cdr(text: str) -> bytes:
    """Return the CDR of a scenario event."""
    return cdr(TYPES[EVENTS], data=text)


def log_cdr(name: str, wall_ns: int) -> bytes:
    """Return the CDR of a /rosout entry of logger ``name``, stamped (by rcl) ``wall_ns``."""
    return cdr(TYPES[ROSOUT], stamp=ros_time(wall_ns), level=20, name=name, msg='hello')


def decoded(topic: str, data: bytes):
    """Return a written message decoded by rosbags."""
    return TYPESTORE.deserialize_cdr(data, TYPES[topic])


def tick_published_ns(tick: int) -> int:
    """Return the wall time at which tick ``tick``'s /clock is published."""
    return T0 + tick * TICK_WALL_NS


def tick_messages(tick: int) -> List[Tuple[str, bytes, int]]:
    """Return tick ``tick``'s /clock, odom and heel as (topic, CDR, published ns)."""
    at = tick_published_ns(tick)
    return [(CLOCK_T, clock_cdr(tick * DT_NS), at),
            (ODOM, odom_cdr(tick * DT_NS), at + 1 * US),
            (HEEL, heel_cdr(tick / 100), at + 2 * US)]


# ---------------------------------------------------------------- the rig

class MemoryBag:
    """A bag in memory (``BagSink``): what is written, in the order written."""

    def __init__(self) -> None:
        self.records: List[Tuple[str, int, bytes, Optional[int]]] = []
        self.counts: Dict[str, int] = {}
        self.custom_data: Dict[str, str] = {}

    def write(self, topic: str, stamp_ns: int, data: bytes,
              publish_ns: Optional[int] = None) -> None:
        self.records.append((topic, stamp_ns, data, publish_ns))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def set_custom_data(self, data: Dict[str, str]) -> None:
        self.custom_data.update(data)

    def stamps(self, topic: str) -> List[int]:
        """Return the log times written on ``topic``, in the order written."""
        return [stamp for name, stamp, _, _ in self.records if name == topic]


class Graph:
    """The ROS graph: publishers per topic, set by the test (one simulator to start)."""

    def __init__(self) -> None:
        self.publishers: Dict[str, int] = {CLOCK_T: 1}

    def count_publishers(self, topic: str) -> int:
        return self.publishers.get(topic, 0)


class Log:
    """A logger keeping the levels of what it was told (the texts are not tested)."""

    def __init__(self) -> None:
        self.levels: List[str] = []

    def info(self, message: str) -> None:
        self.levels.append('info')

    def warning(self, message: str) -> None:
        self.levels.append('warning')

    def error(self, message: str) -> None:
        self.levels.append('error')


class Rig:
    """A recording of the test topics, with the wall clocks in the test's hands."""

    def __init__(self, bag=None, scenario_data: Optional[Dict[str, str]] = None,
                 timeouts: Timeouts = Timeouts(dead_s=10.0, drain_idle_s=0.5, drain_s=10.0)):
        self.bag = bag if bag is not None else MemoryBag()
        self.graph, self.log = Graph(), Log()
        self.monotonic_s = 1000.0
        self.wall_ns = T0
        self.sequences: Dict[str, int] = {}
        self.feeds = [Feed(CLOCK_T, TYPES[CLOCK_T], CLOCK, single_publisher=True),
                      Feed(ODOM, TYPES[ODOM], HEADER, single_publisher=True),
                      Feed(HEEL, TYPES[HEEL], CLOCK_TIME, single_publisher=True),
                      Feed(STATUS, TYPES[STATUS], HEADER),
                      Feed(SCENE, TYPES[SCENE], CLOCK_TIME, single_publisher=True,
                           latched=True),
                      Feed(EVENTS, TYPES[EVENTS], CLOCK_TIME),
                      Feed(ROSOUT, TYPES[ROSOUT], CLOCK_TIME)]
        self.recording = Recording(
            self.bag, self.feeds, CLOCK_T, STATUS, EVENTS, self.graph, self.log,
            timeouts, Clocks(lambda: self.monotonic_s, lambda: self.wall_ns),
            scenario_data)

    def arrive(self, topic: str, data: bytes, published_ns: int,
               sequence: Optional[int] = None) -> None:
        """Hand a message over, numbered in its topic's order unless ``sequence``."""
        if sequence is None:
            sequence = self.sequences.get(topic, 0) + 1
        self.sequences[topic] = sequence
        self.wall_ns = max(self.wall_ns, published_ns)
        self.recording.arrive(topic, data, published_ns, sequence)

    def tick(self, tick: int, status_run: Optional[int] = None, **status) -> None:
        """Publish tick ``tick`` (and the simulator's diagnostics if ``status_run``)."""
        for topic, data, at in tick_messages(tick):
            self.arrive(topic, data, at)
        if status_run is not None:
            self.status(tick, status_run, **status)

    def status(self, tick: int, run: int, statuses: int = 1, clocks: Optional[int] = None,
               **kwargs) -> None:
        """Publish the simulator's diagnostics at ``tick`` (its ``statuses``-th)."""
        counts = dict.fromkeys((CLOCK_T, ODOM, HEEL), tick if clocks is None else clocks)
        counts[STATUS] = statuses
        self.arrive(STATUS, status_cdr(tick * DT_NS, run, counts, **kwargs),
                    tick_published_ns(tick) + 3 * US)

    def release(self) -> None:
        """Write what is due (the node does so after each batch)."""
        self.recording.release()

    def later(self, seconds: float) -> None:
        """Let ``seconds`` of wall time pass."""
        self.monotonic_s += seconds
        self.wall_ns += round(seconds * NANOSECONDS)


def written_topics(bag: MemoryBag) -> List[str]:
    return [topic for topic, _, _, _ in bag.records]


# ---------------------------------------------------------------- order and stamps

def test_messages_are_written_in_publishing_order_when_they_arrive_out_of_order():
    """Heel before odom, a clock before the tick before it: the bag has the publishing order."""
    rig = Rig()
    one, two, three = (tick_messages(tick) for tick in (1, 2, 3))
    for topic, data, at in [two[0], one[2], one[0], two[2], one[1], two[1], three[0]]:
        rig.arrive(topic, data, at)
    rig.release()
    assert written_topics(rig.bag) == [CLOCK_T, ODOM, HEEL] * 2  # tick 3's clock is held
    assert rig.bag.stamps(CLOCK_T) == [50_000_000, 100_000_000]
    assert rig.bag.stamps(HEEL) == [50_000_000, 100_000_000]
    assert [decoded(HEEL, data).data for topic, _, data, _ in rig.bag.records
            if topic == HEEL] == [0.01, 0.02]


@st.composite
def interleavings(draw, ticks: int = 4):
    """Draw the messages of ``ticks`` ticks in an arrival order (each topic in its order)."""
    by_topic: Dict[str, list] = {}
    for tick in range(1, ticks + 1):
        for topic, data, at in tick_messages(tick):
            by_topic.setdefault(topic, []).append((topic, data, at, tick))
    slots = draw(st.permutations([topic for topic, queue in by_topic.items()
                                  for _ in queue]))
    order = [by_topic[topic].pop(0) for topic in slots]
    releases = draw(st.lists(st.booleans(), min_size=len(order), max_size=len(order)))
    return order, releases


@settings(max_examples=60, deadline=None)
@given(interleavings())
def test_any_arrival_order_gives_each_message_its_ticks_sim_time(arrival):
    """Written once each, stamped with their tick's sim time, whatever the order and batches."""
    order, releases = arrival
    rig = Rig()
    for (topic, data, at, _), release in zip(order, releases):
        rig.arrive(topic, data, at)
        if release:
            rig.release()
    rig.arrive(*tick_messages(5)[0])
    rig.release()
    published = {data: at for _, data, at, _ in order}
    expected = sorted((at, topic, tick * DT_NS) for topic, _, at, tick in order)
    written = sorted((published[data], topic, stamp) for topic, stamp, data, _ in rig.bag.records)
    assert written == expected
    if not any(releases):  # one batch: the publishing order itself
        assert written_topics(rig.bag) == [topic for _, topic, _ in expected]


def test_a_message_after_the_newest_clock_is_held_until_it_is_skew_old():
    """Held while younger than SKEW_S (a later clock may still come), then written."""
    rig = Rig()
    clock, odom, _ = tick_messages(1)
    rig.arrive(*clock)
    rig.arrive(*odom)
    rig.wall_ns = clock[2] + SKEW_NS - 1
    rig.release()
    assert rig.bag.records == []
    rig.wall_ns = odom[2] + SKEW_NS - 1  # the clock 1 us older than odom: it is due
    rig.release()
    assert written_topics(rig.bag) == [CLOCK_T]
    rig.wall_ns = odom[2] + SKEW_NS + 1
    rig.release()
    assert written_topics(rig.bag) == [CLOCK_T, ODOM]
    assert rig.bag.stamps(ODOM) == [50_000_000]


def test_nothing_is_written_before_a_clock_arrives_however_old():
    """Without a clock the sim time of header-less messages is unknown: all wait."""
    rig = Rig()
    rig.arrive(HEEL, heel_cdr(0.5), T0)
    rig.later(60.0)
    rig.release()
    assert rig.bag.records == []
    rig.tick(1)
    rig.tick(2)
    rig.release()  # all of it: a minute old by the wall clock
    assert rig.bag.stamps(HEEL) == [50_000_000, 50_000_000, 100_000_000]  # the early one:
    # the first clock's


def test_stamps_are_the_header_or_the_last_clock_published_before():
    """Odom keeps its header stamp; heel takes its clock's, also when it comes late."""
    rig = Rig()
    rig.arrive(CLOCK_T, clock_cdr(50_000_000), tick_published_ns(1))
    rig.arrive(ODOM, odom_cdr(123_456_789), tick_published_ns(1) + US)
    late_heel = (HEEL, heel_cdr(0.01), tick_published_ns(1) + 2 * US)
    for tick in (2, 3, 4):
        rig.arrive(CLOCK_T, clock_cdr(tick * DT_NS), tick_published_ns(tick))
        rig.release()
    rig.arrive(*late_heel)  # after clocks 2 and 3 were written
    rig.wall_ns += SKEW_NS + 1
    rig.release()
    assert rig.bag.stamps(ODOM) == [123_456_789]
    assert rig.bag.stamps(CLOCK_T) == [50_000_000, 100_000_000, 150_000_000, 200_000_000]
    assert rig.bag.stamps(HEEL) == [50_000_000]


def test_the_sim_time_log_forgets_old_clocks_in_blocks():
    """2 * SIM_TIME_KEEP + 1 clocks leave the newest SIM_TIME_KEEP + 1."""
    log = SimTimeLog()
    assert log.stamp_at(T0) == 0
    for index in range(2 * SIM_TIME_KEEP + 1):
        log.add_clock(T0 + index * 10, index * DT_NS)
    assert len(log.published_ns) == SIM_TIME_KEEP + 1
    assert log.stamp_at(T0) == SIM_TIME_KEEP * DT_NS  # before the oldest kept: the oldest
    assert log.stamp_at(T0 + 2 * SIM_TIME_KEEP * 10 + 5) == 2 * SIM_TIME_KEEP * DT_NS
    assert log.published_back(T0 + 2 * SIM_TIME_KEEP * 10, 3) == T0 + (2 * SIM_TIME_KEEP - 3) * 10
    assert log.published_back(T0, 1) is None


# ---------------------------------------------------------------- /rosout

def test_rosout_entries_of_the_herald_nodes_get_sim_time_and_keep_their_wall_time():
    """Of four loggers the three herald nodes' entries; stamp sim time, publish time wall."""
    rig = Rig()
    rig.tick(1)
    names = ['ns.sim_node', 'rviz2', 'scenario_player', 'ns.recorder_helper', 'recorder']
    for index, name in enumerate(names):
        at = tick_published_ns(1) + (10 + index) * US
        rig.arrive(ROSOUT, log_cdr(name, at - 500 * US), at)
    rig.tick(2)
    rig.release()
    entries = [(decoded(ROSOUT, data), stamp, publish)
               for topic, stamp, data, publish in rig.bag.records if topic == ROSOUT]
    assert [entry.name for entry, _, _ in entries] == ['ns.sim_node', 'scenario_player',
                                                       'recorder']
    assert [stamp for _, stamp, _ in entries] == [50_000_000] * 3
    assert [(entry.stamp.sec, entry.stamp.nanosec)
            for entry, _, _ in entries] == [(0, 50_000_000)] * 3
    assert [publish for _, _, publish in entries] == [
        tick_published_ns(1) + (10 + index) * US - 500 * US for index in (0, 2, 4)]


def test_a_real_bag_holds_the_sim_time_log_time_and_the_wall_publish_time(tmp_path):
    """Read back by the mcap library: /rosout log time sim, publish time rcl's wall stamp."""
    writer = BagWriter(tmp_path / 'bag')
    writer.start()
    for topic, msgtype in TYPES.items():
        writer.add_topic(topic, msgtype, [])
    rig = Rig(bag=writer)
    rig.tick(1, status_run=1)
    rig.arrive(ROSOUT, log_cdr('sim_node', T0 + 12_345_678), tick_published_ns(1) + 10 * US)
    rig.tick(2, status_run=1, statuses=2)
    rig.recording.finish()
    writer.close()
    assert rig.recording.report(tmp_path / 'bag') == Ending.COMPLETE
    with open(next((tmp_path / 'bag').glob('*.mcap')), 'rb') as stream:
        records = [(channel.topic, record.log_time, record.publish_time)
                   for _, channel, record in make_reader(stream).iter_messages()]
    assert (ROSOUT, 50_000_000, T0 + 12_345_678) in records
    assert sorted(r for r in records if r[0] == CLOCK_T) == [
        (CLOCK_T, 50_000_000, 50_000_000), (CLOCK_T, 100_000_000, 100_000_000)]
    assert len(records) == 2 * 3 + 2 + 1


# ---------------------------------------------------------------- diagnostics

def test_a_repeated_diagnostics_message_is_written_once():
    """A paused simulator repeats its diagnostics: one written, before or after the repeat."""
    rig = Rig()
    rig.tick(1, status_run=1, paused=True)
    rig.status(1, run=1, paused=True)  # a repeat in the same batch
    rig.wall_ns += SKEW_NS + 1
    rig.release()
    for _ in range(3):  # repeats after it was written
        rig.later(2.0)
        rig.status(1, run=1, paused=True)
        rig.release()
    assert rig.bag.counts[STATUS] == 1
    assert rig.bag.stamps(STATUS) == [50_000_000]


def test_diagnostics_without_the_simulators_entry_are_written_as_they_come():
    """The player's diagnostics: written, no sign of life, no effect on the counts."""
    rig = Rig()
    rig.tick(1, status_run=1)
    rig.arrive(STATUS, player_status_cdr(50_000_000), tick_published_ns(1) + 5 * US)
    rig.tick(2, status_run=1, statuses=2)
    rig.recording.finish()
    assert rig.bag.counts[STATUS] == 3
    assert rig.recording.missing_counts() == {}


def test_only_the_recorded_runs_diagnostics_and_scene_from_before_the_first_clock():
    """Run 1's status and scene (latched, before a reset) are left out; run 2's written."""
    rig = Rig()
    early = T0 - NANOSECONDS
    rig.arrive(STATUS, status_cdr(30 * NANOSECONDS, 1, {CLOCK_T: 600, STATUS: 31}), early)
    rig.arrive(SCENE, scene_cdr(30 * NANOSECONDS), early + US)
    rig.arrive(STATUS, status_cdr(0, 2, {CLOCK_T: 0, STATUS: 1}, paused=True), early + 2 * US)
    rig.arrive(SCENE, scene_cdr(0), early + 3 * US)
    rig.tick(1, status_run=2, statuses=2)
    rig.tick(2)
    rig.release()
    assert rig.bag.stamps(STATUS) == [0, 50_000_000]
    scenes = [decoded(SCENE, data).markers[0].header.stamp.sec
              for topic, _, data, _ in rig.bag.records if topic == SCENE]
    assert scenes == [0]
    assert rig.bag.stamps(SCENE) == [50_000_000]  # log time: the first clock's


def test_a_recording_without_any_clock_keeps_the_last_runs_diagnostics():
    """No tick came (the simulator stayed paused): its paused status is the bag."""
    rig = Rig()
    rig.arrive(STATUS, status_cdr(10 * NANOSECONDS, 1, {CLOCK_T: 200, STATUS: 11}), T0)
    rig.arrive(STATUS, status_cdr(0, 2, {CLOCK_T: 0, STATUS: 1}, paused=True), T0 + US)
    rig.recording.finish()
    assert rig.bag.stamps(STATUS) == [0]
    values = {pair.key: pair.value
              for pair in decoded(STATUS, rig.bag.records[0][2]).status[0].values}
    assert values[StatusKey.RUN] == '2'


# ---------------------------------------------------------------- drops

def late_joiner(drop_odom_at: Optional[int] = None) -> Rig:
    """Record ticks 101-105 of a run, joined late (5 statuses were out before)."""
    rig = Rig()
    for tick in range(101, 106):
        for topic, data, at in tick_messages(tick):
            if not (topic == ODOM and tick == drop_odom_at):
                rig.arrive(topic, data, at, sequence=tick)
        if tick in (101, 105):
            rig.status(tick, run=1, statuses=5 if tick == 101 else 6)
    rig.wall_ns += SKEW_NS + 1
    rig.release()
    return rig


def test_a_late_recorder_has_missed_nothing_of_what_came_before_it():
    """Counts from the first status: 4 ticks and 1 status published after it, all written."""
    rig = late_joiner()
    assert rig.recording.missing_counts() == {}
    rig.recording.finish()
    assert rig.recording.report(BAG) == Ending.COMPLETE
    assert rig.log.levels.count('error') == 0


def test_a_message_lost_on_the_way_makes_the_bag_incomplete():
    """Odom of tick 103 lost: 3 of 4 written; a sequence gap logged, no new run."""
    rig = late_joiner(drop_odom_at=103)
    assert rig.recording.missing_counts() == {ODOM: (3, 4)}
    assert rig.log.levels.count('error') == 1  # the gap in odom's sequence numbers
    assert rig.recording.new_run == ''
    rig.recording.finish()
    assert rig.recording.report(BAG) == Ending.INCOMPLETE


JOINED_AFTER = 10
"""Ticks of the run before the recorder of ``stopped_mid_run`` joined."""


def stopped_mid_run(drop_odom_at: Optional[int] = None, late_odom_from: Optional[int] = None,
                    ticks: int = 6) -> Rig:
    """
    Record ticks 1-``ticks`` of a run joined late, statuses at ticks 1 and 3 only; stop.

    The recorder joined after ``JOINED_AFTER`` ticks; it stops as on a SIGINT.  Odom of
    ``drop_odom_at`` is lost; odom from ``late_odom_from`` on arrives (in its order)
    after everything else is written.
    """
    rig = Rig()
    late = []
    for tick in range(1, ticks + 1):
        for topic, data, at in tick_messages(tick):
            if topic == ODOM and late_odom_from is not None and tick >= late_odom_from:
                late.append((topic, data, at, tick))
            elif topic != ODOM or tick != drop_odom_at:
                rig.arrive(topic, data, at, sequence=tick)
        if tick in (1, 3):
            rig.status(tick, run=1, statuses=tick // 2 + 1, clocks=JOINED_AFTER + tick)
        rig.release()
    rig.wall_ns += SKEW_NS + 1
    rig.release()
    for topic, data, at, tick in late:
        rig.arrive(topic, data, at, sequence=tick)
    rig.recording.finish()
    return rig


def test_a_loss_before_the_last_status_is_not_made_up_by_the_ticks_after_it():
    """
    Odom of tick 3 lost; ticks 4-6 follow the last status (tick 3), none after them.

    The last status counts odom of ticks 2-3 after the first: 1 of 2 written, however many
    odom messages of ticks 4-6 (3) were written too.
    """
    rig = stopped_mid_run(drop_odom_at=3)
    assert rig.bag.counts[ODOM] == 5
    assert rig.recording.missing_counts() == {ODOM: (1, 2)}
    assert rig.recording.report(BAG) == Ending.INCOMPLETE


@pytest.mark.parametrize('saw_it_paused', [False, True])
def test_a_recorder_with_the_run_from_its_start_counts_a_first_tick_lost(saw_it_paused):
    """
    The first tick's odom lost (the first diagnostics count it): missing, 2 of 3 written.

    The recorder has the run from its start because every /clock the diagnostics count
    is written, or because it saw the run paused before its first tick (then even a lost
    first /clock counts).
    """
    rig = Rig()
    if saw_it_paused:
        rig.status(0, run=1, clocks=0)
    for tick in (1, 2, 3):
        for topic, data, at in tick_messages(tick):
            if not (tick == 1 and topic in (ODOM, *[CLOCK_T] * saw_it_paused)):
                rig.arrive(topic, data, at, sequence=tick)
        rig.status(tick, run=1, statuses=tick + saw_it_paused)
        rig.release()
    rig.wall_ns += SKEW_NS + 1
    rig.release()
    rig.recording.finish()
    lost = {ODOM: (2, 3), **({CLOCK_T: (2, 3)} if saw_it_paused else {})}
    assert rig.recording.missing_counts() == lost
    assert rig.recording.report(BAG) == Ending.INCOMPLETE


def test_ticks_after_the_last_status_without_a_loss_leave_the_bag_complete():
    """6 ticks written, the last status (tick 3) counts 3: complete, nothing missing."""
    rig = stopped_mid_run()
    assert rig.bag.counts == {CLOCK_T: 6, ODOM: 6, HEEL: 6, STATUS: 2}
    assert rig.recording.missing_counts() == {}
    assert rig.recording.report(BAG) == Ending.COMPLETE


def test_messages_written_after_the_status_that_counts_them_are_counted():
    """Odom of ticks 2-6 arrives after the status of tick 3 was written: 2 of 2, complete."""
    rig = stopped_mid_run(late_odom_from=2)
    assert written_topics(rig.bag)[-5:] == [ODOM] * 5  # written last, out of order
    assert rig.bag.stamps(ODOM) == [tick * DT_NS for tick in range(1, 7)]
    assert rig.recording.missing_counts() == {}
    assert rig.recording.report(BAG) == Ending.COMPLETE


# ---------------------------------------------------------------- new runs

def test_clock_going_back_ends_the_bag_before_the_new_run():
    """A reset: /clock from 0.05 s again; the bag holds run 1's ticks 1-3 and nothing after."""
    rig = Rig()
    for tick in (1, 2, 3):
        rig.tick(tick)
    reset = tick_published_ns(4)
    rig.arrive(CLOCK_T, clock_cdr(DT_NS), reset, sequence=4)
    rig.arrive(HEEL, heel_cdr(0.0), reset + 2 * US, sequence=4)
    rig.arrive(CLOCK_T, clock_cdr(2 * DT_NS), reset + TICK_WALL_NS, sequence=5)
    rig.release()
    assert rig.bag.stamps(CLOCK_T) == [50_000_000, 100_000_000, 150_000_000]
    assert rig.bag.counts[HEEL] == 3
    assert rig.recording.cut_ns == reset
    rig.recording.finish()
    assert rig.recording.report(BAG) == Ending.NEW_RUN


def test_a_new_run_counter_ends_the_bag_at_the_new_runs_diagnostics():
    """A reload that starts at 100 s: no clock goes back, the run counter tells."""
    rig = Rig()
    rig.tick(1, status_run=1)
    rig.tick(2)
    reload_at = tick_published_ns(3)
    rig.arrive(STATUS, status_cdr(100 * NANOSECONDS, 2, {CLOCK_T: 0, STATUS: 1}), reload_at)
    rig.arrive(CLOCK_T, clock_cdr(100 * NANOSECONDS + DT_NS), reload_at + TICK_WALL_NS,
               sequence=3)
    rig.arrive(CLOCK_T, clock_cdr(100 * NANOSECONDS + 2 * DT_NS), reload_at + 2 * TICK_WALL_NS,
               sequence=4)
    rig.release()
    rig.recording.finish()
    assert rig.bag.stamps(CLOCK_T) == [50_000_000, 100_000_000]
    assert rig.bag.stamps(STATUS) == [50_000_000]
    assert rig.recording.cut_ns == reload_at
    assert rig.recording.report(BAG) == Ending.NEW_RUN


def test_a_sequence_number_going_back_is_a_second_publisher():
    """Odom numbered 1 again after 2: a second simulator's publisher; cut at that message."""
    rig = Rig()
    rig.tick(1)
    rig.tick(2)
    second = tick_published_ns(2) + 5 * US
    rig.arrive(ODOM, odom_cdr(DT_NS), second, sequence=1)
    rig.tick(3)
    rig.release()
    assert rig.recording.cut_ns == second
    assert rig.bag.counts[ODOM] == 2


def test_a_second_clock_publisher_in_the_graph_cuts_the_bag_at_once():
    """Seen in the graph at wall time w: nothing published from w on is written."""
    rig = Rig()
    rig.tick(1)
    rig.tick(2)
    rig.graph.publishers[CLOCK_T] = 2
    rig.wall_ns = tick_published_ns(2) + 5 * US
    assert rig.recording.look_around() is None  # not a failure: a new run
    rig.tick(3)
    rig.tick(4)
    rig.recording.finish()
    assert rig.bag.stamps(CLOCK_T) == [50_000_000, 100_000_000]
    assert rig.recording.report(BAG) == Ending.NEW_RUN


# ---------------------------------------------------------------- the end

def test_the_bag_ends_after_end_once_nothing_arrived_for_drain_idle():
    """'end' written: over once 0.5 s passed without a message, not before."""
    rig = Rig()
    rig.tick(1, status_run=1)
    rig.arrive(EVENTS, event_cdr(END_EVENT), tick_published_ns(1) + 10 * US)
    rig.tick(2, status_run=1, statuses=2)
    rig.tick(3)
    rig.release()
    assert rig.recording.end_seen_at == rig.monotonic_s
    rig.later(0.4)
    assert not rig.recording.scenario_over()
    rig.later(0.2)
    assert rig.recording.scenario_over()
    rig.recording.finish()
    assert rig.bag.stamps(CLOCK_T) == [50_000_000, 100_000_000, 150_000_000]
    assert rig.recording.report(BAG) == Ending.COMPLETE


def test_the_bag_ends_drain_timeout_after_end_with_messages_missing():
    """
    Missing messages keep it open until drain_timeout_s (10 s), then it is incomplete.

    The recorder has the run from its first tick: of the 3 ticks the last diagnostics
    count, 2 are written.
    """
    rig = Rig()
    rig.tick(1, status_run=1)
    rig.arrive(EVENTS, event_cdr(END_EVENT), tick_published_ns(1) + 10 * US)
    rig.tick(2, status_run=1, statuses=2, clocks=3)  # says 3 ticks: one never comes
    rig.wall_ns += SKEW_NS + 1
    rig.release()
    rig.later(1.0)
    assert not rig.recording.scenario_over()
    assert rig.recording.missing_counts() == {topic: (2, 3) for topic in (CLOCK_T, ODOM, HEEL)}
    rig.later(9.0)
    assert rig.recording.scenario_over()
    rig.recording.finish()
    assert rig.recording.report(BAG) == Ending.INCOMPLETE


def test_a_silent_simulator_is_dead_after_dead_timeout():
    """No clock, no diagnostics: alive at 9.9 s, dead at 10.1 s."""
    rig = Rig()
    rig.tick(1, status_run=1)
    rig.later(9.9)
    assert rig.recording.look_around() is None
    rig.later(0.2)
    assert rig.recording.look_around() is not None


def test_a_paused_simulator_repeating_its_diagnostics_is_alive():
    """Repeats every 2 s for 30 s: never dead, and written once."""
    rig = Rig()
    rig.tick(1, status_run=1, paused=True)
    for _ in range(15):
        rig.later(2.0)
        rig.status(1, run=1, paused=True)
        assert rig.recording.look_around() is None
    rig.release()
    assert rig.bag.counts[STATUS] == 1


def test_the_player_gone_while_the_simulator_is_paused_fails_after_dead_timeout():
    """The player left before 'end', the simulator paused: 10 s later no one will resume it."""
    rig = Rig()
    rig.graph.publishers[EVENTS] = 1
    rig.tick(1, status_run=1)
    assert rig.recording.look_around() is None
    rig.status(1, run=1, statuses=2, paused=True)
    rig.graph.publishers[EVENTS] = 0
    for _ in range(5):  # 10 s, the simulator repeating its status
        assert rig.recording.look_around() is None
        rig.later(2.0)
        rig.status(1, run=1, statuses=2, paused=True)
    rig.later(0.5)
    assert rig.recording.look_around() is not None


def test_the_player_gone_while_the_simulator_runs_is_no_failure():
    """Someone else drives the simulator: it runs on, ticks keep coming."""
    rig = Rig()
    rig.graph.publishers[EVENTS] = 1
    rig.tick(1, status_run=1)
    rig.recording.look_around()
    rig.graph.publishers[EVENTS] = 0
    for tick in range(2, 40):
        rig.later(1.0)
        rig.tick(tick)
        assert rig.recording.look_around() is None
    assert rig.recording.player_gone_at is None


def test_without_a_player_the_bag_ends_with_the_run():
    """No publisher of events ever: a capsized status ends it, complete."""
    rig = Rig()
    rig.tick(1, status_run=1)
    rig.tick(2, status_run=1, statuses=2, state='capsized')
    assert rig.recording.look_around() is None
    assert rig.recording.end_seen_at == rig.monotonic_s
    rig.later(0.6)
    assert rig.recording.scenario_over()
    rig.recording.finish()
    assert rig.bag.stamps(STATUS) == [50_000_000, 100_000_000]
    assert rig.recording.report(BAG) == Ending.COMPLETE


def test_with_a_player_the_run_over_waits_for_its_end():
    """A player takes part: the capsized status does not end the bag, 'end' does."""
    rig = Rig()
    rig.graph.publishers[EVENTS] = 1
    rig.tick(1, status_run=1)
    rig.tick(2, status_run=1, statuses=2, state='capsized')
    rig.recording.look_around()
    assert rig.recording.end_seen_at is None


# ---------------------------------------------------------------- progress, custom data

def test_progress_goes_out_at_a_period_or_after_progress_ticks_clocks():
    """The newest sim time written: at once, then after PROGRESS_TICKS clocks or the period."""
    rig = Rig()
    assert rig.recording.progress_due() is None  # nothing written
    rig.tick(1)
    rig.tick(2)
    rig.release()
    assert rig.recording.progress_due() == 50_000_000
    assert rig.recording.progress_due() is None  # nothing new
    for tick in range(3, 2 + PROGRESS_TICKS):
        rig.tick(tick)
        rig.release()
    assert rig.recording.progress_due() is None  # 19 clocks later, no time passed
    rig.tick(2 + PROGRESS_TICKS)
    rig.release()
    assert rig.recording.progress_due() == (1 + PROGRESS_TICKS) * DT_NS
    rig.tick(3 + PROGRESS_TICKS)
    rig.release()
    assert rig.recording.progress_due() is None  # 1 clock, no time passed
    rig.later(PROGRESS_PERIOD_S + 0.001)
    assert rig.recording.progress_due() == (2 + PROGRESS_TICKS) * DT_NS


def test_the_start_event_gives_the_bags_custom_data():
    """'start accident1987': the scenario's resolved setup, as the simulator has it."""
    rig = Rig()
    rig.tick(1)
    rig.arrive(EVENTS, event_cdr(START_EVENT_PREFIX + 'accident1987'),
               tick_published_ns(1) + 10 * US)
    rig.tick(2)
    rig.release()
    setup = json.loads(rig.bag.custom_data['herald_sim.scenario_setup'])
    assert rig.bag.custom_data['herald_sim.scenario'] == 'accident1987'
    assert setup['name'] == 'accident1987'


def test_an_unknown_scenario_in_the_start_event_leaves_its_name_and_a_warning():
    """'start no_such_scenario': a warning, the name alone in the custom_data."""
    rig = Rig()
    rig.tick(1)
    rig.arrive(EVENTS, event_cdr(START_EVENT_PREFIX + 'no_such_scenario'),
               tick_published_ns(1) + 10 * US)
    rig.tick(2)
    rig.release()
    assert rig.bag.custom_data['herald_sim.scenario'] == 'no_such_scenario'
    assert json.loads(rig.bag.custom_data['herald_sim.scenario_setup']) == {
        'name': 'no_such_scenario'}
    assert rig.log.levels == ['warning']


def test_a_scenario_given_as_a_parameter_is_kept_at_the_start_event():
    """The recorder's scenario parameter wins over the player's 'start'."""
    given = {'herald_sim.scenario': 'run02'}
    rig = Rig(scenario_data=given)
    rig.tick(1)
    rig.arrive(EVENTS, event_cdr(START_EVENT_PREFIX + 'accident1987'),
               tick_published_ns(1) + 10 * US)
    rig.tick(2)
    rig.recording.finish()
    assert rig.bag.custom_data == given


@pytest.mark.parametrize('topic', [ODOM, HEEL])
def test_a_gap_in_sequence_numbers_is_a_loss_not_a_new_run(topic):
    """Numbers 1, 2, 5 from one publisher: 2 lost, logged; the recording goes on."""
    rig = Rig()
    for tick, sequence in ((1, 1), (2, 2), (3, 5)):
        for name, data, at in tick_messages(tick):
            rig.arrive(name, data, at, sequence=sequence if name == topic else tick)
    rig.tick(4)
    rig.release()
    assert rig.log.levels == ['error']
    assert rig.recording.new_run == ''
    assert rig.bag.counts[topic] == 3
