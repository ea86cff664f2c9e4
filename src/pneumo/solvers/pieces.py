"""Pieces of a solution joined into one: a run driven scan by scan, reversal by reversal
or step by step is integrated in pieces, each starting where the last one ended."""

from __future__ import annotations

import numpy as np

from pneumo.circuit.layout import Inputs
from pneumo.solvers.base import RawSolution

#: a piece of a run: the runtime inputs it was integrated under and its solution
Piece = tuple[Inputs, RawSolution]


def joined_forces(pieces: list[Piece]) -> np.ndarray:
    """The external force on every piston at every record of joined pieces [N]."""
    return np.concatenate([np.tile(u.force, (raw.t.size - (1 if k else 0), 1))
                           for k, (u, raw) in enumerate(pieces)])


def joined(pieces: list[tuple[RawSolution, tuple[np.ndarray, ...]]]
           ) -> tuple[RawSolution, tuple[np.ndarray, ...]]:
    """One solution and one set of signals from consecutive pieces.

    Each piece after the first starts with the state its predecessor ended on;
    that duplicate record is dropped.
    """
    if len(pieces) == 1:
        return pieces[0]
    raws = [raw for raw, _ in pieces]

    def cat(arrays: list[np.ndarray]) -> np.ndarray:
        return np.ascontiguousarray(np.concatenate([arrays[0]] + [a[1:] for a in arrays[1:]]))

    stats: dict[str, int] = {}
    for raw in raws:
        for key, value in raw.stats.items():
            stats[key] = stats.get(key, 0) + value
    raw = RawSolution(
        t=cat([r.t for r in raws]), y=cat([r.y for r in raws]),
        mode=cat([r.mode for r in raws]),
        events=np.concatenate([r.events for r in raws]).reshape(-1, 6), stats=stats,
        h_next=raws[-1].h_next,
    )
    signals = [sig for _, sig in pieces]
    merged = tuple(cat([sig[i] for sig in signals]) for i in range(len(signals[0])))
    return raw, merged
