"""
Running a sweep: chunks of cases on every core or a Dask cluster, resumable, into Parquet.

The cases of a sweep (``spec``) are cut into chunks of consecutive cases.  Each chunk is
a task (``chunk.run_chunk``) that returns one row per case: the case number, the swept
inputs under their ``--set`` keys, the summary figures under ``summary.``
(``summary.capsized``, ``summary.final.water_t``), a status (capsized, survived, error,
invalid) and the error, if any.  Tasks run in this process (one worker), in worker
processes (the default: one per core) forked from a fork server that has loaded the
kernel once (``preload``), or on a Dask cluster (``dask_address``: ``local`` starts a
LocalCluster, else the scheduler's address).  A few chunks per worker are in flight at
a time, never the whole sweep.  Worker processes die with the sweep process, whatever
ends it.

Each finished chunk is written at once, atomically, to ``DIR/chunks/``; a run that was
stopped (Ctrl-C, SIGTERM, a killed worker, a lost machine) is finished by running the
same command again, which runs only the chunks that are missing, whatever the chunk
size.  Ctrl-C and SIGTERM (``Interrupted``) stop submitting and keep the chunks in
flight once they finish.  When every case is there the chunks are merged, in case
order, into ``DIR/results.parquet`` (the same bytes however the sweep was cut or
interrupted), and the report (``report``) and ``DIR/sweep.json`` (the resolved spec,
counts, versions, backend, the wall time of each phase and of the whole command) are
written.
"""

from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from importlib import metadata
import json
import logging
import math
import os
from pathlib import Path
import platform
import re
import signal
import sys
import threading
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Tuple

from herald_sim import __version__
from herald_sim.analysis.atomic import SUMMARY_NAME, temporary_beside, write_atomically
from herald_sim.config.errors import ConfigError
from herald_sim.sweep.chunk_task import (
    FIGURE_COLUMNS, follow_parent, plan_of, run_chunk, SUMMARY, SweepPlan)
from herald_sim.sweep.files import CHUNKS_DIR, REPORT_NAME, RESULTS_NAME, STATE_NAME, SWEEP_NAME
from herald_sim.sweep.spec import SweepSpec
from herald_sim.sweep.worker_server import worker_context
import pyarrow as pa
import pyarrow.parquet as pq

CHUNK_PATTERN = re.compile(r'cases-(\d{10})-(\d{10})\.parquet')
FINGERPRINT_KEY = b'herald_sim.sweep.fingerprint'
STATUSES = ('capsized', 'survived', 'error', 'invalid')
ROW_GROUP = 1 << 20
"""Rows per Parquet row group of the results: fixed, so the file does not depend on the
chunks it was merged from (and merging holds at most one row group in memory)."""
COMPRESSION = 'zstd'
CHUNK_SAMPLES = 2_000_000
"""Samples (cases x steps) a chunk may record at once: bounds a worker's memory (and
keeps a chunk to about two seconds, the most Ctrl-C waits for)."""
MIN_CHUNK, MAX_CHUNK = 20, 5000
CHUNKS_PER_WORKER = 4
IN_FLIGHT_PER_WORKER = 2
"""Chunks submitted and not yet finished, per worker: the window of submission."""
DASK_CONNECT_TIMEOUT_S = 5.0
"""How long to try to reach a Dask scheduler given by its address."""
PLAIN_PROGRESS_S = 10.0
"""Seconds between progress lines when stderr is not a terminal."""


class Interrupted(KeyboardInterrupt):
    """The sweep was stopped by a signal (SIGINT or SIGTERM); the chunks done are kept."""

    def __init__(self, signal_number: int) -> None:
        super().__init__(signal.Signals(signal_number).name)
        self.signal_number = signal_number


def stop_on_signals() -> Callable[[], None]:
    """
    Make SIGTERM stop the sweep as Ctrl-C does (raise ``Interrupted`` once).

    A second SIGTERM while the chunks in flight finish is ignored (a second Ctrl-C
    stops at once).  Return a function that puts the previous handler back.
    """
    previous = signal.getsignal(signal.SIGTERM)

    def handler(number: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Interrupted(number)

    def restore() -> None:
        signal.signal(signal.SIGTERM, previous)

    signal.signal(signal.SIGTERM, handler)
    return restore


# ---------------------------------------------------------------- the table

def schema(spec: SweepSpec) -> Any:
    """Return the Arrow schema of the results (fixed, whatever a chunk holds)."""
    fields = [pa.field('case', pa.int64(), nullable=False)]
    kinds = {'number': pa.float64(), 'flag': pa.bool_()}
    for axis in spec.axes:
        fields.append(pa.field(axis.key, kinds.get(axis.kind, pa.string()), nullable=False))
    for name in FIGURE_COLUMNS:
        fields.append(pa.field(name, pa.bool_() if name == SUMMARY + 'capsized'
                               else pa.float64()))
    fields += [pa.field('status', pa.string(), nullable=False), pa.field('error', pa.string())]
    return pa.schema(fields, metadata={FINGERPRINT_KEY: spec.fingerprint().encode()})


def _parquet_bytes(table: Any) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression=COMPRESSION, row_group_size=ROW_GROUP)
    return bytes(sink.getvalue().to_pybytes())


def chunk_path(directory: Path, start: int, stop: int) -> Path:
    """Return the file of a chunk of cases."""
    return directory / CHUNKS_DIR / f'cases-{start:010d}-{stop:010d}.parquet'


def done_chunks(directory: Path, spec: SweepSpec) -> List[Tuple[int, int]]:
    """Return the (start, stop) of the chunks already written for this sweep, sorted."""
    chunks = directory / CHUNKS_DIR
    found: List[Tuple[int, int]] = []
    if not chunks.is_dir():
        return found
    expected = schema(spec)
    for path in sorted(chunks.iterdir()):
        match = CHUNK_PATTERN.fullmatch(path.name)
        if not match:
            continue
        start, stop = int(match.group(1)), int(match.group(2))
        try:
            meta = pq.read_metadata(path)
            good = (meta.num_rows == stop - start and stop <= spec.n_cases
                    and meta.schema.to_arrow_schema().equals(expected, check_metadata=True))
        except (OSError, ValueError):
            good = False
        if good:
            found.append((start, stop))
        else:  # not one of this sweep's chunks (it cannot be half-written): redo it
            path.unlink()
    found.sort()
    kept, end = [], 0
    for start, stop in found:
        if start < end:  # overlaps a chunk kept already (another chunking): not needed
            chunk_path(directory, start, stop).unlink()
            continue
        kept.append((start, stop))
        end = stop
    return kept


def missing_ranges(n_cases: int, done: Iterable[Tuple[int, int]],
                   chunk_size: int) -> List[Tuple[int, int]]:
    """Return the chunks still to run: the gaps between the done ones, cut to size."""
    todo, position = [], 0
    for start, stop in [*sorted(done), (n_cases, n_cases)]:
        for first in range(position, start, chunk_size):
            todo.append((first, min(first + chunk_size, start)))
        position = max(position, stop)
    return todo


def default_chunk_size(spec: SweepSpec, workers: int) -> int:
    """Return a chunk size: a few chunks per worker, each within CHUNK_SAMPLES samples."""
    by_memory = int(CHUNK_SAMPLES / (spec.case_steps + 3))
    by_balance = math.ceil(spec.n_cases / (max(1, workers) * CHUNKS_PER_WORKER))
    return max(MIN_CHUNK, min(MAX_CHUNK, by_memory, by_balance))


# ---------------------------------------------------------------- backends

Done = Callable[[int, int, Dict[str, List[Any]]], None]


def run_windowed(submit: Callable[[int, int], Any], ranges: Iterable[Tuple[int, int]],
                 done: Done, window: int, first_finished: Callable[[List[Any]], Iterable[Any]],
                 cancel: Callable[[List[Any]], Any]) -> None:
    """
    Run chunks with at most ``window`` submitted and unfinished; ``done`` each once.

    On Ctrl-C or SIGTERM (KeyboardInterrupt) nothing more is submitted, the chunks not
    started are cancelled (``cancel``) and those running are waited for and kept.
    """
    waiting = iter(ranges)
    running: Dict[Any, Tuple[int, int]] = {}

    def fill() -> None:
        while len(running) < window:
            chunk = next(waiting, None)
            if chunk is None:
                return
            running[submit(*chunk)] = chunk

    try:
        fill()
        while running:
            for future in first_finished(list(running)):
                start, stop = running.pop(future)
                done(start, stop, future.result())
            fill()
    except KeyboardInterrupt:
        cancel(list(running))
        for future, (start, stop) in running.items():
            if future.cancelled():
                continue
            try:
                result = future.result()
            except Exception:  # noqa: B902 - a chunk that failed is simply run again
                continue
            done(start, stop, result)
        raise


class LocalBackend:
    """Chunks in this process, or in worker processes forked from a preloaded server."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.description = {'kind': 'processes' if workers > 1 else 'in-process',
                            'workers': workers}
        # The fork server loads the kernel while this process gets ready (worker_server).
        self._context = worker_context() if workers > 1 else None

    def run(self, plan: SweepPlan, ranges: List[Tuple[int, int]], done: Done) -> None:
        """Run the chunks; call ``done(start, stop, columns)`` as each finishes."""
        if self.workers == 1:
            for start, stop in ranges:
                done(start, stop, run_chunk(plan, start, stop))
            return
        pool = ProcessPoolExecutor(self.workers, mp_context=self._context,
                                   initializer=follow_parent, initargs=(os.getpid(),))
        try:
            run_windowed(lambda start, stop: pool.submit(run_chunk, plan, start, stop),
                         ranges, done, IN_FLIGHT_PER_WORKER * self.workers,
                         lambda futures: wait(futures, return_when=FIRST_COMPLETED).done,
                         lambda futures: [future.cancel() for future in futures])
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        """Nothing to close: the pool ends with each run."""


class DaskBackend:
    """Chunks as tasks on a Dask cluster: a LocalCluster, or a scheduler's address."""

    def __init__(self, address: str, workers: int) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError('--dask', address, 'needs the Python package distributed '
                              '(bash scripts/setup.sh installs it)') from None
        self._cluster = None
        if address == 'local':
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                         processes=True, dashboard_address=None,
                                         silence_logs=logging.ERROR)
            self.client = Client(self._cluster)
            from herald_sim.sweep.dask_plugin import FollowParent
            self.client.register_plugin(FollowParent(os.getpid()), name='herald-follow-parent')
        else:
            quiet = logging.getLogger('distributed')
            level = quiet.level
            quiet.setLevel(logging.CRITICAL)
            try:
                self.client = Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as error:
                reason = str(error).splitlines()[0] if str(error) else type(error).__name__
                raise ConfigError('--dask', address, f'cannot reach the scheduler within '
                                                     f'{DASK_CONNECT_TIMEOUT_S:g} s: '
                                                     f'{reason[:200]}') from None
            finally:
                quiet.setLevel(level)
        self.workers = max(1, len(self.client.scheduler_info().get('workers', {})))
        self.description = {'kind': 'dask-local' if self._cluster else 'dask',
                            'address': self.client.scheduler.address, 'workers': self.workers}

    def run(self, plan: SweepPlan, ranges: List[Tuple[int, int]], done: Done) -> None:
        """Run the chunks as tasks, a window of them at a time; call ``done`` as each ends."""
        from distributed import wait as dask_wait
        remote_plan = self.client.scatter(plan, broadcast=True)
        run_windowed(
            lambda start, stop: self.client.submit(run_chunk, remote_plan, start, stop,
                                                   pure=False),
            ranges, done, IN_FLIGHT_PER_WORKER * self.workers,
            lambda futures: dask_wait(futures, return_when='FIRST_COMPLETED').done,
            lambda futures: None)  # a task cannot be told apart running or queued: wait

    def close(self) -> None:
        """Close the client and any cluster started here."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


# ---------------------------------------------------------------- progress

class Progress:
    """A progress bar with rate and ETA on a terminal (tqdm), plain lines otherwise."""

    def __init__(self, total: int, initial: int, enabled: bool = True) -> None:
        self.total, self.count = total, initial
        self.enabled = enabled
        self._bar = None
        self._start = time.monotonic()
        self._initial = initial
        self._last_line = self._start
        stream = sys.stderr
        if enabled and stream is not None and stream.isatty():
            from tqdm import tqdm
            try:  # a terminal of unknown size (0 x 0) would get no bar at all
                size = os.get_terminal_size(stream.fileno())
            except OSError:
                size = os.terminal_size((0, 0))
            known = size.columns > 0 and size.lines > 0
            self._bar = tqdm(total=total, initial=initial, unit='case',
                             unit_scale=total >= 10_000,
                             dynamic_ncols=known, ncols=None if known else 80,
                             nrows=None if known else 24, smoothing=0.1)

    def advance(self, cases: int) -> None:
        """Count finished cases."""
        self.count += cases
        if self._bar is not None:
            self._bar.update(cases)
            return
        now = time.monotonic()
        if self.enabled and (now - self._last_line >= PLAIN_PROGRESS_S
                             or self.count == self.total):
            self._last_line = now
            elapsed = now - self._start
            rate = (self.count - self._initial) / elapsed if elapsed > 0 else 0.0
            left = (self.total - self.count) / rate if rate > 0 else math.inf
            print(f'sweep: {self.count}/{self.total} cases ({100 * self.count / self.total:.0f} '
                  f'%), {rate:.0f} cases/s, ETA {_duration(left)}', file=sys.stderr,
                  flush=True)

    def close(self) -> None:
        """Close the bar."""
        if self._bar is not None:
            self._bar.close()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return '?'
    minutes, seconds = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f'{hours}:{minutes:02d}:{seconds:02d}' if hours else f'{minutes}:{seconds:02d}'


# ---------------------------------------------------------------- the sweep

@dataclass
class SweepOutcome:
    """What a finished sweep wrote, and its counts."""

    directory: Path
    counts: Dict[str, int]
    wall_time_s: float
    info: Dict[str, Any]


def check_directory(directory: Path, spec: SweepSpec) -> None:
    """Refuse a directory that holds another sweep, or a run's outputs."""
    if directory.exists() and not directory.is_dir():
        raise ConfigError(str(directory), '--out', 'exists and is not a directory')
    if (directory / SUMMARY_NAME).exists():
        raise ConfigError(str(directory), '--out', f'holds the outputs of a run '
                                                   f'({SUMMARY_NAME}); choose another --out')
    state_file = directory / CHUNKS_DIR / STATE_NAME
    if state_file.is_file():
        try:
            state = json.loads(state_file.read_text(encoding='utf-8'))
        except (OSError, ValueError):
            state = {}
        if state.get('fingerprint') != spec.fingerprint():
            raise ConfigError(str(directory), '--out', (
                'holds the chunks of another sweep (or of another version of this one); '
                f'choose another --out or delete {directory / CHUNKS_DIR}'))
    elif (directory / RESULTS_NAME).is_file():
        if not _results_match(directory, spec):
            raise ConfigError(str(directory), '--out', 'holds the results of another sweep; '
                                                       'choose another --out')
    elif (directory / REPORT_NAME).exists() and not (directory / SWEEP_NAME).exists():
        raise ConfigError(str(directory), '--out', f'holds a {REPORT_NAME} that is not a '
                                                   "sweep's; choose another --out")


def _results_match(directory: Path, spec: SweepSpec) -> bool:
    try:
        schema_found = pq.read_schema(directory / RESULTS_NAME)
    except (OSError, ValueError):
        return False
    metadata = schema_found.metadata or {}
    return bool(metadata.get(FINGERPRINT_KEY) == spec.fingerprint().encode()
                and schema_found.names == schema(spec).names)


def run_sweep(spec: SweepSpec, directory: Path, workers: Optional[int] = None,
              dask_address: Optional[str] = None, chunk_size: Optional[int] = None,
              progress: bool = True, report: bool = True, confirmed: bool = True,
              started: Optional[float] = None) -> SweepOutcome:
    """
    Run (or finish) a sweep into ``directory``; see the module docstring.

    A sweep estimated to take more than a day on the backend is refused (ConfigError)
    unless ``confirmed``; ``started`` (``time.monotonic()``) is when the command began,
    for the wall time in sweep.json.
    """
    started = time.monotonic() if started is None else started
    phases: Dict[str, float] = {}
    count = workers or os.cpu_count() or 1
    check_directory(directory, spec)
    if (directory / RESULTS_NAME).is_file() and _results_match(directory, spec):
        return _finish(spec, directory, started, {'kind': 'none (already complete)'}, 0,
                       report, phases)
    backend: Any = (DaskBackend(dask_address, count) if dask_address
                    else LocalBackend(count))
    try:
        line = spec.check_size(backend.workers, confirmed)
        if progress:
            print(f'sweep: {line}', file=sys.stderr, flush=True)
        (directory / CHUNKS_DIR).mkdir(parents=True, exist_ok=True)
        write_atomically(directory / CHUNKS_DIR / STATE_NAME, (json.dumps(
            {'fingerprint': spec.fingerprint(), 'cases': spec.n_cases}) + '\n').encode())
        plan = plan_of(spec)
        done = done_chunks(directory, spec)
        resumed = sum(stop - start for start, stop in done)
        size = chunk_size or default_chunk_size(spec, backend.workers)
        todo = missing_ranges(spec.n_cases, done, size)
        table_schema = schema(spec)
        bar = Progress(spec.n_cases, resumed, progress)

        def write(start: int, stop: int, columns: Dict[str, List[Any]]) -> None:
            table = pa.table(columns, schema=table_schema)
            write_atomically(chunk_path(directory, start, stop), _parquet_bytes(table))
            bar.advance(stop - start)

        phases['setup_s'] = time.monotonic() - started
        if report:  # this process waits on the workers meanwhile
            threading.Thread(target=_import_plotting, name='import-plotting',
                             daemon=True).start()
        try:
            backend.run(plan, todo, write)
        finally:
            bar.close()
    finally:
        backend.close()
    phases['compute_s'] = time.monotonic() - started - phases['setup_s']
    merge(directory, spec)
    phases['merge_s'] = time.monotonic() - started - phases['setup_s'] - phases['compute_s']
    description = dict(backend.description, chunk_size=size)
    return _finish(spec, directory, started, description, resumed, report, phases)


def _import_plotting() -> None:
    """Import what the report draws with (while the workers compute: 0.8 CPU-s)."""
    try:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except ImportError:  # the report says so
        pass


def merge(directory: Path, spec: SweepSpec) -> None:
    """Write results.parquet from the chunks, in case order; then remove the chunks."""
    chunks = done_chunks(directory, spec)
    position = 0
    for start, stop in chunks:
        if start != position:
            raise RuntimeError(f'cases {position} to {start - 1} are missing')
        position = stop
    if position != spec.n_cases:
        raise RuntimeError(f'cases {position} to {spec.n_cases - 1} are missing')
    _write_results(directory, spec, chunks)
    for start, stop in chunks:
        chunk_path(directory, start, stop).unlink()
    (directory / CHUNKS_DIR / STATE_NAME).unlink()
    # Half-written temporaries of processes killed mid-write (SIGKILL): never results.
    for partial in (directory / CHUNKS_DIR).glob('.*'):
        if partial.name.startswith(('.cases-', f'.{STATE_NAME}.')) and partial.is_file():
            partial.unlink()
    (directory / CHUNKS_DIR).rmdir()


def _write_results(directory: Path, spec: SweepSpec, chunks: List[Tuple[int, int]]) -> None:
    """Stream the chunks into results.parquet, ROW_GROUP rows per group, atomically."""
    final = directory / RESULTS_NAME
    handle, temporary = temporary_beside(final)
    os.close(handle)
    try:
        with pq.ParquetWriter(temporary, schema(spec), compression=COMPRESSION) as writer:
            pending: List[Any] = []
            rows = 0
            for start, stop in chunks:
                pending.append(pq.read_table(chunk_path(directory, start, stop)))
                rows += stop - start
                while rows >= ROW_GROUP:
                    table = pa.concat_tables(pending)
                    writer.write_table(table.slice(0, ROW_GROUP).combine_chunks(),
                                       row_group_size=ROW_GROUP)
                    pending, rows = [table.slice(ROW_GROUP)], rows - ROW_GROUP
            if rows:
                writer.write_table(pa.concat_tables(pending).combine_chunks(),
                                   row_group_size=ROW_GROUP)
        with open(temporary, 'rb') as stream:
            os.fsync(stream.fileno())
        os.replace(temporary, final)
    except BaseException:
        os.unlink(temporary)
        raise


def versions() -> Dict[str, str]:
    """Return the versions of what computed the results."""
    found = {'herald_sim': __version__, 'python': platform.python_version()}
    for name in ('numpy', 'numba', 'llvmlite', 'pyarrow', 'dask', 'distributed'):
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = 'not installed'
    return found


def _finish(spec: SweepSpec, directory: Path, started: float, backend: Dict[str, Any],
            resumed: int, report: bool, phases: Dict[str, float]) -> SweepOutcome:
    """Count the outcomes, write the report and then sweep.json (the wall time last)."""
    status = pq.read_table(directory / RESULTS_NAME, columns=['status']).column('status')
    found = {item['values'].as_py(): item['counts'].as_py()
             for item in status.value_counts()}
    counts = {'cases': len(status), **{s: int(found.get(s, 0)) for s in STATUSES}}
    complete_before = backend.get('kind') == 'none (already complete)'
    previous: Dict[str, Any] = {}
    if complete_before and (directory / SWEEP_NAME).is_file():
        try:
            previous = json.loads((directory / SWEEP_NAME).read_text(encoding='utf-8'))
        except (OSError, ValueError):
            previous = {}
    info = {
        'spec': spec.resolved(), 'fingerprint': spec.fingerprint(), 'counts': counts,
        'versions': versions(),
        'wall_time_s': (previous.get('wall_time_s') if complete_before
                        else round(time.monotonic() - started, 3)),
        'backend': previous.get('backend', backend) if complete_before else backend,
        'resumed_cases': resumed, 'results': RESULTS_NAME,
    }
    if report:
        from herald_sim.sweep.report import write_report
        began = time.monotonic()
        write_report(directory, spec, info)
        phases['report_s'] = time.monotonic() - began
    if not complete_before:
        info['wall_time_s'] = round(time.monotonic() - started, 3)
        info['phases_s'] = {key: round(value, 3) for key, value in phases.items()}
    elif 'phases_s' in previous:
        info['phases_s'] = previous['phases_s']
    write_atomically(directory / SWEEP_NAME, (json.dumps(info, indent=2) + '\n').encode())
    wall = info['wall_time_s']
    return SweepOutcome(directory, counts, wall if isinstance(wall, float) else 0.0, info)
