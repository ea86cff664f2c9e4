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
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pneumo.circuit.layout import Inputs
from pneumo.errors import SolverError
from pneumo.solvers import rodas
from pneumo.solvers.base import RawSolution, failure_state

if TYPE_CHECKING:
    from pneumo.circuit.network import Network

_KERNEL_SOURCES = (
    "_jit.py",
    "circuit/layout.py",
    "circuit/state.py",
    "control/interface.py",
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


def compiled(name: str) -> Callable[..., Any]:
    """The numba-compiled entry ``integrate`` (:func:`rodas.integrate_flat`), ``signals``
    (:func:`kernel.signals_flat`) or ``closed_loop``
    (:func:`pneumo.control.scan.closed_loop_flat`)."""
    if name not in _compiled and kernel_kind() == "ahead-of-time":
        _compiled[name] = getattr(_ahead_of_time(), name)
    if name not in _compiled:
        from pneumo._jit import compile_graph
        from pneumo.control import scan
        from pneumo.solvers import kernel
        from pneumo.solvers.signatures import SIGNATURES

        funcs: dict[str, Callable[..., Any]] = {
            "integrate": rodas.integrate_flat,
            "signals": kernel.signals_flat,
            "closed_loop": scan.closed_loop_flat,
        }
        func = funcs[name]
        # the closed loop takes the controller as a first-class function: compiled for its
        # signature, one build runs every controller
        if name == "closed_loop":
            with _at_opt_level_2():
                _compiled[name] = compile_graph(func, str(cache_dir()),
                                                signature=SIGNATURES[name])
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


class FastSolver:
    """RODAS4 with events, compiled; the default."""

    name = "fast"

    def solve(self, net: Network, u: Inputs, y0: np.ndarray, mode0: np.ndarray, t0: float,
              t_end: float, rtol: float, max_step: float, max_steps: int = 2_000_000,
              h0: float = 0.0, fresh: bool = True, land: bool = True) -> RawSolution:
        """Integrate ``net`` under the inputs ``u`` from ``(t0, y0, mode0)`` towards ``t_end``
        (see :func:`pneumo.solvers.rodas.integrate` for ``h0``, ``fresh`` and ``land``)."""
        integrate = compiled("integrate")
        atol = rtol * net.scale
        status, t_reached, h_next, t, y, mode, events, stats = integrate(
            y0, mode0, t0, t_end, h0, int(fresh), int(land), rtol, atol, max_step, max_steps,
            net.n_dyn, *net.plant_arrays(), *u,
        )
        if status not in (rodas.OK, rodas.AT_END_STOP):
            raise SolverError(rodas.FAILURES.get(status, f"status {status}"), t_reached,
                              failure_state(net, u, y[-1]))
        return RawSolution(
            t=t[:, 0].copy(), y=y, mode=mode, events=events,
            stats={"accepted": int(stats[rodas.ST_ACCEPTED]),
                   "rejected": int(stats[rodas.ST_REJECTED]),
                   "rhs_evaluations": int(stats[rodas.ST_RHS]),
                   "jacobians": int(stats[rodas.ST_JACOBIANS])},
            at_end_stop=status == rodas.AT_END_STOP, h_next=h_next,
        )

    def signals(self, net: Network, u: Inputs, raw: RawSolution) -> tuple[np.ndarray, ...]:
        """Derived signals of every record, by the compiled signals pass."""
        return compiled("signals")(raw.t, raw.y, raw.mode, *net.plant_arrays(), *u)
