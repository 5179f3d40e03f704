"""
Many runs at once: the batch driver (``batch.run_batch``) and ``herald-sim sweep``.

``batch`` packs scenarios into the compiled kernel's arrays and runs them on every core
(numba threads, worker processes or a Dask cluster), giving each case the figures of
its ``summary.json``; ``spec`` reads sweep files (grid and Monte Carlo axes over any
``--set`` key), ``runner`` runs a sweep in resumable chunks into Parquet (each chunk a
``chunk_task``, in workers forked from a server, ``worker_server``, that preloads the
kernel, ``preload``; on Dask, ``dask_plugin`` ties a LocalCluster's workers to the
sweep), and ``report`` draws its figures and writes its report.  Importing this package
imports nothing heavy; numba, dask, pyarrow and matplotlib are imported where they are
used.
"""
