"""Figures of merit of a run, computed from its signals and events only."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from pneumo.physics.constants import RHO_ANR
from pneumo.results.control_metrics import CONTROL_KEYS, control_metrics
from pneumo.results.rebound import rebound_figures

if TYPE_CHECKING:
    # annotations only: result.py imports this module to compute a result's metrics
    from pneumo.results.result import Result

#: keys of the metrics dictionary, in output order
METRIC_KEYS = (
    "t_move",
    "t_stroke_end",
    "v_max",
    "x_final",
    "pA_final",
    "pB_final",
    "TA_final",
    "TB_final",
    "TA_min",
    "TB_min",
    "p_tank_final",
    "T_tank_final",
    "air_kg",
    "air_nl",
    "t_extend",
    "t_retract",
    "strokes",
    "cycles",
    "air_nl_per_cycle",
    "v_impact_extended",
    "v_impact_retracted",
    "v_cushion_extended",
    "v_cushion_retracted",
    "E_cushion_extended",
    "E_cushion_retracted",
    "p_cushion_extended",
    "p_cushion_retracted",
    "E_absorbed_extended",
    "E_absorbed_retracted",
    "rebound_extended",
    "rebound_retracted",
    "rebound_turns_extended",
    "rebound_turns_retracted",
    "pA_max",
    "pB_max",
    "p_regulator_min",
    *CONTROL_KEYS,
)


def peak_speed(t: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """Largest |v| of the cubic Hermite curve through the records (v and its derivative a).

    A peak between two records (where the acceleration changes sign) is found
    on the cubic through both ends, so coarse steps do not clip it.

    Examples
    --------
    >>> t = np.array([0.0, 1.0]); v = np.array([0.0, 0.0]); a = np.array([1.0, -1.0])
    >>> round(peak_speed(t, v, a), 6)
    0.25
    """
    best = float(np.max(np.abs(v))) if v.size else 0.0
    if t.size < 2:
        return best
    # only the steps where the acceleration changes sign can hide a peak
    turns = np.nonzero((a[:-1] * a[1:] < 0.0) & (np.diff(t) > 0.0))[0]
    for i in turns:
        h = float(t[i + 1] - t[i])
        # derivative of the Hermite cubic is a quadratic in s; its roots in (0, 1)
        v0, v1 = float(v[i]), float(v[i + 1])
        m0, m1 = float(a[i]) * h, float(a[i + 1]) * h
        c2 = 6 * v0 + 3 * m0 - 6 * v1 + 3 * m1
        c1 = -6 * v0 - 4 * m0 + 6 * v1 - 2 * m1
        for x in _unit_roots(c2, c1, m0):
            h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
            h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
            best = max(best, abs(h00 * v0 + h10 * m0 + h01 * v1 + h11 * m1))
    return best


def _unit_roots(c2: float, c1: float, c0: float) -> list[float]:
    """Real roots in (0, 1) of c2 s^2 + c1 s + c0 (the quadratic formula, written stably)."""
    if abs(c2) < 1e-300:
        return [-c0 / c1] if c1 != 0.0 and 0.0 < -c0 / c1 < 1.0 else []
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return []
    q = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
    roots = [q / c2] + ([c0 / q] if q != 0.0 else [])
    return [r for r in roots if 0.0 < r < 1.0]


def compute_metrics(result: Result) -> dict[str, float | None]:
    """t_move, t_stroke_end, v_max, final position, pressures and temperatures, air used.

    ``t_move`` is the first time the (first) piston leaves rest, ``t_stroke_end``
    the first time after it that the piston reaches an end stop; ``air_nl`` is
    the air delivered by the sources in normal litres (ISO 8778: 1.185 kg/m^3).
    """
    out: dict[str, float | None] = dict.fromkeys(METRIC_KEYS)
    actuator = result.roles.get("actuator")
    x, v = result.role("x"), result.role("v")
    if actuator is not None and x is not None and v is not None:
        mode = result.role("mode")
        t_move = None
        if mode is not None and mode.size and mode[0] != 0:
            t_move = float(result.t[0])
        else:
            for ev in result.events:
                if ev.actuator == actuator and ev.mode_before == 0 and ev.mode_after != 0:
                    t_move = ev.t
                    break
        out["t_move"] = t_move
        if t_move is not None:
            for ev in result.events:
                if ev.actuator == actuator and ev.kind == "end_stop" and ev.t >= t_move:
                    out["t_stroke_end"] = ev.t
                    break
        a = result.role("a")
        out["v_max"] = float(peak_speed(result.t, v, a if a is not None else np.zeros_like(v)))
        out["x_final"] = float(x[-1])
    for key, role in (("pA_final", "pA"), ("pB_final", "pB"), ("TA_final", "TA"),
                      ("TB_final", "TB"), ("p_tank_final", "p_tank"),
                      ("T_tank_final", "T_tank")):
        values = result.role(role)
        if values is not None:
            out[key] = float(values[-1])
    air = result.role("air_kg")
    if air is not None:
        out["air_kg"] = float(air[-1])
        out["air_nl"] = float(air[-1]) / RHO_ANR * 1e3
    for key, role in (("pA_max", "pA"), ("pB_max", "pB")):
        values = result.role(role)
        if values is not None:
            out[key] = float(np.max(values))
    for key, role in (("TA_min", "TA"), ("TB_min", "TB")):
        values = result.role(role)
        if values is not None:
            out[key] = float(np.min(values))
    p_reg = result.role("p_regulator")
    if p_reg is not None:
        out["p_regulator_min"] = float(np.min(p_reg))
    if actuator is not None and v is not None:
        out.update(stroke_figures(result, actuator, v))
        if x is not None:
            out.update(cushion_figures(result, x, v))
            out.update(rebound_figures(result, x, v))
        if out["cycles"] and out["air_nl"] is not None:
            out["air_nl_per_cycle"] = out["air_nl"] / out["cycles"]
    out.update(control_metrics(result))
    return out


def stroke_figures(result: Result, actuator: str, v: np.ndarray) -> dict[str, float | None]:
    """Stroke times, impact speeds and the number of strokes and cycles.

    A stroke ends when the piston reaches the end stop opposite the one it last
    reached (bouncing back onto the same stop is not a stroke); its time runs from
    the last valve command before the piston left rest to that arrival.  The impact
    speed is the speed recorded just before the end-stop event.  A cycle is an
    extension and a retraction.
    """
    out: dict[str, float | None] = {}
    arrivals = {1: [], -1: []}  # type: dict[int, list[tuple[float, float]]]
    departure = float(result.t[0])
    last_end = 0
    commands = [c.t for c in result.commands]
    for ev in result.events:
        if ev.actuator != actuator:
            continue
        if ev.mode_before == 0 and ev.mode_after != 0:
            departure = ev.t
        if ev.kind == "end_stop" and ev.mode_before != 0:
            if ev.mode_before != last_end:  # bouncing back onto the same stop is no stroke
                last_end = ev.mode_before
                started = max([t for t in commands if t <= departure],
                              default=float(result.t[0]))
                row = int(np.searchsorted(result.t, ev.t))
                arrivals[ev.mode_before].append((ev.t - started, abs(float(v[row]))))
            if ev.mode_after != 0:
                departure = ev.t
    for direction, name in ((1, "extend"), (-1, "retract")):
        hits = arrivals[direction]
        out[f"t_{name}"] = hits[0][0] if hits else None
        end = "extended" if direction > 0 else "retracted"
        out[f"v_impact_{end}"] = max(speed for _, speed in hits) if hits else None
    out["strokes"] = float(len(arrivals[1]) + len(arrivals[-1]))
    out["cycles"] = float(min(len(arrivals[1]), len(arrivals[-1])))
    return out


def cushion_figures(result: Result, x: np.ndarray, v: np.ndarray) -> dict[str, float | None]:
    """Speed and kinetic energy at the entry of each air cushion, its peak pressure and the
    energy it absorbed (the largest over the strokes into it), for the first actuator.

    The entry is where the position passes the cushion's entry moving towards its end
    (speed and energy interpolated linearly between the records); the cushion's pass
    runs from there until the piston stops or turns.  The energy absorbed is the work
    the piston did on the trapped gas over the pass, minus the gas work done back on
    the piston: the fall of the trapped chamber's ``W_out``.  The peak pressure is the
    highest pressure of the trapped chamber over the passes.
    """
    out: dict[str, float | None] = {}
    kinetic = result.signals.get(f"{result.roles.get('actuator')}.E_kinetic")
    for end, s in (("extended", 1.0), ("retracted", -1.0)):
        for key in ("v_cushion", "E_cushion", "p_cushion", "E_absorbed"):
            out[f"{key}_{end}"] = None
        x_entry = result.role(f"cushion_{end}_entry")
        p, W = result.role(f"cushion_{end}_p"), result.role(f"cushion_{end}_W")
        if x_entry is None or p is None or W is None or kinetic is None:
            continue
        E = kinetic.values
        d = s * (x - float(x_entry[0]))  # > 0 inside the cushion
        passes = np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0) & (s * v[1:] > 0.0))[0]
        best: dict[str, float] = {}
        for i in passes:
            theta = -d[i] / (d[i + 1] - d[i])
            v_in = abs(float(v[i] + theta * (v[i + 1] - v[i])))
            E_in = float(E[i] + theta * (E[i + 1] - E[i]))
            W_in = float(W[i] + theta * (W[i + 1] - W[i]))
            after = np.nonzero(s * v[i + 1:] <= 0.0)[0]
            j = i + 1 + (int(after[0]) if after.size else v.size - i - 2)
            figures = {"v_cushion": v_in, "E_cushion": E_in,
                       "p_cushion": float(np.max(p[i:j + 1])),
                       "E_absorbed": W_in - float(W[j])}
            for key, value in figures.items():
                best[key] = max(best.get(key, -math.inf), value)
        for key, value in best.items():
            out[f"{key}_{end}"] = value
    return out
