"""Figures of merit of a controlled run, from its signals (set-point, position, forces).

Position runs (the set-point is a position): ``sse_mm`` the steady-state error
at the end, ``overshoot_mm`` past the last set-point step, ``settling_s`` from
that step until the position stays within +-0.5 mm, ``rise_s`` from 10 % to 90 %
of that step, ``max_following_error_mm`` the largest |set-point - position|
after the piston has first reached the band of its set-point.  Speed runs:
``speed_error_pct`` the worst deviation from the set speed over the middle 80 %
of the stroke.  Force runs: ``force_error_pct`` the worst deviation of the
pneumatic force over the last 30 % of the run.  Every run: ``valve_switches``.
"""

from __future__ import annotations

from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    # annotations only: result.py imports this module to compute a result's metrics
    from pneumo.results.result import Result


CONTROL_KEYS = ("sse_mm", "overshoot_mm", "settling_s", "rise_s", "max_following_error_mm",
                "speed_error_pct", "force_error_pct", "valve_switches")

#: a set-point that changes more often than this is a profile, not a sequence of steps
MAX_STEPS = 20
#: the settling band of ``settling_s`` [m]
SETTLING_BAND = 0.5e-3


def control_metrics(result: Result) -> dict[str, float | None]:
    """The control figures of merit (None where one does not apply)."""
    out: dict[str, float | None] = dict.fromkeys(CONTROL_KEYS)
    sp = result.role("setpoint")
    if sp is None:
        return out
    out["valve_switches"] = float(result.info.get("valve_switches", 0))
    kind = result.info.get("setpoint_dimension")
    x, v = result.role("x"), result.role("v")
    t = result.t
    if kind == "length" and x is not None:
        out.update(_position(t, x, sp))
    elif kind == "velocity" and x is not None and v is not None:
        out["speed_error_pct"] = _speed(result, x, v, sp)
    elif kind == "force":
        out["force_error_pct"] = _force(result, sp)
    return out


def _position(t: np.ndarray, x: np.ndarray, sp: np.ndarray) -> dict[str, float | None]:
    e = sp - x
    out: dict[str, float | None] = {"sse_mm": abs(float(e[-1])) * 1e3}
    changes = np.nonzero(np.diff(sp) != 0.0)[0]
    start = int(changes[-1]) + 1 if changes.size else 0
    target = float(sp[-1])
    before = float(x[start - 1]) if start > 0 else float(x[0])
    step = target - before
    seg_t, seg_x = t[start:], x[start:]
    # a rise time and an overshoot are a step's figures: not of a set-point that moves
    # at every scan (a profile, whose last "step" is one scan's increment), nor of a step
    # inside the settling band
    if changes.size <= MAX_STEPS and abs(step) > SETTLING_BAND:
        direction = 1.0 if step > 0 else -1.0
        out["overshoot_mm"] = max(0.0, float(np.max((seg_x - target) * direction))) * 1e3
        progress = (seg_x - before) / step
        t10 = _first(seg_t, progress >= 0.1)
        t90 = _first(seg_t, progress >= 0.9)
        out["rise_s"] = None if t10 is None or t90 is None else t90 - t10
    outside = np.nonzero(np.abs(seg_x - target) > SETTLING_BAND)[0]
    if outside.size == 0:
        out["settling_s"] = 0.0
    elif outside[-1] + 1 < seg_t.size:
        out["settling_s"] = float(seg_t[outside[-1] + 1] - seg_t[0])
    # following error: within each set-point's interval, once the piston has been in
    # the band of that set-point
    bounds = [0, *(changes + 1).tolist(), e.size]
    worst = None
    for a, b in pairwise(bounds):
        inside = np.nonzero(np.abs(e[a:b]) <= SETTLING_BAND)[0]
        if inside.size:
            err = float(np.max(np.abs(e[a + inside[0]:b])))
            worst = err if worst is None else max(worst, err)
    out["max_following_error_mm"] = None if worst is None else worst * 1e3
    return out


def _speed(result: Result, x: np.ndarray, v: np.ndarray, sp: np.ndarray) -> float | None:
    extent = float(result.info.get("stroke", 0.0))
    if extent <= 0.0:
        return None
    middle = (x >= 0.1 * extent) & (x <= 0.9 * extent) & (sp != 0.0)
    if not np.any(middle):
        return None
    return float(np.max(np.abs(v[middle] - sp[middle]) / np.abs(sp[middle]))) * 100.0


def _force(result: Result, sp: np.ndarray) -> float | None:
    actuator = result.roles.get("actuator")
    if actuator is None or f"{actuator}.F_pA" not in result.signals:
        return None
    force = (result[f"{actuator}.F_pA"] - result[f"{actuator}.F_pB"]
             - result[f"{actuator}.F_atm"])
    t = result.t
    late = (t >= t[0] + 0.7 * (t[-1] - t[0])) & (sp != 0.0)
    if not np.any(late):
        return None
    return float(np.max(np.abs(force[late] - sp[late]) / np.abs(sp[late]))) * 100.0


def _first(t: np.ndarray, mask: np.ndarray) -> float | None:
    idx = np.nonzero(mask)[0]
    return float(t[idx[0]]) if idx.size else None
