"""
The fork server of a sweep's worker processes, started as early as the command can.

The server imports the chunk code and loads the compiled kernel once (``preload``,
about 1.3 CPU-s), and the first worker waits for it.  ``herald-sim sweep`` starts it as
soon as the sweep file is known to be valid, before it imports the rest of the runner
(pyarrow, the chunk code), so that the two overlap on two cores; ``runner.LocalBackend``
starts it, or finds it running.  Only ``multiprocessing`` is imported here.
"""

import multiprocessing
from multiprocessing.context import BaseContext

WORKER_START = 'forkserver'
"""How worker processes start: forked from a server that preloaded the kernel (not
``fork``: numba's OpenMP layer; not ``spawn``: each worker would import everything)."""
PRELOAD = ['__main__', 'herald_sim.sweep.preload']
"""What the fork server imports once: the main module (as multiprocessing does by
default: a worker then skips importing it again) and the kernel (``preload``)."""


def worker_context() -> BaseContext:
    """Return the workers' multiprocessing context, its fork server started (idempotent)."""
    context = multiprocessing.get_context(WORKER_START)
    context.set_forkserver_preload(PRELOAD)
    from multiprocessing import forkserver
    forkserver.ensure_running()
    return context
