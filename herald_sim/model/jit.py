"""
numba for the model kernel: compiled, cached functions that still run as plain Python.

``compiled(func)`` is ``numba.njit(cache=True, error_model='numpy')`` (no
``fastmath``: the results are bit-identical whatever the driver, and IEEE operations
keep the order written; a division by zero gives inf or NaN, as IEEE and numpy's
scalars do, which the run loop reports as a non-finite state, instead of a check and
an exception path on every division: without those paths numba also drops the
reference counting of the arrays the right-hand side is given);
``compiled_parallel`` adds ``parallel=True`` for loops over ``prange``;
``compiled(func, inline=True)`` adds numba's ``forceinline`` (``INLINE_OPTIONS``), for the
functions of the per-step path: LLVM then inlines them into their callers, so that the
status a numba function returns (an exception could be raised) is known to be 0, and
most of the reference counts of the arrays a call passes on, taken and dropped on every
step, are pruned (they were a quarter of a step's time, measured with ``perf`` in the
compiled code; about 9 of some 20 pairs a step remain).

The cache.  numba writes it beside the module (``__pycache__``), else under the user's
cache directory, else, unless ``NUMBA_CACHE_DIR`` is set, fails to decorate the function
at all ("no locator available").  A read-only install (a system package, a colcon
install owned by another user) with no writable home must still run, so if no location
works the cache goes to ``$TMPDIR/herald_sim-numba-<uid>`` (``FALLBACK_CACHE_DIR``),
and if that cannot be written either the functions are compiled without a cache (once
per process, a few seconds).

Plain Python.  With ``NUMBA_DISABLE_JIT=1`` numba returns every function unchanged
(debugging, coverage); without numba installed at all the decorators do the same and
``prange`` is ``range``.  The kernel's source is the same in all three cases.
"""

from contextlib import contextmanager
import os
from pathlib import Path
import tempfile
from typing import Any, Callable, cast, Dict, Iterator, TypeVar
import warnings

NUMBA: Any
"""The numba module, or None without numba (typed Any: its config is set at run time)."""
try:
    import numba
    NUMBA = numba
except ImportError:  # pragma: no cover - the venv and package.xml install numba
    NUMBA = None

F = TypeVar('F', bound=Callable[..., Any])

FALLBACK_CACHE_DIR = Path(tempfile.gettempdir()) / f'herald_sim-numba-{os.getuid()}'
"""Where the kernel's cache goes when numba finds no writable location of its own."""

OPTIONS = {'error_model': 'numpy'}
"""numba's options of every kernel function (besides the cache and ``parallel``)."""
INLINE_OPTIONS = {'forceinline': True}
"""numba's option that marks a function always-inline in LLVM (``compiled(inline=True)``;
``test_kernel_platform.py`` checks that it still inlines)."""

prange: Any = range if NUMBA is None else NUMBA.prange
"""``range`` that a ``compiled_parallel`` function runs on all threads."""


def compiled(func: F, inline: bool = False) -> F:
    """
    Return ``func`` compiled with numba and cached (``func`` itself without numba).

    ``inline``: LLVM inlines it into every compiled caller (``INLINE_OPTIONS``).
    """
    return _decorate(func, parallel=False, options=INLINE_OPTIONS if inline else {})


def compiled_parallel(func: F) -> F:
    """Return ``func`` compiled with numba for its ``prange`` loops, and cached."""
    return _decorate(func, parallel=True, options={})


def jit_enabled() -> bool:
    """Whether the kernel runs compiled (numba installed and NUMBA_DISABLE_JIT unset)."""
    return NUMBA is not None and not NUMBA.config.DISABLE_JIT


@contextmanager
def on_compile(callback: Callable[[], None]) -> Iterator[None]:
    """
    Call ``callback`` whenever numba starts compiling a function inside the block.

    A function loaded from numba's cache is not compiled: this tells a first start on a
    new install (20 s to a minute) from a warm one (well under a second, more when the
    machine is loaded).  numba's event API, for every thread of the process.
    """
    if NUMBA is None:
        yield
        return
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, _event: Any) -> None:
            callback()

        def on_end(self, _event: Any) -> None:
            pass

    with event.install_listener('numba:compile', Listener()):
        yield


def cache_location(func: Callable[..., Any]) -> str:
    """Return the directory of numba's cache of a compiled function ('' without one)."""
    cache = getattr(func, '_cache', None)  # numba's dispatcher; its cache impl is private
    return str(getattr(cache, '_cache_path', '') or '')


_CACHE_STATE = {'cache': True}
"""False once no cache location worked: later functions compile without one."""


def _decorate(func: F, parallel: bool, options: Dict[str, Any]) -> F:
    if NUMBA is None:
        return func
    options = {**OPTIONS, 'parallel': parallel, **options}
    if _CACHE_STATE['cache']:
        try:
            return cast(F, NUMBA.njit(cache=True, **options)(func))
        except RuntimeError:  # no writable cache location beside the module nor for the user
            pass
        if not NUMBA.config.CACHE_DIR:
            NUMBA.config.CACHE_DIR = str(FALLBACK_CACHE_DIR)
            try:
                return cast(F, NUMBA.njit(cache=True, **options)(func))
            except RuntimeError:
                pass
        _CACHE_STATE['cache'] = False
        warnings.warn(f'herald_sim: no writable numba cache directory (beside '
                      f'{func.__module__}, the user cache, {NUMBA.config.CACHE_DIR}): the '
                      'model kernel is compiled anew in every process', RuntimeWarning,
                      stacklevel=3)
    return cast(F, NUMBA.njit(cache=False, **options)(func))
