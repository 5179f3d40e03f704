"""
The pace of sim_node's ticks (``herald_sim.runtime.pacer``) on a fake clock: no ROS, no sleeps.

The fake run costs a chosen wall time per tick on the fake clock; the test wakes the
pacer when it likes (late, early, in bursts) and checks the schedule against the
arithmetic of the module docstring: no tick before its wall time (less the allowed
jitter), so that sim time never runs ahead of the real-time factor times wall time;
every due tick run at once unless a batch's bound is reached; batches within their
bound; a recorder never more than a window behind unless it stalled.
"""

from typing import List, Optional, Tuple

from herald_sim.runtime.pacer import (
    CATCH_UP_BATCH_S, EARLY_FRACTION, FREE_RUN_BATCH_S, MATCH_TIMEOUT_S, MIN_TIMER_PERIOD_S,
    Pacer, PACING_STALL_S, RECORDER_WAIT_S, STALL_WARNING)
from herald_sim.runtime.timeline import NANOSECONDS
from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

MS = 1_000_000
WINDOW = 50


class FakeClock:
    """Monotonic nanoseconds that move only when told."""

    def __init__(self) -> None:
        self.ns = 10**12

    def __call__(self) -> int:
        return self.ns

    def advance(self, ns: float) -> None:
        self.ns += round(ns)


class FakeRun:
    """A run of ``length`` ticks (None: endless), each costing ``cost_ns`` of the clock."""

    def __init__(self, clock: FakeClock, cost_ns: int = 0, length: Optional[int] = None,
                 gate_at: Optional[int] = None) -> None:
        self.clock = clock
        self.cost_ns = cost_ns
        self.length = length
        self.gate_at = gate_at
        self.pacer: Optional[Pacer] = None
        self.published: List[Tuple[int, int]] = []
        """(tick, clock when it started) of every tick run."""
        self.recorders = 0
        self.connected = True
        self.awaits_recorders = False
        self.settled = 0
        """How many waits for the subscribers ended."""
        self.timer_restarts = 0
        self.warnings: List[str] = []
        self.on_tick = None

    @property
    def ended(self) -> bool:
        return self.length is not None and len(self.published) >= self.length

    @property
    def next_tick(self) -> int:
        return len(self.published)

    @property
    def tick_index(self) -> int:
        return max(len(self.published) - 1, 0)

    def tick(self) -> None:
        assert not self.ended and self.pacer is not None and self.pacer.running
        self.published.append((self.next_tick, self.clock.ns))
        if self.on_tick is not None:
            self.on_tick(self.next_tick - 1)
        if self.gate_at == self.next_tick - 1:
            self.pacer.set_paused(True, 0)
        self.clock.advance(self.cost_ns)

    def subscribers_connected(self) -> bool:
        return self.connected

    def recorder_count(self) -> int:
        return self.recorders

    def subscribers_settled(self) -> None:
        self.settled += 1

    def restart_timer(self) -> None:
        self.timer_restarts += 1

    def warn(self, text: str) -> None:
        self.warnings.append(text)


def paced(rate_hz: float = 50.0, rtf: float = 1.0, cost_ns: int = 0, **run_options
          ) -> Tuple[Pacer, FakeRun, FakeClock]:
    """Return a pacer of a started run at ``rate_hz`` and ``rtf``, its run and clock."""
    clock = FakeClock()
    run = FakeRun(clock, cost_ns, **run_options)
    pacer = Pacer(run, WINDOW, now_ns=clock)
    run.pacer = pacer
    pacer.set_pace(rate_hz, rtf)
    pacer.start_run(0)
    return pacer, run, clock


# ---------------------------------------------------------------- the wall-clock schedule

@settings(max_examples=150, deadline=None)
@given(rate_hz=st.floats(2.0, 1000.0), rtf=st.floats(0.01, 1000.0),
       cost_fraction=st.floats(0.0, 2.0),
       wakes=st.lists(st.floats(0.0, 5.0), min_size=1, max_size=40))
def test_sim_time_never_runs_ahead_and_every_due_tick_runs(rate_hz, rtf, cost_fraction, wakes):
    """
    Wake-ups at any lateness: no tick early, every due tick run, each call within bound.

    ``wakes`` are the gaps between timer calls in tick periods (0: a burst, 5: very
    late); a tick costs ``cost_fraction`` of a period (over 1: the machine is too slow).
    """
    period_ns = NANOSECONDS / (rate_hz * rtf)
    cost_ns = round(cost_fraction * period_ns)
    pacer, run, clock = paced(rate_hz, rtf, cost_ns)
    start_ns = clock.ns
    late_limit_ns = max(period_ns, MIN_TIMER_PERIOD_S * NANOSECONDS)
    expected_late = 0
    for gap in wakes:
        clock.advance(gap * period_ns)
        before, call_ns = len(run.published), clock.ns
        pacer.run_due()
        for tick, at_ns in run.published[before:]:
            due_ns = start_ns + (tick + 1) * period_ns
            assert at_ns >= due_ns - EARLY_FRACTION * period_ns - 1
            # sim time from the start (tick / rate_hz) <= rtf x wall time
            assert tick / rate_hz <= rtf * (at_ns - start_ns) / NANOSECONDS
            expected_late += at_ns - due_ns > late_limit_ns
        spent_ns = clock.ns - call_ns
        assert spent_ns <= CATCH_UP_BATCH_S * NANOSECONDS + cost_ns  # one tick past the bound
        if spent_ns <= CATCH_UP_BATCH_S * NANOSECONDS:  # not cut short: nothing due is left
            next_due_ns = start_ns + (run.next_tick + 1) * period_ns
            assert clock.ns < next_due_ns - EARLY_FRACTION * period_ns + 1
    assert [tick for tick, _ in run.published] == list(range(len(run.published)))
    assert pacer.timed_ticks == len(run.published)
    assert pacer.late_ticks == pacer.missed_ticks == expected_late
    assert pacer.busy_ns <= clock.ns - start_ns


@pytest.mark.parametrize('rate_hz, rtf', [
    (50.0, 1.0), (50.0, 2.0), (50.0, 0.5), (10.0, 0.1), (200.0, 10.0), (1000.0, 5.0)])
def test_a_timer_on_time_gives_rate_times_rtf_ticks_per_wall_second(rate_hz, rtf):
    """
    10 s of wall time, the timer firing at its period: rate_hz x rtf ticks a second, none late.

    Above 1 kHz of ticks the timer fires every millisecond and runs the several due.
    """
    pacer, run, clock = paced(rate_hz, rtf)
    assert pacer.timer_period_s is not None
    timer_period_ns = round(pacer.timer_period_s * NANOSECONDS)
    wall_s = 10
    clock_at_start = clock.ns
    for _ in range(wall_s * NANOSECONDS // timer_period_ns):
        clock.advance(timer_period_ns)
        pacer.run_due()
    assert clock.ns - clock_at_start == wall_s * NANOSECONDS
    assert len(run.published) == round(rate_hz * rtf * wall_s)
    assert pacer.missed_ticks == 0
    last_stamp_ns = round((len(run.published) - 1) / rate_hz * NANOSECONDS)
    assert pacer.measured_rtf(last_stamp_ns, paused=False) == pytest.approx(
        rtf * (1 - 1 / len(run.published)), rel=1e-3)


def test_on_time_wake_ups_run_one_tick_each_and_miss_none():
    pacer, run, clock = paced(rate_hz=50.0, rtf=1.0, cost_ns=MS)
    for _ in range(100):
        clock.advance(20 * MS - MS)  # the timer fires every period; a tick costs 1 ms
        pacer.run_due()
    assert len(run.published) == 100 and pacer.missed_ticks == 0
    assert pacer.busy_ns == 100 * MS


def test_a_late_wake_up_catches_up_within_the_batch_bound_and_counts_the_misses():
    """1 s late at 1 kHz: the due ticks run in 20 ms batches, the late ones counted."""
    pacer, run, clock = paced(rate_hz=1000.0, rtf=1.0, cost_ns=MS // 10)
    clock.advance(1000 * MS)
    pacer.run_due()
    # Ticks of 0.1 ms run until the call has spent more than 20 ms: 201 of them.
    assert len(run.published) == 201
    pacer.run_due()
    assert len(run.published) == 402
    assert pacer.late_ticks == sum(
        at - (10**12 + (tick + 1) * MS) > MS for tick, at in run.published)
    assert pacer.late_ticks > 150


def test_early_wake_ups_run_nothing_before_the_allowed_jitter():
    pacer, run, clock = paced(rate_hz=10.0, rtf=1.0)  # 100 ms period
    clock.advance(89 * MS)
    pacer.run_due()
    assert not run.published
    clock.advance(1 * MS)  # 90 ms: EARLY_FRACTION of a period before its wall time
    pacer.run_due()
    assert [tick for tick, _ in run.published] == [0]


def test_the_timer_period_is_the_tick_period_but_not_under_a_millisecond():
    pacer, run, _ = paced(rate_hz=50.0, rtf=2.0)
    assert pacer.timer_period_s == pytest.approx(0.01)
    pacer.set_pace(1000.0, 100.0)
    assert pacer.timer_period_s == MIN_TIMER_PERIOD_S
    pacer.set_pace(50.0, 0.0)
    assert pacer.timer_period_s is None and pacer.free_running and pacer.missed_ticks is None


def test_a_change_of_pace_anchors_the_schedule_afresh():
    """After set_pace and anchor, the next tick is one new period from then (no burst)."""
    pacer, run, clock = paced(rate_hz=10.0, rtf=1.0)
    clock.advance(100 * MS)
    pacer.run_due()
    assert len(run.published) == 1
    restarts = run.timer_restarts
    clock.advance(50 * MS)
    pacer.set_pace(10.0, 0.5)  # 200 ms period
    pacer.anchor()
    assert run.timer_restarts == restarts + 1
    clock.advance(170 * MS)
    pacer.run_due()
    assert len(run.published) == 1
    clock.advance(10 * MS)
    pacer.run_due()
    assert len(run.published) == 2


# ---------------------------------------------------------------- free-running batches

@settings(max_examples=200, deadline=None)
@given(cost_us=st.integers(50, 30_000), batches=st.integers(1, 5))
def test_free_running_batches_last_about_a_batch_and_run_back_to_back(cost_us, batches):
    pacer, run, clock = paced(rtf=0.0, cost_ns=cost_us * 1000)
    deadline_ns = FREE_RUN_BATCH_S * NANOSECONDS
    per_batch = -(-deadline_ns // (cost_us * 1000))  # ticks start while before the deadline
    for batch in range(batches):
        start_ns = clock.ns
        pacer.run_batch()
        assert clock.ns - start_ns <= deadline_ns + cost_us * 1000
        assert len(run.published) == (batch + 1) * per_batch
    assert pacer.busy_ns == len(run.published) * cost_us * 1000
    assert pacer.timed_ticks == 0 and pacer.missed_ticks is None


def test_a_batch_ends_with_the_run_and_at_a_gate():
    pacer, run, _ = paced(rtf=0.0, cost_ns=MS // 10, length=7)
    pacer.run_batch()
    assert len(run.published) == 7 and not pacer.running
    pacer.run_batch()
    assert len(run.published) == 7
    pacer, run, _ = paced(rtf=0.0, cost_ns=MS // 10, gate_at=3)
    pacer.run_batch()
    assert len(run.published) == 4 and pacer.paused and not pacer.running


def test_nothing_runs_while_paused_and_a_resumption_starts_the_schedule_from_then():
    pacer, run, clock = paced(rate_hz=10.0, rtf=1.0)
    pacer.set_paused(True, 0)
    clock.advance(10 * NANOSECONDS)
    pacer.run_due()
    pacer.run_batch()
    assert not run.published
    pacer.set_paused(False, 0)
    clock.advance(50 * MS)
    pacer.run_due()
    assert not run.published  # no burst of the ticks 'due' during the pause
    clock.advance(50 * MS)
    pacer.run_due()
    assert len(run.published) == 1 and pacer.missed_ticks == 0


# ---------------------------------------------------------------- recorders and subscribers

@pytest.mark.parametrize('awaits_recorders', [False, True])
def test_the_first_tick_waits_for_the_subscribers_at_most_its_bound(awaits_recorders):
    """MATCH_TIMEOUT_S, or RECORDER_WAIT_S when recorders are awaited; giving way is logged."""
    pacer, run, clock = paced(rtf=0.0, cost_ns=MS)
    run.connected = False
    run.awaits_recorders = awaits_recorders
    bound_s = RECORDER_WAIT_S if awaits_recorders else MATCH_TIMEOUT_S
    clock.advance(bound_s * NANOSECONDS - 1)
    pacer.run_batch()
    assert not run.published and not pacer.may_tick() and run.settled == 0
    assert not run.warnings
    clock.advance(1)
    pacer.run_batch()
    assert run.published and run.settled == 1  # given up waiting: it goes on
    assert len(run.warnings) == 1 and f'{bound_s:g} s' in run.warnings[0]
    # A resumption waits again, and goes as soon as they connect, with no warning.
    pacer.set_paused(True, 0)
    pacer.set_paused(False, 0)
    count = len(run.published)
    pacer.run_batch()
    assert len(run.published) == count
    run.connected = True
    pacer.run_batch()
    assert len(run.published) > count and run.settled == 2 and len(run.warnings) == 1


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(['batch', 'timer', 'report', 'wait']),
                          st.floats(0.0, 1.0)), min_size=1, max_size=80),
       st.sampled_from([0.0, 0.5, 1.0, 10.0, 1000.0]))
def test_a_recorder_holds_the_run_within_a_window_unless_it_stalls(steps, rtf):
    """
    Any interleaving of ticks and progress reports: at most a window (+ the tick going) ahead.

    A report names a tick already published (the recorder writes what it got).  The run
    goes past the window only after the recorder was silent for PACING_STALL_S while the
    run waited, with a warning, and then by one window from there.
    """
    pacer, run, clock = paced(rate_hz=50.0, rtf=rtf, cost_ns=MS)
    run.recorders = 1
    written = [-1]
    last_report_ns = [clock.ns]
    stalls: List[int] = []

    def check(tick: int) -> None:
        if len(run.warnings) > len(stalls):  # let go just now, before this tick
            assert clock.ns - last_report_ns[0] > PACING_STALL_S * NANOSECONDS
            stalls.append(pacer.written_tick)
        assert tick <= max([written[0], *stalls[-1:]]) + WINDOW + 1

    run.on_tick = check
    for action, amount in steps:
        if action == 'batch':
            pacer.run_batch() if pacer.free_running else pacer.run_due()
        elif action == 'timer':
            clock.advance(amount * 0.1 * NANOSECONDS)
            pacer.run_due() if not pacer.free_running else pacer.run_batch()
        elif action == 'report' and run.published:
            tick = round(amount * run.tick_index)
            written[0] = max(written[0], tick)
            last_report_ns[0] = clock.ns
            pacer.recorder_wrote(tick)
        else:
            clock.advance(amount * 2 * PACING_STALL_S * NANOSECONDS)
    assert all(warning == STALL_WARNING for warning in run.warnings)


def test_a_silent_recorder_is_let_go_after_the_stall_time_with_a_warning():
    pacer, run, clock = paced(rtf=0.0, cost_ns=MS // 10)
    run.recorders = 1
    pacer.run_batch()
    assert len(run.published) == WINDOW + 1  # ticks 0 to 50: 50 ahead of 'none written'
    pacer.run_batch()  # the wait starts
    clock.advance(PACING_STALL_S * NANOSECONDS)
    pacer.run_batch()
    assert len(run.published) == WINDOW + 1 and not run.warnings
    clock.advance(1)
    pacer.run_batch()
    assert run.warnings == [STALL_WARNING]
    assert len(run.published) == 2 * WINDOW + 1  # one more window from the stall
    # A report lets it go on at once, by as much as it reports.
    written = run.tick_index - 10
    pacer.recorder_wrote(written)
    pacer.run_batch()
    assert run.tick_index == written + WINDOW + 1


def test_reports_keep_a_slow_recorder_holding_the_run_for_longer_than_the_stall_time():
    pacer, run, clock = paced(rtf=0.0, cost_ns=MS // 10)
    run.recorders = 1
    pacer.run_batch()
    for _ in range(30):  # 3 s of wall time, a report every 0.1 s (nothing new written)
        clock.advance(NANOSECONDS // 10)
        pacer.recorder_wrote(run.tick_index - WINDOW - 1)
        pacer.run_batch()
        assert len(run.published) == WINDOW + 1
    assert not run.warnings


def test_a_held_timer_run_anchors_again_so_that_no_burst_follows():
    """The recorder sets the pace: once it catches up the ticks go at the pace from then."""
    pacer, run, clock = paced(rate_hz=50.0, rtf=1.0)
    run.recorders = 1
    for _ in range(WINDOW + 1):
        clock.advance(20 * MS)
        pacer.run_due()
    assert len(run.published) == WINDOW + 1
    for _ in range(10):  # 0.5 s held (< the stall time)
        clock.advance(50 * MS)
        pacer.run_due()
    assert len(run.published) == WINDOW + 1
    pacer.recorder_wrote(WINDOW)
    clock.advance(10 * MS)  # half a period after the last held call (the anchor)
    pacer.run_due()
    assert len(run.published) == WINDOW + 1
    clock.advance(20 * MS)
    pacer.run_due()
    assert len(run.published) == WINDOW + 2  # one, not the 25 'due' during the hold


# ---------------------------------------------------------------- figures

def test_running_time_leaves_out_pauses_and_the_time_after_the_end():
    pacer, run, clock = paced(rtf=0.0, cost_ns=MS, length=1000)
    clock.advance(2 * NANOSECONDS)
    assert pacer.running_ns() == 2 * NANOSECONDS
    pacer.set_paused(True, 0)
    clock.advance(5 * NANOSECONDS)
    pacer.set_paused(True, 0)  # twice: counted once
    assert pacer.running_ns() == 2 * NANOSECONDS
    pacer.set_paused(False, 0)
    while pacer.running:
        pacer.run_batch()
    pacer.run_ended()
    clock.advance(3 * NANOSECONDS)
    assert pacer.running_ns() == 2 * NANOSECONDS + 1000 * MS


def test_the_measured_real_time_factor_is_sim_time_over_wall_time_since_the_last():
    pacer, run, clock = paced()
    clock.advance(2 * NANOSECONDS)
    assert pacer.measured_rtf(NANOSECONDS, paused=False) == pytest.approx(0.5)
    clock.advance(NANOSECONDS)
    assert pacer.measured_rtf(4 * NANOSECONDS, paused=False) == pytest.approx(3.0)
    assert pacer.measured_rtf(4 * NANOSECONDS, paused=False) is None  # no wall time
    clock.advance(NANOSECONDS)
    assert pacer.measured_rtf(4 * NANOSECONDS, paused=True) is None
    pacer.set_paused(True, 4 * NANOSECONDS)
    clock.advance(10 * NANOSECONDS)
    pacer.set_paused(False, 4 * NANOSECONDS)  # the pause is not in the next figure
    clock.advance(NANOSECONDS)
    assert pacer.measured_rtf(6 * NANOSECONDS, paused=False) == pytest.approx(2.0)


def test_a_new_run_starts_every_figure_from_zero():
    pacer, run, clock = paced(rate_hz=1000.0, cost_ns=MS // 10)
    run.recorders = 1
    clock.advance(100 * MS)
    pacer.run_due()
    pacer.recorder_wrote(3)
    assert pacer.late_ticks and pacer.busy_ns and pacer.lateness_ms() is not None
    pacer.start_run(0)
    assert (pacer.late_ticks, pacer.timed_ticks, pacer.busy_ns, pacer.written_tick,
            pacer.running_ns(), pacer.lateness_ms()) == (0, 0, 0, -1, 0, None)


def test_lateness_statistics_are_those_of_the_ticks_run():
    pacer, run, clock = paced(rate_hz=10.0, rtf=1.0)  # 100 ms period
    for late_ms in (0, 10, 20, 30, 40):
        clock.ns = 10**12 + (len(run.published) + 1) * 100 * MS + late_ms * MS
        pacer.run_due()
    assert len(run.published) == 5
    assert pacer.lateness_ms() == {'samples': 5, 'p50': 20.0, 'p99': pytest.approx(39.6),
                                   'max': 40.0}
