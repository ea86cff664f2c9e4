"""The answers of ``pneumo serve`` waiting for slow readers: bounded per client and in all.

An answer (a run's JSON, a CSV) is one bytes object of up to ``Limits.max_answer``
bytes.  Handed to the connection whole, it would sit in the server's memory for as
long as its client takes to read it, and eight clients that never read held eight
answers (+80 MB).  :class:`Outbox` (ASGI middleware) instead

* counts every answer larger than :data:`CHUNK` from the moment it is ready until its
  last byte has been handed to the connection, per client address and in all;
* refuses an answer that would take its client beyond ``per_client`` bytes, or all
  clients beyond ``total``, with a 503 that says so (the answer is dropped at once);
* hands the rest over :data:`CHUNK` bytes at a time, each only once the connection
  has taken the one before (uvicorn waits for its write buffer to drain), so the
  connection itself never holds more than about two chunks.

A client that takes nothing of its answer for the client timeout has its
connection closed (:class:`pneumo.teaching.limits.TimedH11Protocol`), which ends
the hand-over and frees its share.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: the piece of an answer handed to the connection at a time [bytes]
CHUNK = 64 * 1024

log = logging.getLogger("pneumo.serve")


def _mib(size: int) -> str:
    return f"{size / 2**20:.1f} MiB"


class Outbox:
    """ASGI middleware bounding the bytes of answers held for their clients.

    Parameters
    ----------
    app : ASGI application
        The application whose answers are bounded.
    per_client : int
        Most bytes of answers held for one client address [bytes].
    total : int
        Most bytes of answers held for all clients together [bytes].

    Attributes
    ----------
    held : dict
        Bytes held now, by client address.
    total_held : int
        Bytes held now for all clients.
    refused : int
        Answers refused so far for want of room.
    """

    def __init__(self, app: ASGIApp, per_client: int, total: int):
        self.app = app
        self.per_client = per_client
        self.total = total
        self.held: dict[str, int] = {}
        self.total_held = 0
        self.refused = 0

    def _room(self, client: str, size: int) -> str | None:
        """Why an answer of ``size`` bytes cannot be held for ``client`` (None: it can)."""
        mine = self.held.get(client, 0)
        if mine + size > self.per_client:
            return (f"this client already has {_mib(mine)} of answers it has not read, and "
                    f"this one is {_mib(size)}: at most {_mib(self.per_client)} per client")
        if self.total_held + size > self.total:
            return (f"the server holds {_mib(self.total_held)} of answers its clients have not "
                    f"read, and this one is {_mib(size)}: at most {_mib(self.total)} in all")
        return None

    def _take(self, client: str, size: int) -> None:
        self.held[client] = self.held.get(client, 0) + size
        self.total_held += size

    def _give_back(self, client: str, size: int) -> None:
        left = self.held.get(client, 0) - size
        if left > 0:
            self.held[client] = left
        else:
            self.held.pop(client, None)
        self.total_held -= size

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        peer = scope.get("client")
        client = str(peer[0]) if peer else ""
        start: Message | None = None  # held back until the first body says how large
        refused = False

        async def bounded(message: Message) -> None:
            nonlocal start, refused
            if refused:
                return
            if message["type"] == "http.response.start":
                start = message
                return
            if message["type"] != "http.response.body":
                await send(message)
                return
            body = bytes(message.get("body", b""))
            more = bool(message.get("more_body", False))
            if len(body) <= CHUNK:
                if start is not None:
                    await send(start)
                    start = None
                await send(message)
                return
            why = self._room(client, len(body)) if start is not None else None
            if why is not None:
                refused = True
                start = None
                self.refused += 1
                log.warning("pneumo serve: refused an answer of %s to %s: %s", _mib(len(body)),
                            client or "a client", why)
                await _busy(send, f"{why}; read the answers asked for, or try again shortly")
                return
            self._take(client, len(body))
            try:
                if start is not None:
                    await send(start)
                    start = None
                view = memoryview(body)
                for at in range(0, len(body), CHUNK):
                    last = at + CHUNK >= len(body)
                    await send({"type": "http.response.body",
                                "body": bytes(view[at:at + CHUNK]),
                                "more_body": more or not last})
            finally:
                self._give_back(client, len(body))

        await self.app(scope, receive, bounded)


async def _busy(send: Send, message: str) -> None:
    body = json.dumps({"ok": False, "error": message, "key": ""}).encode()
    await send({"type": "http.response.start", "status": 503,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
