"""``pneumo serve``: a local web page to pick a scenario, edit it, run it and watch it.

The page (``static/``) ships inside the package: no script, style or font
comes from the internet.  Simulations run in a fixed pool of worker processes
(:mod:`pneumo.teaching.pool`), never on the request loop; at most
``Limits.queue`` requests run or wait at once; simulated time, steps, recorded
values, wall-clock time, answer size and request body are capped
(:mod:`pneumo.teaching.limits`), and so are the answers held for clients slow to
read them (:mod:`pneumo.teaching.outbox`), each refusal with a message that says
which limit and how to change it.  Only the server's own page may call it (Host,
Origin and a JSON body are checked).  A request runs no code of its choosing: its
``control.controller`` is a built-in or the scenario's own, else a 403
(:mod:`pneumo.teaching.admission`).

API (JSON unless said otherwise):

``GET /api/scenarios``
    the scenarios offered, in groups
``GET /api/schema?scenario=ID``
    the form of a scenario: fields with key, value, unit and range
``POST /api/run`` ``{"scenario": ID, "overrides": ["KEY=VALUE", ...]}``
    the run's cut-away signals, metrics and valve commands
``POST /api/validate`` (same body)
    whether the values are accepted (``ok``), else the command line's error and its key;
    checked in a worker under the run's budget
``POST /api/csv``, ``POST /api/scenario``, ``POST /api/schematic`` (same body)
    the run as CSV (as ``pneumo run --csv``), the scenario as a TOML file and its
    circuit diagram as SVG (as ``pneumo schematic``)
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import AsyncIterator, Callable, Iterable
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.requests import ClientDisconnect

from pneumo.teaching import jobs
from pneumo.teaching.admission import ForeignCodeError
from pneumo.teaching.catalogue import Entry, catalogue
from pneumo.teaching.jobs import Limits
from pneumo.teaching.limits import OriginGuard
from pneumo.teaching.outbox import Outbox
from pneumo.teaching.pool import ClientGoneError, OverBudgetError, WorkerDiedError, WorkerPool

log = logging.getLogger("pneumo.serve")

#: longest override list and override a request may carry
MAX_OVERRIDES = 200
MAX_OVERRIDE_CHARS = 400


def static_folder() -> Path:
    """The folder of the page's files inside the installed package."""
    return Path(str(resources.files("pneumo.teaching").joinpath("static")))


class _RefusedError(Exception):
    def __init__(self, status: int, message: str, key: str = ""):
        super().__init__(message)
        self.status = status
        self.key = key


def _error(status: int, message: str, key: str = "") -> JSONResponse:
    return JSONResponse({"ok": False, "error": message, "key": key}, status_code=status)


class Service:
    """The state of one server: scenarios, limits, the worker pool and the admission count."""

    def __init__(self, entries: dict[str, Entry], limits: Limits):
        self.entries = entries
        self.limits = limits
        self.pending = 0
        self.pool: WorkerPool | None = None
        self.outbox: Outbox | None = None

    def start(self) -> None:
        """Start the worker processes (from within the event loop)."""
        if self.pool is None:
            self.pool = WorkerPool(self.limits.workers, warm=jobs.warm_up,
                                   memory=self.limits.max_memory)
        self.pool.start()

    def stop(self) -> None:
        """Stop the worker processes."""
        if self.pool is not None:
            self.pool.stop()
            self.pool = None

    def entry(self, scenario: Any) -> Entry:
        """The catalogue's entry of a scenario id."""
        entry = self.entries.get(scenario) if isinstance(scenario, str) else None
        if entry is None:
            raise _RefusedError(404, f"scenario = {scenario!r}: not one of this server's "
                           f"scenarios; see /api/scenarios", "scenario")
        return entry

    def target(self, scenario: Any) -> str:
        """What :func:`pneumo.load` takes for a scenario id of the catalogue."""
        entry = self.entry(scenario)
        return entry.id if entry.group == "built-in" else str(entry.path)

    def job(self, body: dict[str, Any]) -> tuple[str, list[str], Limits, str | None]:
        """The arguments of a job of :mod:`pneumo.teaching.jobs` for a request body: the
        scenario, the overrides, the limits and the one controller file it may run."""
        return (self.target(body.get("scenario")), body.get("overrides", []), self.limits,
                self.entry(body.get("scenario")).controller)

    async def submit(self, fn: Callable[..., dict[str, Any]], *args: Any,
                     request: Request | None = None) -> dict[str, Any]:
        """Run ``fn(*args)`` in a worker, unless ``Limits.queue`` requests are already in.

        The run has ``Limits.max_seconds`` of wall-clock time, and is stopped when
        the client of ``request`` disconnects.
        """
        if self.pending >= self.limits.queue:
            raise _RefusedError(503, f"the server is busy: {self.pending} runs are running or "
                           f"waiting, at most {self.limits.queue} (pneumo serve --queue); "
                           "try again shortly")
        self.start()
        assert self.pool is not None
        gone = request.is_disconnected if request is not None else None
        self.pending += 1
        try:
            return await self.pool.run(fn, args, self.limits.max_seconds, gone)
        except OverBudgetError:
            raise _RefusedError(503, f"the run took more than this server's "
                           f"{self.limits.max_seconds:g} s of computing time (pneumo serve "
                           "--max-seconds) and was stopped; shorten simulation.t_end or "
                           "simplify the circuit") from None
        except WorkerDiedError:
            raise _RefusedError(503, "the worker process running this request died, and so "
                           "did the one it was retried on; try again shortly") from None
        except ClientGoneError:
            log.warning("pneumo serve: a client went away; its run was stopped")
            raise _RefusedError(499, "the client went away") from None
        finally:
            self.pending -= 1


async def _body(request: Request, limit: int, seconds: float = 10.0) -> dict[str, Any]:
    """The JSON body ``{"scenario": ID, "overrides": [...]}``, read at most ``limit`` bytes."""
    declared = request.headers.get("content-length")
    # float, not int: the header may have thousands of digits (int() refuses over 4300)
    if declared is not None and declared.isdigit() and float(declared) > limit:
        raise _RefusedError(413, f"the request body has {float(declared):g} bytes, more "
                            f"than this server's {limit}")
    chunks: list[bytes] = []
    size = 0

    async def read() -> None:
        nonlocal size
        async for chunk in request.stream():
            size += len(chunk)
            if size > limit:
                raise _RefusedError(413, f"the request body has more than this server's "
                               f"{limit} bytes")
            chunks.append(chunk)

    try:
        await asyncio.wait_for(read(), timeout=seconds)
    except TimeoutError:
        raise _RefusedError(408, f"the request body took more than {seconds:g} s to "
                       "arrive") from None
    except ClientDisconnect:
        log.warning("pneumo serve: a client went away while sending its request")
        raise _RefusedError(400, "the client went away") from None
    try:
        body = json.loads(b"".join(chunks) or b"{}")
    except (ValueError, UnicodeDecodeError):
        raise _RefusedError(400, "the request body is not JSON") from None
    except RecursionError:
        raise _RefusedError(400, "the request body nests too deep: a JSON object "
                       '{"scenario": ID, "overrides": [...]}') from None
    if not isinstance(body, dict):
        raise _RefusedError(400, "the request body is not a JSON object")
    overrides = body.get("overrides", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise _RefusedError(400, "overrides: a list of KEY=VALUE strings", "overrides")
    if len(overrides) > MAX_OVERRIDES or any(len(o) > MAX_OVERRIDE_CHARS for o in overrides):
        raise _RefusedError(413, f"overrides: at most {MAX_OVERRIDES}, each at most "
                       f"{MAX_OVERRIDE_CHARS} characters", "overrides")
    return body


def _answer(out: dict[str, Any]) -> Response:
    if "body" in out:  # rendered by the worker
        return Response(out["body"], media_type="application/json")
    if out.get("ok"):
        return JSONResponse(out)
    return _error(int(out.get("status", 400)), str(out.get("error")), str(out.get("key", "")))


def create_app(entries: dict[str, Entry] | None = None, limits: Limits | None = None,
               hosts: Iterable[str] = ()) -> Any:
    """The application of ``pneumo serve``: the FastAPI app behind :class:`OriginGuard`.

    Parameters
    ----------
    entries : dict, optional
        The scenarios offered (default: the built-in ones, see :func:`catalogue`).
    limits : Limits, optional
        Caps and pool size.
    hosts : iterable of str
        Host names besides loopback and IP addresses that requests may name.

    Between the guard and the FastAPI app, :class:`~pneumo.teaching.outbox.Outbox`
    bounds the answers held for slow readers.  The guard's ``state.service`` holds
    the pool.
    """
    service = Service(entries if entries is not None else catalogue(), limits or Limits())

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        service.start()
        try:
            yield
        finally:
            service.stop()

    app = FastAPI(title="pneumo", lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.service = service
    static = static_folder()

    @app.exception_handler(_RefusedError)
    async def refused(request: Request, exc: _RefusedError) -> JSONResponse:
        return _error(exc.status, str(exc), exc.key)

    @app.get("/", include_in_schema=False)
    async def index() -> FileResponse:
        return FileResponse(static / "index.html", media_type="text/html")

    @app.get("/api/scenarios")
    async def scenarios() -> dict[str, Any]:
        return {"scenarios": [{"id": e.id, "group": e.group, "description": e.description}
                              for e in service.entries.values()],
                "default": "paper" if "paper" in service.entries else next(
                    iter(service.entries), None)}

    @app.get("/api/limits")
    async def limits_() -> dict[str, Any]:
        lim = service.limits
        pool = service.pool
        return {"max_time": lim.max_time, "max_points": lim.max_points,
                "max_body": lim.max_body, "workers": lim.workers, "queue": lim.queue,
                "max_seconds": lim.max_seconds, "max_steps": lim.max_steps,
                "max_values": lim.max_values, "max_answer": lim.max_answer,
                "max_memory": lim.max_memory,
                "max_queued_client": lim.max_queued_client, "max_queued": lim.max_queued,
                "queued": service.outbox.total_held if service.outbox is not None else 0,
                "pending": service.pending,
                "worker_pids": pool.pids() if pool is not None else [],
                "idle_workers": pool.idle.qsize() if pool is not None and pool.idle else 0,
                "pool": dict(pool.stats) if pool is not None else {}}

    @app.get("/api/schema")
    async def schema(scenario: str) -> Response:
        target = service.target(scenario)
        return _answer(await asyncio.to_thread(jobs.schema, target))

    @app.post("/api/run")
    async def run(request: Request) -> Response:
        body = await _body(request, service.limits.max_body, service.limits.body_seconds)
        return _answer(await service.submit(jobs.simulate, *service.job(body),
                                            request=request))

    @app.post("/api/validate")
    async def validate(request: Request) -> Response:
        # in a worker, as a run: loading a scenario is work of the request's choosing, so it
        # has the run's wall-clock and memory budget. Answered 200 when the check itself
        # succeeded ("ok" says if the values do); a controller not offered is a 403 as for
        # a run
        body = await _body(request, service.limits.max_body, service.limits.body_seconds)
        out = await service.submit(jobs.validate, *service.job(body), request=request)
        if out.get("status") == ForeignCodeError.status:
            return _answer(out)
        out.pop("status", None)
        return JSONResponse(out)

    async def _file(request: Request, fn: Callable[..., dict[str, Any]], suffix: str,
                    media: str) -> Response:
        body = await _body(request, service.limits.max_body, service.limits.body_seconds)
        out = await service.submit(fn, *service.job(body), request=request)
        if not out.get("ok"):
            return _answer(out)
        name = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in out["name"])
        return Response(out["text"], media_type=media, headers={
            "Content-Disposition": f'attachment; filename="{name}{suffix}"'})

    @app.post("/api/csv")
    async def csv(request: Request) -> Response:
        return await _file(request, jobs.csv, ".csv", "text/csv")

    @app.post("/api/scenario")
    async def scenario_file(request: Request) -> Response:
        return await _file(request, jobs.scenario_file, ".toml", "application/toml")

    @app.post("/api/schematic")
    async def schematic_file(request: Request) -> Response:
        return await _file(request, jobs.schematic, ".svg", "image/svg+xml")

    @app.post("/api/preview")
    async def preview(request: Request) -> Response:
        # the circuit and the cylinder at rest, in a worker under the runs' budget
        body = await _body(request, service.limits.max_body, service.limits.body_seconds)
        return _answer(await service.submit(jobs.preview, *service.job(body),
                                            request=request))

    app.mount("/static", StaticFiles(directory=static), name="static")
    outbox = Outbox(app, service.limits.max_queued_client, service.limits.max_queued)
    service.outbox = outbox
    guard = OriginGuard(outbox, hosts)
    guard.state = app.state  # type: ignore[attr-defined]
    return guard
