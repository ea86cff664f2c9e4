"""Where the runs of a study go: this process, local processes, a Dask cluster, or any map.

Every executor takes chunks of tasks and yields the rows of each chunk as it
finishes (in any order; the table is put in design order afterwards).  Each
run depends only on its design point, so the rows are the same whichever
executor ran them.

``workers`` may be

* an int: 1 runs in this process, N > 1 starts N local processes (forked when
  this process runs no other thread, else spawned: a script using spawn needs
  the ``if __name__ == "__main__":`` guard), each loading the study and the
  compiled kernel once, in its initialiser;
* a ``dask.distributed.Client``, or a scheduler address string such as
  ``"tcp://10.0.0.5:8786"``;
* a ``concurrent.futures.Executor`` (its ``submit``);
* any map-like callable ``workers(func, iterable)`` (scipy's ``workers=``
  convention: ``multiprocessing.Pool.map``, ``joblib``-backed maps, ...).
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any

from pneumo.errors import InputError
from pneumo.studies.runner import Study, Task, init_worker, run_chunk

Rows = list[dict[str, Any]]


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def chunked(tasks: Sequence[Task], size: int) -> list[list[Task]]:
    """``tasks`` cut into lists of ``size`` (the last may be shorter).

    >>> [len(c) for c in chunked([(i, {}) for i in range(7)], 3)]
    [3, 3, 1]
    """
    return [list(tasks[i:i + size]) for i in range(0, len(tasks), size)]


def chunk_size(n_tasks: int, n_workers: int) -> int:
    """Tasks per chunk: about eight chunks per worker, between 1 and 64 runs each."""
    return max(1, min(64, n_tasks // max(1, 8 * n_workers)))


def _is_dask_client(obj: object) -> bool:
    return type(obj).__module__.startswith("distributed") and hasattr(obj, "submit") \
        and hasattr(obj, "gather")


def _context() -> Any:
    """Fork where it is safe (POSIX, no other thread), so scripts need no ``__main__`` guard and
    workers start in milliseconds; spawn otherwise."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _serial(study: Study, chunks: list[list[Task]]) -> Iterator[Rows]:
    for chunk in chunks:
        yield run_chunk(study, chunk)


def _local(study: Study, chunks: list[list[Task]], n: int) -> Iterator[Rows]:
    pool = ProcessPoolExecutor(max_workers=n, mp_context=_context(),
                               initializer=init_worker, initargs=(study,))
    try:
        futures = [pool.submit(run_chunk, study, chunk) for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _executor(study: Study, chunks: list[list[Task]], executor: Executor) -> Iterator[Rows]:
    futures = [executor.submit(run_chunk, study, chunk) for chunk in chunks]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        for future in futures:
            future.cancel()


def _dask(study: Study, chunks: list[list[Task]], client: Any) -> Iterator[Rows]:
    from distributed import as_completed as dask_completed

    [shared] = client.scatter([study], broadcast=True)
    futures = [client.submit(run_chunk, shared, chunk, pure=False) for chunk in chunks]
    try:
        for future in dask_completed(futures):
            yield future.result()
    finally:
        client.cancel(futures)


def connect(address: str, timeout: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address``; InputError if it fails."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--dask", address, "dask.distributed installed: pip install "
                         "'pneumo[studies]' (or 'dask[distributed]')") from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("--dask", address, f"the address of a running dask scheduler, e.g. "
                         f"tcp://host:8786 ({type(exc).__name__}: {exc})") from None


def execute(study: Study, tasks: Sequence[Task], workers: Any = None) -> Iterator[Rows]:
    """Run ``tasks`` of ``study`` on ``workers`` (see the module); yield rows chunk by chunk."""
    if not tasks:
        return iter(())
    if workers is None:
        workers = default_workers()
    if isinstance(workers, bool):
        raise InputError("workers", workers, "a number of processes, an executor, a dask Client "
                         "or a map-like callable")
    if isinstance(workers, int):
        if workers < 1:
            raise InputError("--workers", workers, "a number of processes >= 1")
        n = min(workers, len(tasks))
        chunks = chunked(tasks, chunk_size(len(tasks), n))
        return _serial(study, chunks) if n == 1 else _local(study, chunks, n)
    if isinstance(workers, str):
        return _dask_owned(study, tasks, workers)
    if _is_dask_client(workers):
        info: dict[str, Any] = workers.scheduler_info()
        n = max(1, len(info.get("workers", {})))
        return _dask(study, chunked(tasks, chunk_size(len(tasks), n)), workers)
    if isinstance(workers, Executor):
        n = getattr(workers, "_max_workers", default_workers())
        return _executor(study, chunked(tasks, chunk_size(len(tasks), n)), workers)
    if callable(workers):
        mapper: Callable[..., Any] = workers
        chunks = chunked(tasks, chunk_size(len(tasks), default_workers()))
        return iter(mapper(functools.partial(run_chunk, study), chunks))
    raise InputError("workers", workers, "a number of processes, an executor, a dask Client or "
                     "a map-like callable")


def _dask_owned(study: Study, tasks: Sequence[Task], address: str) -> Iterator[Rows]:
    client = connect(address)
    try:
        n = max(1, len(client.scheduler_info().get("workers", {})))
        yield from _dask(study, chunked(tasks, chunk_size(len(tasks), n)), client)
    finally:
        client.close()


@contextmanager
def open_workers(study: Study, workers: Any = None) -> Iterator[Any]:
    """``workers`` kept open for many :func:`execute` calls (an optimiser's generations).

    A number of processes becomes one process pool, started once (each process
    loads the study once); an address becomes one Dask client.  Anything else
    is passed through.
    """
    if workers is None:
        workers = default_workers()
    if isinstance(workers, int) and not isinstance(workers, bool) and workers > 1:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=_context(),
                                   initializer=init_worker, initargs=(study,))
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    elif isinstance(workers, str):
        client = connect(workers)
        try:
            yield client
        finally:
            client.close()
    else:
        yield workers
