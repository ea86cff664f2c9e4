"""What keeps one request, one page or one slow client from taking ``pneumo serve`` down.

* :func:`bounded` gives a run the server's budget of work before it starts:
  its steps (and so its recorded samples and memory) at most
  ``Limits.max_steps`` and at most ``Limits.max_values`` recorded state values;
  a request that asks for more is refused with the command line's kind of
  message.  The wall-clock budget (``Limits.max_seconds``) is enforced by the
  pool (:mod:`pneumo.teaching.pool`), which stops the worker.
* :class:`OriginGuard` refuses what a web page on another site could make the
  browser send: a request whose ``Host`` is not this server's (DNS rebinding),
  whose ``Origin`` is another site's, or a ``POST`` whose body is not declared
  JSON (a cross-site form or ``text/plain`` fetch needs no CORS preflight).
* :class:`TimedH11Protocol` closes a connection that has not sent a whole
  request head within ``HEAD_TIMEOUT`` seconds of opening (or of its last
  answer), and one that takes nothing of its answer for as long: a slow-loris
  client, or one that never reads, holds a socket for seconds, not forever.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import json
import logging
from collections.abc import Awaitable, Callable, Iterable, MutableMapping
from typing import Any

from uvicorn.protocols.http.h11_impl import H11Protocol

from pneumo.errors import InputError
from pneumo.io.addresses import is_loopback

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: seconds a connection may take to send a request head
HEAD_TIMEOUT = 10.0
#: host names that always mean this computer

log = logging.getLogger("pneumo.serve")


def bounded(sim: Any, limits: Any) -> Any:
    """``sim`` with its step budget cut to the server's; refuse a request for more.

    ``simulation.max_steps`` set by the request above the server's cap is
    refused; the scenario's own (default 2 000 000) is lowered to the cap,
    which is the smaller of ``limits.max_steps`` and ``limits.max_values``
    divided by the number of states (each step records every state).
    """
    scenario = sim.scenario
    states = max(1, len(sim.network.y0))
    cap = max(10, min(limits.max_steps, limits.max_values // states))
    asked = scenario.simulation.max_steps
    if asked <= cap:
        return sim
    if "simulation.max_steps" in scenario.set_keys:
        raise InputError("simulation.max_steps", asked, f"at most {cap} on this server for "
                         f"this scenario ({states} states; pneumo serve --max-steps)",
                         "--set")
    settings = scenario.simulation.model_copy(update={"max_steps": cap})
    sim.scenario = dataclasses.replace(scenario, simulation=settings)
    return sim


def _host_name(value: str) -> str:
    """The host of a ``Host`` header or an origin's authority, without port or brackets.

    >>> _host_name("127.0.0.1:8765"), _host_name("[::1]:80"), _host_name("LocalHost")
    ('127.0.0.1', '::1', 'localhost')
    """
    value = value.strip().lower()
    if value.startswith("["):
        return value[1:value.find("]")] if "]" in value else value
    if value.count(":") == 1:
        return value.split(":")[0]
    return value


def host_allowed(host: str, extra: Iterable[str] = ()) -> bool:
    """A ``Host`` a browser sends to this server: loopback, an IP address, or a name given.

    An attacker's page reaches a local server by DNS rebinding only under its
    own domain name, so a name that is not this computer's is refused; an IP
    address cannot be rebound.

    >>> host_allowed("127.0.0.1:8765"), host_allowed("evil.example:8765")
    (True, False)
    """
    name = _host_name(host)
    if not name:
        return False
    if is_loopback(name) or name in {_host_name(e) for e in extra}:
        return True
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


def _reject(status: int, message: str) -> tuple[int, bytes]:
    return status, json.dumps({"ok": False, "error": message, "key": ""}).encode()


class OriginGuard:
    """ASGI middleware: this server's own Host and Origin only, and JSON bodies only."""

    def __init__(self, app: ASGIApp, hosts: Iterable[str] = ()):
        self.app = app
        self.hosts = tuple(hosts)

    def check(self, scope: Scope) -> tuple[int, bytes] | None:
        """The refusal of a request, or None when it may go on."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                   for k, v in scope.get("headers", [])}
        host = headers.get("host", "")
        if not host_allowed(host, self.hosts):
            return _reject(421, f"Host {host!r} is not this server's: open the address "
                           "pneumo serve printed")
        origin = headers.get("origin")
        if origin is not None:
            scheme, _, authority = origin.partition("://")
            if scheme not in ("http", "https") or authority.lower() != host.lower():
                return _reject(403, f"a request from the page {origin!r}: this server answers "
                               "only its own page")
        if scope.get("method") == "POST":
            kind = headers.get("content-type", "").split(";")[0].strip().lower()
            if kind != "application/json":
                return _reject(415, f"Content-Type {kind or 'none'!r}: a JSON body "
                               "(Content-Type: application/json)")
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            refusal = self.check(scope)
            if refusal is not None:
                status, body = refusal
                await send({"type": "http.response.start", "status": status,
                            "headers": [(b"content-type", b"application/json"),
                                        (b"content-length", str(len(body)).encode())]})
                await send({"type": "http.response.body", "body": body})
                return
        await self.app(scope, receive, send)


class TimedH11Protocol(H11Protocol):
    """uvicorn's HTTP/1.1 protocol, closing connections too slow to send a request head."""

    head_timeout = HEAD_TIMEOUT

    def connection_made(self, transport: Any) -> None:
        super().connection_made(transport)
        self._head_deadline: Any = self.loop.call_later(self.head_timeout, self._too_slow)
        self._stall: Any = None
        self._stalled = False

    def pause_writing(self) -> None:
        # the client has not taken what was written: it has head_timeout to take some
        super().pause_writing()
        if self._stall is None:
            self._stall = self.loop.call_later(self.head_timeout, self._not_reading)

    def resume_writing(self) -> None:
        super().resume_writing()
        if self._stall is not None:
            self._stall.cancel()
            self._stall = None

    def _not_reading(self) -> None:
        self._stall = None
        self._stalled = True
        client = f"{self.client[0]}:{self.client[1]}" if self.client else "a client"
        log.warning("pneumo serve: closed %s: it took nothing of its answer for %g s",
                    client, self.head_timeout)
        self.transport.abort()  # close() would wait for the client to read what is queued

    def _busy(self) -> bool:
        return self.cycle is not None and not self.cycle.response_complete

    def handle_events(self) -> None:
        super().handle_events()
        if self._busy() and self._head_deadline is not None:
            self._head_deadline.cancel()
            self._head_deadline = None

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if self._head_deadline is not None:
            self._head_deadline.cancel()
        self._head_deadline = None
        if not self.transport.is_closing():
            self._head_deadline = self.loop.call_later(self.head_timeout, self._too_slow)

    def connection_lost(self, exc: Exception | None) -> None:
        if getattr(self, "_head_deadline", None) is not None:
            self._head_deadline.cancel()
            self._head_deadline = None
        if getattr(self, "_stall", None) is not None:
            self._stall.cancel()
            self._stall = None
        if self._busy() and not getattr(self, "_stalled", False):
            client = f"{self.client[0]}:{self.client[1]}" if self.client else "a client"
            log.warning("pneumo serve: %s disconnected before its answer", client)
        super().connection_lost(exc)

    def _too_slow(self) -> None:
        self._head_deadline = None
        if self._busy() or self.transport.is_closing():
            return
        client = f"{self.client[0]}:{self.client[1]}" if self.client else "a client"
        log.warning("pneumo serve: closed %s: no whole request within %g s", client,
                    self.head_timeout)
        self.transport.close()
