"""The one small interface every solver implements, and what it returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from pneumo.circuit.network import Network

#: Default relative tolerance of the fast path.
DEFAULT_RTOL = 1e-6


@dataclass(frozen=True)
class RawSolution:
    """States at the recorded instants, as a solver produced them.

    Attributes
    ----------
    t : ndarray
        Times [s]; an event appears twice, before and after its map.
    y : ndarray
        State vectors, one row per time.
    mode : ndarray
        Hybrid mode of every cylinder, one row per time.
    events : ndarray
        One row per event: time, cylinder, kind, old mode, new mode, kinetic energy lost.
    stats : dict
        Counters of the integration (steps, rejections, function evaluations).
    """

    t: np.ndarray
    y: np.ndarray
    mode: np.ndarray
    events: np.ndarray
    stats: dict[str, int] = field(default_factory=dict)


class Solver(Protocol):
    """Integrates a network from its initial state to ``net.t_end``."""

    name: str

    def solve(self, net: Network, rtol: float, max_step: float) -> RawSolution:
        """Integrate ``net``; raise :class:`pneumo.errors.SolverError` if it cannot."""
        ...


def failure_state(net: Network, y: np.ndarray) -> dict[str, float]:
    """Name the dynamic states of ``y`` for an error message."""
    return {name: float(y[i]) for i, name in enumerate(net.state_names[: net.n_dyn])}
