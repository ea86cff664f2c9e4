"""A real ``pneumo serve`` on loopback for the server and browser tests.

:func:`served` starts ``python -m pneumo serve --port 0`` in a subprocess, reads
the address it prints and stops it (SIGINT, then SIGKILL) at the end.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]


@contextmanager
def served(*args: str, cwd: Path | None = None,
           env: dict[str, str] | None = None) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """Start ``pneumo serve`` on a free port; yields its base URL and the process.

    The pneumo the tests import (the installed one), or as ``env`` finds it.
    """
    if env is None:
        env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-m", "pneumo", "serve", "--port", "0", *args],
                            cwd=cwd or ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        match = re.search(r"http://\S+/", line)
        if match is None:
            err = proc.stderr.read() if proc.stderr else ""
            raise RuntimeError(f"pneumo serve did not start: {line!r} {err}")
        url = match.group(0).rstrip("/")
        for _ in range(600):  # the page answers once uvicorn runs
            try:
                if httpx.get(f"{url}/api/limits", timeout=5).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        yield url, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def tree_rss(pid: int) -> tuple[int, int]:
    """Resident memory [bytes] of a process and all its descendants, and their count."""
    total, count, todo = 0, 0, [pid]
    while todo:
        p = todo.pop()
        try:
            status = Path(f"/proc/{p}/status").read_text()
        except OSError:
            continue
        m = re.search(r"VmRSS:\s+(\d+) kB", status)
        total += int(m.group(1)) * 1024 if m else 0
        count += 1
        for task in Path(f"/proc/{p}/task").iterdir():
            with suppress(OSError):
                todo += [int(c) for c in (task / "children").read_text().split()]
    return total, count
