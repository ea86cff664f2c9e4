"""The worker processes of ``pneumo serve``: one run each at a time, stopped when over budget.

Each worker's address space is capped (``memory``): a run that needs more gets a
MemoryError in its worker, answered 413, and never takes the server's memory.

A :class:`WorkerPool` keeps ``n`` spawned processes, each serving requests
one after another over a pipe.  :meth:`WorkerPool.run` hands one request to an
idle worker and waits for its answer, but never longer than the run's
wall-clock budget, and never after its client has gone: the worker is then
killed (SIGKILL: a compiled kernel cannot be interrupted otherwise) and a fresh
one started in its place, so the pool always has ``n`` workers.  A worker that
dies on its own (killed from outside, out of memory) costs its request one retry
on another worker; only a second death is reported (:class:`WorkerDiedError`),
and other requests never notice.

Workers exit with the server, however it ends (see
:func:`pneumo.lifetime.die_with_parent`).
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import os
import time
from collections.abc import Awaitable, Callable
from multiprocessing.connection import Connection
from typing import Any

#: how often a waiting request checks that its client is still there [s]
POLL_S = 0.25


class WorkerDiedError(Exception):
    """The worker running a request died (twice: once more after a retry)."""


class OverBudgetError(Exception):
    """A run took longer than its wall-clock budget; its worker was replaced."""


class ClientGoneError(Exception):
    """The client disconnected before its run finished; its worker was replaced."""


def _limit_memory(limit: int | None) -> None:
    """Cap this process's address space at ``limit`` bytes (None: no cap): an allocation
    beyond it is a MemoryError in this worker, answered 413, not a server out of memory."""
    if limit is None:
        return
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _serve(conn: Connection, parent: int, warm: Callable[[], Any] | None,
           memory: int | None = None) -> None:
    """A worker's life: answer ``(fn, args)`` requests until the pipe closes."""
    from pneumo.lifetime import die_with_parent

    die_with_parent(parent)
    _limit_memory(memory)
    if warm is not None:
        with contextlib.suppress(Exception):
            warm()
    # ready: only now does the pool hand this worker requests, so that no run's wall-clock
    # budget pays for a fresh worker's start (about a second: imports, the compiled kernel)
    conn.send(_READY)
    while True:
        try:
            fn, args = conn.recv()
        except (EOFError, OSError):
            return
        try:
            out = fn(*args)
        except RecursionError:
            out = {"ok": False, "status": 400, "error": "the request nests too deep", "key": ""}
        except MemoryError:
            out = {"ok": False, "status": 413, "error": "the run needs more memory than this "
                   "server gives one run; shorten simulation.t_end", "key": ""}
        except Exception as exc:  # a bug: reported in one line, the worker lives on
            out = {"ok": False, "status": 500, "error": f"internal error: "
                   f"{type(exc).__name__}: {exc}", "key": ""}
        try:
            conn.send(out)
        except (OSError, ValueError):
            return


class Worker:
    """One spawned process and the pipe to it."""

    def __init__(self, ctx: Any, warm: Callable[[], Any] | None, memory: int | None = None):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, os.getpid(), warm, memory),
                                   name="pneumo-serve-worker", daemon=True)
        self.process.start()
        child.close()
        self.started = time.monotonic()

    @property
    def pid(self) -> int | None:
        """The worker's process id."""
        return self.process.pid

    def kill(self) -> None:
        """Stop the process at once and close the pipe."""
        with contextlib.suppress(OSError, ValueError, AttributeError):
            self.process.kill()
        with contextlib.suppress(OSError, ValueError, AssertionError):
            self.process.join(timeout=5)
        with contextlib.suppress(OSError):
            self.conn.close()


class WorkerPool:
    """``n`` worker processes (spawned: the server's threads are not copied)."""

    def __init__(self, n: int, warm: Callable[[], Any] | None = None,
                 memory: int | None = None):
        self.n = n
        self.warm = warm
        self.memory = memory
        self.ctx = multiprocessing.get_context("spawn")
        self.workers: list[Worker] = []
        self.idle: asyncio.Queue[Worker] | None = None
        #: counters for /api/limits and the tests
        self.stats = {"runs": 0, "killed_over_budget": 0, "over_budget_answered": 0,
                      "killed_client_gone": 0,
                      "died": 0, "retried": 0}

    def start(self) -> None:
        """Start the workers (call from within the event loop)."""
        if self.idle is not None:
            return
        self.idle = asyncio.Queue()
        for _ in range(self.n):
            self._add()

    def _add(self) -> None:
        worker = Worker(self.ctx, self.warm, self.memory)
        self.workers.append(worker)
        idle = self.idle
        assert idle is not None
        loop = asyncio.get_running_loop()
        fd = worker.conn.fileno()

        def ready() -> None:
            loop.remove_reader(fd)
            try:
                ok = worker.conn.recv() == _READY
            except (EOFError, OSError):
                ok = False
            if ok and self.idle is idle:
                idle.put_nowait(worker)
            elif self.idle is idle:  # died while starting: try once more, a little later
                self.stats["died"] += 1
                with contextlib.suppress(ValueError):
                    self.workers.remove(worker)
                worker.kill()
                loop.call_later(1.0, self._add_if_running, idle)

        loop.add_reader(fd, ready)

    def _add_if_running(self, idle: asyncio.Queue[Worker]) -> None:
        if self.idle is idle and len(self.workers) < self.n:
            self._add()

    def _replace(self, worker: Worker) -> None:
        worker.kill()
        with contextlib.suppress(ValueError):
            self.workers.remove(worker)
        if self.idle is not None:
            self._add()

    def stop(self) -> None:
        """Kill every worker (the server is stopping)."""
        self.idle = None
        for worker in self.workers:
            with contextlib.suppress(Exception):
                asyncio.get_running_loop().remove_reader(worker.conn.fileno())
            worker.kill()
        self.workers = []

    def pids(self) -> list[int]:
        """The process ids of the workers."""
        return [w.pid for w in self.workers if w.pid is not None]

    async def run(self, fn: Callable[..., dict[str, Any]], args: tuple[Any, ...],
                  seconds: float, gone: Callable[[], Awaitable[bool]] | None = None
                  ) -> dict[str, Any]:
        """``fn(*args)`` in a worker, within ``seconds`` of wall-clock time.

        Raises
        ------
        OverBudgetError
            The run took longer than ``seconds``.
        ClientGoneError
            ``gone()`` became true (the client disconnected) before the answer.
        WorkerDiedError
            The worker died, and the one the request was retried on too.
        """
        self.start()
        for attempt in range(2):
            try:
                return await self._once(fn, args, seconds, gone)
            except _DiedError:
                self.stats["died"] += 1
                if attempt == 0:
                    self.stats["retried"] += 1
        raise WorkerDiedError("the worker process running this request died (twice, with "
                              "one retry)")

    async def _once(self, fn: Callable[..., dict[str, Any]], args: tuple[Any, ...],
                    seconds: float, gone: Callable[[], Awaitable[bool]] | None
                    ) -> dict[str, Any]:
        assert self.idle is not None
        worker = await self.idle.get()
        if gone is not None and await gone():  # left while its request waited for a worker
            self.idle.put_nowait(worker)
            raise ClientGoneError("the client disconnected before its run started")
        loop = asyncio.get_running_loop()
        answer: asyncio.Future[Any] = loop.create_future()
        fd = worker.conn.fileno()

        def readable() -> None:
            if answer.done():
                return
            try:
                answer.set_result(worker.conn.recv())
            except (EOFError, OSError) as exc:
                answer.set_exception(_DiedError(str(exc)))
            except Exception as exc:  # an answer that cannot be unpickled
                answer.set_exception(exc)

        try:
            worker.conn.send((fn, args))
        except (OSError, ValueError):
            self._replace(worker)
            raise _DiedError("the worker's pipe is closed") from None
        loop.add_reader(fd, readable)
        deadline = loop.time() + seconds
        self.stats["runs"] += 1
        try:
            while True:
                left = deadline - loop.time()
                if left <= 0:
                    self.stats["killed_over_budget"] += 1
                    raise OverBudgetError(f"the run took more than {seconds:g} s")
                with contextlib.suppress(asyncio.TimeoutError):
                    result = await asyncio.wait_for(asyncio.shield(answer),
                                                    timeout=min(POLL_S, left))
                    loop.remove_reader(fd)
                    self.idle.put_nowait(worker)
                    late = loop.time() > deadline
                    break
                if gone is not None and await gone():
                    self.stats["killed_client_gone"] += 1
                    raise ClientGoneError("the client disconnected")
        except BaseException:
            with contextlib.suppress(Exception):
                loop.remove_reader(fd)
            self._replace(worker)
            raise
        if late:
            # answered, but after its budget (the answer and the deadline fell in one turn
            # of the event loop): over budget all the same, the worker is kept
            self.stats["over_budget_answered"] += 1
            raise OverBudgetError(f"the run took more than {seconds:g} s")
        return result


class _DiedError(Exception):
    pass


_READY = "pneumo-worker-ready"
