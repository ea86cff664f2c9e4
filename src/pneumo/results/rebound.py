"""Rebound in an air cushion: the piston turned back by the trapped air before the stop.

A cushion set too hard (the needle nearly shut, a high supply, a heavy load) stores the
piston's energy in the trapped air and gives it back: the piston stops short of the end,
is pushed back, creeps on, turns again.  Vendors call it bouncing and tell the fitter
to open the needle a little, lower the supply pressure or take a longer cushion
(SMC, "Air cushion adjustment"; Festo, "Cushioning: setting the PPV").  The figures
here say how far and how often, from the position record alone.
"""

from __future__ import annotations

import numpy as np

from pneumo.results.result import Result

#: a turn back by more than this is a rebound [m] (issue 27: 0.2 mm)
REBOUND_DISTANCE = 0.2e-3
#: a turn is counted once the piston has gone back this far [m]: the solver's steps and a
#: stick-slip pause do not count as turns
TURN_FLOOR = 10e-6


def turns_back(d: np.ndarray, floor: float = TURN_FLOOR) -> list[float]:
    """How far the piston went back [m] at each turn of a pass into a cushion.

    ``d`` is the depth into the cushion at each record [m] (growing towards the end
    stop).  A turn is a peak of ``d`` followed by a fall of more than ``floor``; its
    distance runs from the peak to the next trough (or to the pass's last record).
    Peak and trough are found with a hysteresis of ``floor``, so that a jitter smaller
    than it is no turn.

    Examples
    --------
    >>> [round(x, 6) for x in turns_back(np.array([0.0, 5e-3, 3e-3, 6e-3, 5.5e-3, 7e-3]))]
    [0.002, 0.0005]
    >>> turns_back(np.array([0.0, 1e-3, 0.999e-3, 2e-3]))
    []
    """
    out: list[float] = []
    if d.size == 0:
        return out
    forward = True
    peak = trough = float(d[0])
    for value in d[1:]:
        value = float(value)
        if forward:
            if value > peak:
                peak = value
            elif peak - value > floor:
                forward, trough = False, value
        else:
            if value < trough:
                trough = value
            elif value - trough > floor:
                out.append(peak - trough)
                forward, peak = True, value
    if not forward:
        out.append(peak - trough)
    return out


def rebound_figures(result: Result, x: np.ndarray, v: np.ndarray) -> dict[str, float | None]:
    """``rebound_{end}`` (the farthest turn back of any pass into the cushion [m]) and
    ``rebound_turns_{end}`` (the most turns of one pass) for each cushioned end of the
    first actuator; None where the run never entered that cushion.

    A pass runs from the entry into the cushion, moving towards its end, until the piston
    touches a bumper or reaches the end stop (a bounce from them is theirs, not the
    air's), leaves the cushion, or a valve is commanded again (the piston is then driven
    back, not rebounding).
    """
    out: dict[str, float | None] = {}
    actuator = result.roles.get("actuator")
    commands = np.array([c.t for c in result.commands], dtype=float)
    found = result.signals.get(f"{actuator}.F_bumper")
    bumper = found.values if found is not None else None
    for end, sign in (("extended", 1.0), ("retracted", -1.0)):
        out[f"rebound_{end}"] = out[f"rebound_turns_{end}"] = None
        entry = result.role(f"cushion_{end}_entry")
        if entry is None:
            continue
        d = sign * (x - float(entry[0]))  # > 0 inside the cushion
        stops = np.array([ev.t for ev in result.events if ev.actuator == actuator
                          and ev.kind == "end_stop" and ev.mode_before == int(sign)])
        entries = np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0) & (sign * v[1:] > 0.0))[0]
        farthest, most = 0.0, 0
        for i in entries.tolist():
            t_in = result.t[i]
            t_out = min([float(t) for t in stops if t > t_in]
                        + [float(t) for t in commands if t > t_in] + [float(result.t[-1])])
            last = int(np.searchsorted(result.t, t_out, side="left"))
            # out of the cushion, or on a bumper in front of the stop: the pass is over
            done = d[i + 1:last + 1] < 0.0
            if bumper is not None:
                done |= bumper[i + 1:last + 1] != 0.0
            over = np.nonzero(done)[0]
            if over.size:
                last = i + 1 + int(over[0])
            turns = turns_back(np.maximum(d[i + 1:last + 1], 0.0))
            farthest = max([farthest, *turns])
            most = max(most, len(turns))
        if entries.size:
            out[f"rebound_{end}"] = farthest
            out[f"rebound_turns_{end}"] = float(most)
    return out


def rebounds(distance: float | None, turns: float | None) -> bool:
    """Whether a cushion's figures are a rebound: a turn back farther than
    :data:`REBOUND_DISTANCE`, or more than one turn."""
    return distance is not None and turns is not None and (
        distance > REBOUND_DISTANCE or turns > 1)
