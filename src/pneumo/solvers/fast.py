"""The default solver: the RODAS4 hybrid integrator compiled whole by numba.

Compilation happens once per process on first use and is cached on disk
(``$PNEUMO_CACHE_DIR`` or ``~/.cache/pneumo``), in a folder named after a hash of
the kernel sources, so that an edited physics function never meets a stale cache.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pneumo.circuit.network import Network
from pneumo.errors import SolverError
from pneumo.solvers import rodas
from pneumo.solvers.base import RawSolution, failure_state

_KERNEL_SOURCES = (
    "_jit.py",
    "circuit/network.py",
    "physics/flow.py",
    "physics/gas.py",
    "physics/mechanics.py",
    "solvers/kernel.py",
    "solvers/rodas.py",
)

_compiled: dict[str, Callable[..., Any]] = {}

_REASONS = {
    rodas.MAX_STEPS: "the maximum number of steps was reached",
    rodas.STEP_UNDERFLOW: "the step size fell below 1e-14 s (a volume may have emptied or the "
    "equations are inconsistent)",
    rodas.CHATTERING: "more than 50 stick/slip events at one instant (chattering friction)",
}


def cache_dir() -> Path:
    """Folder of the compiled-kernel cache for the current kernel sources."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for rel in _KERNEL_SOURCES:
        digest.update((root / rel).read_bytes())
    base = os.environ.get("PNEUMO_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "pneumo"
    )
    return Path(base) / f"kernel-{digest.hexdigest()[:16]}"


def compiled(name: str) -> Callable[..., Any]:
    """The numba-compiled version of ``rodas.integrate`` or ``kernel.signals_pass``."""
    if name not in _compiled:
        # LLVM's -O2 compiles this kernel faster than numba's default -O3 and, measured,
        # runs it faster too; an explicit NUMBA_OPT of the user's wins
        os.environ.setdefault("NUMBA_OPT", "2")
        from pneumo._jit import compile_graph
        from pneumo.solvers import kernel

        funcs: dict[str, Callable[..., Any]] = {
            "integrate": rodas.integrate,
            "signals": kernel.signals_pass,
        }
        func = funcs[name]
        _compiled[name] = compile_graph(func, str(cache_dir()))
    return _compiled[name]


class FastSolver:
    """RODAS4 with events, compiled; the default."""

    name = "fast"

    def solve(self, net: Network, rtol: float, max_step: float,
              max_steps: int = 2_000_000) -> RawSolution:
        """Integrate ``net`` from its initial state to ``net.t_end``."""
        integrate = compiled("integrate")
        atol = rtol * net.scale
        mode0 = np.zeros(net.cyl_i.shape[0], dtype=np.int64)
        status, t_reached, t, y, mode, events, stats = integrate(
            net.y0, mode0, net.t_end, rtol, atol, max_step, max_steps, net.n_dyn,
            *net.kernel_args(),
        )
        if status != rodas.OK:
            raise SolverError(_REASONS.get(status, f"status {status}"), t_reached,
                              failure_state(net, y[-1]))
        return RawSolution(
            t=t[:, 0].copy(), y=y, mode=mode, events=events,
            stats={"accepted": int(stats[0]), "rejected": int(stats[1]),
                   "rhs_evaluations": int(stats[2]), "jacobians": int(stats[3])},
        )
