"""The default solver: the RODAS4 hybrid integrator compiled whole by numba.

``pip install`` compiles the kernel ahead of time into the extension module
``pneumo.solvers._kernel_aot`` (see :mod:`pneumo.solvers.aot`); it is used when
its sources hash matches the installed sources.  Otherwise (a source checkout, an
edited kernel, ``PNEUMO_JIT=1``) numba compiles the kernel on first use and
caches it on disk (``$PNEUMO_CACHE_DIR`` or ``~/.cache/pneumo``), in a folder
named after the same hash, so that an edited physics function never meets a
stale cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pneumo.circuit.layout import Inputs
from pneumo.errors import SolverError
from pneumo.solvers import kernel, rodas
from pneumo.solvers.base import RawSolution, failure_state

if TYPE_CHECKING:
    from pneumo.circuit.network import Network

_KERNEL_SOURCES = (
    "_jit.py",
    "circuit/layout.py",
    "circuit/state.py",
    "control/interface.py",
    "control/loop_core.py",
    "control/noise.py",
    "control/scan.py",
    "control/sensing.py",
    "control/track.py",
    "physics/constants.py",
    "physics/cushion.py",
    "physics/fanno.py",
    "physics/flow.py",
    "physics/gas.py",
    "physics/lines.py",
    "physics/mechanics.py",
    "physics/pipe_regimes.py",
    "physics/pipe_partials.py",
    "physics/pipeflow.py",
    "physics/spool.py",
    "solvers/jacobian.py",
    "solvers/kernel.py",
    "solvers/rodas.py",
)

_compiled: dict[str, Callable[..., Any]] = {}

def kernel_digest() -> str:
    """SHA-256 of the kernel's source files: names its cache and its ahead-of-time build."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for rel in _KERNEL_SOURCES:
        digest.update((root / rel).read_bytes())
    return digest.hexdigest()


def cache_dir() -> Path:
    """Folder of the compiled-kernel cache for the current kernel sources."""
    base = os.environ.get("PNEUMO_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "pneumo"
    )
    return Path(base) / f"kernel-{kernel_digest()[:16]}"


def _ahead_of_time() -> Any:
    """The kernel compiled at install time, if it exists and matches these sources."""
    try:
        from pneumo.solvers import _kernel_aot  # type: ignore[attr-defined]
    except ImportError:
        return None
    if _kernel_aot.kernel_id() != int(kernel_digest()[:15], 16):
        return None
    return _kernel_aot


def kernel_kind() -> str:
    """``"ahead-of-time"`` when the install-time kernel is used, else ``"jit"`` (numba)."""
    if os.environ.get("PNEUMO_JIT"):
        return "jit"
    return "ahead-of-time" if _ahead_of_time() is not None else "jit"


def compiled(name: str, func: Callable[..., Any], signature: str | None = None
             ) -> Callable[..., Any]:
    """The compiled entry point ``name``: the ahead-of-time module's where it matches these
    sources, else ``func`` compiled by numba (for ``signature`` when given: an entry that
    takes a first-class function, as the closed loop takes the controller's step, needs
    its signature).  The entry points are listed in :mod:`pneumo.kernel_entries`."""
    if name not in _compiled and kernel_kind() == "ahead-of-time":
        _compiled[name] = getattr(_ahead_of_time(), name)
    if name not in _compiled:
        from pneumo._jit import compile_graph

        if signature is not None:
            with _at_opt_level_2():
                _compiled[name] = compile_graph(func, str(cache_dir()), signature=signature)
        else:
            _compiled[name] = _AtOptLevel2(compile_graph(func, str(cache_dir())))
        _prune_old_caches()
    return _compiled[name]


class _AtOptLevel2:
    """Calls a dispatcher; its first call (which compiles) runs at LLVM -O2.

    -O2 compiles this kernel faster than numba's default -O3 and, measured, runs
    it as fast.  The level is set only around the compiling call, so the user's
    own numba code keeps its level; an explicit NUMBA_OPT of the user's wins.
    """

    def __init__(self, dispatcher: Any):
        self.dispatcher = dispatcher
        self.compiled = False

    @property
    def loaded(self) -> bool:
        """The machine code is loaded: a call runs it and nothing else."""
        if not self.compiled and self.dispatcher.signatures:
            self.compiled = True
        return self.compiled

    def __call__(self, *args: Any) -> Any:
        # asking numba for its signatures costs more than a short run: ask once
        if self.compiled or self.dispatcher.signatures:
            self.compiled = True
            return self.dispatcher(*args)
        with _at_opt_level_2():
            return self.dispatcher(*args)


@contextlib.contextmanager
def _at_opt_level_2() -> Iterator[None]:
    """numba compiles at LLVM -O2 inside (unless the user's NUMBA_OPT says otherwise)."""
    if "NUMBA_OPT" in os.environ:
        yield
        return
    from numba.core import config as numba_config

    config: Any = numba_config
    previous = config.OPT
    config.OPT = type(previous)(2)
    try:
        yield
    finally:
        config.OPT = previous


def _prune_old_caches(max_age_days: float = 30.0) -> None:
    """Remove kernel caches of other pneumo versions not used for ``max_age_days``."""
    import shutil
    import time

    current = cache_dir()
    cutoff = time.time() - max_age_days * 86400.0
    if not current.parent.is_dir():
        return
    for folder in current.parent.glob("kernel-*"):
        try:
            if folder != current and folder.stat().st_mtime < cutoff:
                shutil.rmtree(folder, ignore_errors=True)
        except OSError:
            continue


#: a compiled call returns to Python after about this much wall-clock time [s], so that
#: a pending SIGINT or SIGTERM is handled (the interpreter runs signal handlers only
#: between its own instructions, never inside machine code)
SLICE_SECONDS = 0.2
#: the steps of a first slice, before the cost of a step is known: S1 takes about 160
#: steps and the seed paper's run about 1,000 per piece, so they run in one slice
FIRST_SLICE_STEPS = 2_000


def call_compiled(func: Callable[..., Any], *args: Any) -> Any:
    """``func(*args)`` with SIGINT and SIGTERM held back until it returns.

    The interpreter runs a signal's handler at its next instruction, and a compiled
    call may run some (numba calls back into Python to box its results): a handler
    raising there would come back as a ``SystemError`` ("returned a result with an
    exception set"), or worse.  So while ``func`` runs, a signal whose handler is a
    Python function is only noted (:func:`_holding`); its handler runs once ``func``
    has returned.  A signal with the default action (a worker process's SIGTERM)
    acts at once, as before.  Outside the main thread (which alone runs handlers)
    nothing changes, nor in a first call that loads or compiles the kernel (seconds
    of Python, which a signal interrupts where it is).
    """
    if (threading.current_thread() is not threading.main_thread()
            or not getattr(func, "loaded", True)):
        try:
            return func(*args)
        except SystemError as exc:
            pending = _pending_signal(exc)
            if pending is None:
                raise
            raise pending from None
    for number in _HELD_BACK:
        handler = signal.getsignal(number)
        if callable(handler) and not hasattr(handler, "held_back"):
            signal.signal(number, _holding(handler))
    _HOLD.clear()
    _HOLD.append(0)
    try:
        return func(*args)
    finally:
        noted = _HOLD[1:]
        _HOLD.clear()
        if noted:
            handler = signal.getsignal(noted[0])
            if callable(handler):
                handler(noted[0], None)


def _pending_signal(exc: BaseException) -> BaseException | None:
    """The signal handler's exception (``KeyboardInterrupt``, the command line's SIGTERM)
    behind a ``SystemError`` from compiled code, if one is."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if not isinstance(cause, Exception):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None


#: the signals :func:`call_compiled` holds back
_HELD_BACK = (signal.SIGINT, signal.SIGTERM)
#: empty outside a compiled call; inside, a marker and the signals noted meanwhile
_HOLD: list[int] = []


def _holding(handler: Callable[..., Any]) -> Callable[[int, Any], None]:
    """``handler`` as it was, except inside :func:`call_compiled`, where the signal is
    only noted.  Installed once (setting a handler costs a system call; reading one
    does not), it stays: outside a compiled call it is ``handler``."""
    def hold(signum: int, frame: Any) -> None:
        if _HOLD:
            _HOLD.append(signum)
        else:
            handler(signum, frame)
    hold.held_back = handler  # type: ignore[attr-defined]
    return hold


def next_slice(done: int, elapsed: float, least: int = 100, most: int = 10_000_000) -> int:
    """How many steps (or scans) the next slice takes: as many as :data:`SLICE_SECONDS`
    holds at the cost measured so far, ``done`` of them in ``elapsed`` [s].

    >>> next_slice(1_000, 0.01)
    20000
    """
    if elapsed <= 0.0:
        return most
    return max(least, min(most, int(done * SLICE_SECONDS / elapsed)))


class FastSolver:
    """RODAS4 with events, compiled; the default."""

    name = "fast"

    def solve(self, net: Network, u: Inputs, y0: np.ndarray, mode0: np.ndarray, t0: float,
              t_end: float, rtol: float, max_step: float, max_steps: int = 2_000_000,
              h0: float = 0.0, fresh: bool = True, land: bool = True) -> RawSolution:
        """Integrate ``net`` under the inputs ``u`` from ``(t0, y0, mode0)`` towards ``t_end``
        (see :func:`pneumo.solvers.rodas.integrate` for ``h0``, ``fresh`` and ``land``).

        The compiled integrator runs in slices of a bounded number of steps (about
        :data:`SLICE_SECONDS` each), each resumed from where the last stopped (its state,
        modes and proposed step), so that a signal is seen between them.  Resuming
        takes the very steps of one call: only a chattering count at one instant
        (:data:`~pneumo.solvers.rodas.MAX_EVENTS_AT_ONE_TIME`) restarts at a slice's start.
        """
        integrate = compiled("integrate", rodas.integrate_flat)
        atol = rtol * net.scale
        arrays = net.plant_arrays()
        pieces: list[tuple[np.ndarray, ...]] = []
        totals = np.zeros(4, dtype=np.int64)
        used, limit = 0, min(max_steps, FIRST_SLICE_STEPS)
        started = time.perf_counter()
        while True:
            status, t_reached, h_next, t, y, mode, events, stats = call_compiled(
                integrate, y0, mode0, t0, t_end, h0, int(fresh), int(land), rtol, atol,
                max_step, limit, net.n_dyn, *arrays, *u)
            # a slice after the first repeats its starting state as its first record
            skip = 1 if pieces else 0
            pieces.append((t[skip:], y[skip:], mode[skip:], events))
            totals += stats
            used += limit
            if status != rodas.MAX_STEPS or used >= max_steps:
                break
            y0, mode0, t0, h0, fresh = y[-1], mode[-1], t_reached, h_next, False
            limit = min(max_steps - used, next_slice(used, time.perf_counter() - started))
        if len(pieces) > 1:
            t, y, mode, events = (np.concatenate(parts) for parts in zip(*pieces, strict=True))
        if status not in (rodas.OK, rodas.AT_END_STOP):
            raise SolverError(rodas.FAILURES.get(status, f"status {status}"), t_reached,
                              failure_state(net, u, y[-1]))
        return RawSolution(
            t=t[:, 0].copy(), y=y, mode=mode, events=events,
            stats={"accepted": int(totals[rodas.ST_ACCEPTED]),
                   "rejected": int(totals[rodas.ST_REJECTED]),
                   "rhs_evaluations": int(totals[rodas.ST_RHS]),
                   "jacobians": int(totals[rodas.ST_JACOBIANS])},
            at_end_stop=status == rodas.AT_END_STOP, h_next=h_next,
        )

    def signals(self, net: Network, u: Inputs, raw: RawSolution) -> tuple[np.ndarray, ...]:
        """Derived signals of every record, by the compiled signals pass, in slices of
        :data:`SIGNAL_ROWS` records (see :meth:`solve`).

        A slice starts one record early: a record's segment depends on the one before it.
        """
        run = compiled("signals", kernel.signals_flat)
        arrays = net.plant_arrays()
        rows = raw.t.size
        if rows <= SIGNAL_ROWS:
            return call_compiled(run, raw.t, raw.y, raw.mode, *arrays, *u)
        parts = []
        for r0 in range(0, rows, SIGNAL_ROWS):
            lead = 1 if r0 else 0
            r1 = min(rows, r0 + SIGNAL_ROWS)
            rows_of = slice(r0 - lead, r1)
            out = call_compiled(run, raw.t[rows_of], raw.y[rows_of], raw.mode[rows_of],
                                *arrays, *u)
            parts.append(tuple(a[lead:] for a in out))
        return tuple(np.concatenate(column) for column in zip(*parts, strict=True))


#: records per call of the compiled signals pass (a few microseconds each)
SIGNAL_ROWS = 50_000
