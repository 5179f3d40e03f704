"""
When the ticks of a live run go: the pace of ``sim_node``, on an injected clock.

With a real-time factor > 0 the ticks have wall times on a schedule anchored at the
last start, resumption or change of pace (tick ``k`` after the anchor is due ``k + 1``
tick periods after it, a period being ``1 / (rate_hz * real_time_factor)`` of wall time):
a call of ``run_due`` (the node's wall-clock timer) runs every tick whose wall time has
come, at most ``EARLY_FRACTION`` of a period early, and counts as missed those more than
a period (and ``MIN_TIMER_PERIOD_S``) late; it gives the executor back after
``CATCH_UP_BATCH_S``.  Free-running (factor 0), ``run_batch`` runs ticks back to back for
``FREE_RUN_BATCH_S``.  Either way no tick goes while a recorder that reports its progress
is more than a pacing window behind (unless it has been silent for ``PACING_STALL_S``),
nor, after a start or a resumption, before the subscribers are connected (at most
``MATCH_TIMEOUT_S``, or ``RECORDER_WAIT_S`` when the run awaits recorders; a wait that
gives way says so).  The pacer also keeps the run's wall-clock figures: running time,
time spent ticking, lateness and the measured real-time factor.

No ROS here: the run and the graph it publishes into are a ``PacedRun``, the clock a
function returning monotonic nanoseconds, so that a test drives it with a fake clock.
"""

import time
from typing import Callable, Dict, Optional, Protocol

from herald_sim.runtime.timeline import NANOSECONDS
import numpy as np

FREE_RUN_BATCH_S = 0.01
"""
Wall time of ticks run back to back between two turns of the executor (free-running).

A turn of the executor costs about as much as a tick (0.3 ms here): turning it after
every 1 ms halved the free-running rate.  A batch also ends as soon as a recorder falls
a pacing window behind, so commands, services and the recorder's progress are served at
least every 10 ms.
"""
PACING_STALL_S = 10.0
"""
A recorder silent this long while the simulator waits for it no longer holds it.

Long enough for a live recorder starved of CPU (a load of 5-7 on 2 cores left one
silent for over a second, and the ticks sent past the window then overflowed the
transport and lost a latched diagnostics message); short enough that a killed one,
which the graph shows until its DDS lease (20 s) expires, does not hold a run for long.
"""
MATCH_TIMEOUT_S = 2.0
"""Longest wait of a run's first tick (and of a resumption) for subscribers to connect."""
RECORDER_WAIT_S = 30.0
"""The same wait when the run awaits recorders (the player saw them: they must connect)."""
MIN_TIMER_PERIOD_S = 0.001
"""The wall-clock timer fires at most this often; faster paces run several ticks a call."""
CATCH_UP_BATCH_S = 0.02
"""Most wall time one timer call spends running late ticks before serving the executor."""
EARLY_FRACTION = 0.1
"""A tick may run this fraction of a tick period before its wall time (clock jitter)."""
LATENESS_SAMPLES = 1 << 16
"""Ticks whose lateness the statistics keep (the first of a run)."""
STALL_WARNING = (f'no progress from the recorder for {PACING_STALL_S:g} s: going on '
                 '(it records from here)')


class PacedRun(Protocol):
    """The run a pacer drives, and the graph it publishes into."""

    @property
    def ended(self) -> bool:
        """Whether the run is over (no more ticks)."""

    @property
    def tick_index(self) -> int:
        """Return the current tick of the run (``RunLoop.tick``)."""

    @property
    def next_tick(self) -> int:
        """Return the tick the next ``tick`` call publishes (``RunLoop.next_tick``)."""

    def tick(self) -> None:
        """Run one tick; a gate in it pauses the pacer."""

    def subscribers_connected(self) -> bool:
        """Whether every subscriber of the run's topics is connected (recorders included)."""

    @property
    def awaits_recorders(self) -> bool:
        """Whether recorders the run must wait for are named (the longer bound applies)."""

    def subscribers_settled(self) -> None:
        """Note that the wait for the subscribers is over (connected, or given way)."""

    def recorder_count(self) -> int:
        """Return how many recorders report their progress."""

    def restart_timer(self) -> None:
        """Start the wall-clock timer's period afresh (the schedule was anchored now)."""

    def warn(self, text: str) -> None:
        """Log a warning (throttled by the caller)."""


class Pacer:
    """The pace of a live run (see the module docstring)."""

    def __init__(self, run: PacedRun, window_ticks: int, paused: bool = False,
                 now_ns: Callable[[], int] = time.monotonic_ns) -> None:
        self.run = run
        self.window_ticks = window_ticks
        """Most ticks the run may be ahead of the newest one a recorder wrote."""
        self.paused = paused
        self.now_ns = now_ns
        self.free_running = True
        self.period_ns = 0.0
        """Wall time of a tick period (0 when free-running), ns."""
        self._lateness_ns = np.zeros(LATENESS_SAMPLES)
        self._anchor_tick = self._anchor_ns = 0
        self._reset(0)

    # ---------------------------------------------------------------- run, pace, pause

    def start_run(self, stamp_ns: int) -> None:
        """Begin a new run at ``stamp_ns`` (sim time): figures from zero, schedule from now."""
        self._reset(stamp_ns)
        self.anchor()

    def _reset(self, stamp_ns: int) -> None:
        now_ns = self.now_ns()
        self._rtf_reference = (stamp_ns, now_ns)
        self._running_since_ns = now_ns
        self._running_ns = 0
        self.busy_ns = 0
        """Wall time spent running ticks in this run, ns."""
        self.timed_ticks = 0
        """Ticks run on the wall-clock schedule in this run."""
        self.late_ticks = 0
        """Of those, ticks more than a tick period late."""
        self.written_tick = -1
        """The newest tick a recorder reported written in this run (-1: none)."""
        self._progress_ns = 0
        """When the last progress report of this run came (monotonic ns)."""
        self._waiting_since_ns = 0
        """Since when the run waits for a recorder (0: not waiting)."""
        self._matching_since_ns: Optional[int] = now_ns
        """Since when the next tick waits for the subscribers to be matched (None: it does
        not)."""

    def set_pace(self, rate_hz: float, real_time_factor: float) -> None:
        """Take a new pace (call ``anchor`` once the timer of ``timer_period_s`` exists)."""
        self.free_running = real_time_factor == 0.0
        self.period_ns = 0.0 if self.free_running else NANOSECONDS / (
            rate_hz * real_time_factor)

    @property
    def timer_period_s(self) -> Optional[float]:
        """Return the period of the wall-clock timer, s (None: no timer, free-running)."""
        if self.free_running:
            return None
        return max(self.period_ns / NANOSECONDS, MIN_TIMER_PERIOD_S)

    def anchor(self) -> None:
        """Put the next tick one tick period from now on the wall-clock schedule."""
        self._anchor_tick = self.run.next_tick
        self._anchor_ns = self.now_ns()
        self.run.restart_timer()

    @property
    def running(self) -> bool:
        """Whether ticks are due: not paused and the run not over."""
        return not self.paused and not self.run.ended

    def set_paused(self, paused: bool, stamp_ns: int) -> None:
        """Pause, or resume at ``stamp_ns`` (sim time) on a schedule anchored now."""
        now_ns = self.now_ns()
        if paused:
            if self.running:
                self._running_ns += now_ns - self._running_since_ns
        else:
            self._running_since_ns = now_ns
            self._rtf_reference = (stamp_ns, now_ns)
            self._matching_since_ns = now_ns
            self.anchor()
        self.paused = paused

    def run_ended(self) -> None:
        """Note that the run is over (its running time stops)."""
        self._running_ns += self.now_ns() - self._running_since_ns

    # ---------------------------------------------------------------- ticks

    def run_due(self) -> None:
        """Run every tick whose wall time has come (a paced recorder holds them back)."""
        if not self.running:
            return
        if not self.may_tick():
            self.anchor()  # the recorder sets the pace: no burst once it has caught up
            return
        period_ns = self.period_ns
        late_ns = max(period_ns, MIN_TIMER_PERIOD_S * NANOSECONDS)
        start_ns = now_ns = self.now_ns()
        while self.running and self.may_tick():
            due_ns = self._anchor_ns + (self.run.next_tick - self._anchor_tick + 1) * period_ns
            lateness_ns = now_ns - due_ns
            if lateness_ns < -EARLY_FRACTION * period_ns:
                break
            self._lateness_ns[self.timed_ticks % LATENESS_SAMPLES] = lateness_ns
            self.timed_ticks += 1
            self.late_ticks += lateness_ns > late_ns
            self.run.tick()
            now_ns = self.now_ns()
            if now_ns - start_ns > CATCH_UP_BATCH_S * NANOSECONDS:
                break
        self.busy_ns += now_ns - start_ns

    def run_batch(self) -> None:
        """Run ticks back to back for about ``FREE_RUN_BATCH_S`` of wall time, paced."""
        start_ns = self.now_ns()
        deadline_ns = start_ns + FREE_RUN_BATCH_S * NANOSECONDS
        while self.running and self.may_tick() and self.now_ns() < deadline_ns:
            self.run.tick()
        self.busy_ns += self.now_ns() - start_ns

    def may_tick(self) -> bool:
        """
        Whether a tick may go now: every subscriber is connected, and no recorder is behind.

        After a start or a resumption the first tick waits until the run's subscribers
        are connected: the ROS graph and DDS learn of a new subscriber separately, and a
        volatile sample sent before DDS connects it never reaches it (a recorder would
        miss the first ticks).  The wait is bounded (``MATCH_TIMEOUT_S``, or
        ``RECORDER_WAIT_S`` for awaited recorders) and logged when it gives way.
        """
        if self._matching_since_ns is not None:
            if not self.run.subscribers_connected():
                limit_s = RECORDER_WAIT_S if self.run.awaits_recorders else MATCH_TIMEOUT_S
                if self.now_ns() - self._matching_since_ns < limit_s * NANOSECONDS:
                    return False
                self.run.warn(f'subscribers not connected after {limit_s:g} s: going on '
                              '(a late subscriber misses the first messages)')
            self._matching_since_ns = None
            self.run.subscribers_settled()
        return self._recorder_close_enough()

    def recorder_wrote(self, tick: int) -> None:
        """Take a recorder's report that it has written up to ``tick`` of this run."""
        self.written_tick = max(self.written_tick, tick)
        self._progress_ns = self.now_ns()

    def _recorder_close_enough(self) -> bool:
        """
        Whether no recorder reports progress, or the last report is close enough behind.

        A recorder that reports nothing for ``PACING_STALL_S`` while the run waits for it
        (one that joined a run under way and receives no tick yet, or one that stopped
        taking) is let go by one more window, with a warning: the run never waits for
        ever.
        """
        if (self.run.recorder_count() == 0
                or self.run.tick_index - self.written_tick <= self.window_ticks):
            self._waiting_since_ns = 0
            return True
        now_ns = self.now_ns()
        if not self._waiting_since_ns:
            self._waiting_since_ns = now_ns
        elif now_ns - max(self._waiting_since_ns, self._progress_ns) > \
                PACING_STALL_S * NANOSECONDS:
            self.run.warn(STALL_WARNING)
            self.written_tick = self.run.tick_index - 1
            self._waiting_since_ns = 0
            return True
        return False

    # ---------------------------------------------------------------- figures

    def measured_rtf(self, stamp_ns: int, paused: bool) -> Optional[float]:
        """
        Return the real-time factor since the last call (None: paused or no wall time).

        Sim time from the last call's ``stamp_ns`` to this one over the wall time between
        them (a start or a resumption restarts it).
        """
        reference_stamp_ns, reference_wall_ns = self._rtf_reference
        now_ns = self.now_ns()
        wall_ns = now_ns - reference_wall_ns
        self._rtf_reference = (stamp_ns, now_ns)
        return (stamp_ns - reference_stamp_ns) / wall_ns if wall_ns > 0 and not paused \
            else None

    @property
    def missed_ticks(self) -> Optional[int]:
        """Return the ticks of this run more than a period late (None: free-running)."""
        return None if self.free_running else self.late_ticks

    def running_ns(self) -> int:
        """Return the wall time this run has been running (not paused, not over), ns."""
        if self.running:
            return self._running_ns + self.now_ns() - self._running_since_ns
        return self._running_ns

    def lateness_ms(self) -> Optional[Dict[str, float]]:
        """Return the samples, median, 99th percentile and maximum of the lateness, ms."""
        samples = min(self.timed_ticks, LATENESS_SAMPLES)
        if not samples:
            return None
        lateness_ms = self._lateness_ns[:samples] / 1e6
        return {'samples': samples, 'p50': float(np.percentile(lateness_ms, 50)),
                'p99': float(np.percentile(lateness_ms, 99)), 'max': float(lateness_ms.max())}
