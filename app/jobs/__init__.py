"""Batch jobs: kinds, the SQLite store, the runner (process pool or Dask), the worker entry
points, results in each format and the ``python -m app batch`` client.

Import names from their modules, so ``python -m app batch`` and a job worker import only what
they run.

Modules:
    kind, kinds/, registry: what a job kind is, one file per kind, and every kind by name.
    store, db_lock: jobs, their chunks and results in one SQLite file; one runner per file.
    schema_versions: the file's schema versions and the upgrades from older ones.
    runner, executors: the dispatcher, and where chunks run (the local pool or Dask).
    worker, worker_process, dask_chunks: what a local or Dask worker runs.
    results, array_result, _csv: a done job's result in each format (array results as NPZ).
    schemas: the bodies of the ``/api/v1/jobs`` endpoints.
    cli: ``python -m app batch FILE.json``.
"""
