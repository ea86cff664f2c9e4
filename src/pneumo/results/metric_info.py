"""What each metric is and which unit it is in: one table for summaries, sweeps' plots,
optimize's constraints and the sizing report.

A metric is stored in SI (``t_extend`` in s) unless its name says otherwise
(``sse_mm`` in mm, ``air_nl`` in litres ANR, ``speed_error_pct`` in %); a bound
written with a unit (``t_extend<=500 ms``) is converted to the stored unit.
"""

from __future__ import annotations

from typing import NamedTuple

from pneumo.units import UnitError, parse_quantity, to_unit


class MetricInfo(NamedTuple):
    """One metric's dimension and units."""

    #: a key of :data:`pneumo.units.DIMENSIONS`, or None for a count
    dimension: str | None
    #: the unit the value is stored in ("" for a count or a ratio)
    stored: str
    #: factor from the stored value to the display unit
    factor: float
    #: display unit (plots, reports)
    unit: str
    #: what it is, for labels
    text: str


#: every metric of :mod:`pneumo.results.metrics`, with its units
METRICS: dict[str, MetricInfo] = {
    "t_move": MetricInfo("time", "s", 1e3, "ms", "time to start moving"),
    "t_stroke_end": MetricInfo("time", "s", 1e3, "ms",
                               "first end stop reached, either direction"),
    "v_max": MetricInfo("velocity", "m/s", 1.0, "m/s", "peak speed"),
    "x_final": MetricInfo("length", "m", 1e3, "mm", "final position"),
    "pA_final": MetricInfo("pressure", "Pa", 1e-5, "bar abs", "chamber A at the end"),
    "pB_final": MetricInfo("pressure", "Pa", 1e-5, "bar abs", "chamber B at the end"),
    "TA_final": MetricInfo("temperature", "K", 1.0, "K", "chamber A temperature at the end"),
    "TB_final": MetricInfo("temperature", "K", 1.0, "K", "chamber B temperature at the end"),
    "TA_min": MetricInfo("temperature", "K", 1.0, "K", "coldest chamber A temperature"),
    "TB_min": MetricInfo("temperature", "K", 1.0, "K", "coldest chamber B temperature"),
    "p_tank_final": MetricInfo("pressure", "Pa", 1e-5, "bar abs", "tank at the end"),
    "T_tank_final": MetricInfo("temperature", "K", 1.0, "K", "tank temperature at the end"),
    "air_kg": MetricInfo("mass", "kg", 1e3, "g", "air consumed"),
    "air_nl": MetricInfo("volume", "l", 1.0, "l ANR", "air consumed"),
    "t_extend": MetricInfo("time", "s", 1e3, "ms", "extension stroke time"),
    "t_retract": MetricInfo("time", "s", 1e3, "ms", "retraction stroke time"),
    "strokes": MetricInfo(None, "", 1.0, "", "strokes completed"),
    "cycles": MetricInfo(None, "", 1.0, "", "cycles completed"),
    "air_nl_per_cycle": MetricInfo("volume", "l", 1.0, "l ANR", "air per cycle"),
    "v_impact_extended": MetricInfo("velocity", "m/s", 1.0, "m/s", "impact speed, extended"),
    "v_impact_retracted": MetricInfo("velocity", "m/s", 1.0, "m/s",
                                     "impact speed, retracted"),
    "v_cushion_extended": MetricInfo("velocity", "m/s", 1.0, "m/s",
                                     "speed at the cushion entry, extending"),
    "v_cushion_retracted": MetricInfo("velocity", "m/s", 1.0, "m/s",
                                      "speed at the cushion entry, retracting"),
    "E_cushion_extended": MetricInfo("energy", "J", 1.0, "J",
                                     "kinetic energy at the cushion entry, extending"),
    "E_cushion_retracted": MetricInfo("energy", "J", 1.0, "J",
                                      "kinetic energy at the cushion entry, retracting"),
    "p_cushion_extended": MetricInfo("pressure", "Pa", 1e-5, "bar abs",
                                     "peak cushion pressure, extended end"),
    "p_cushion_retracted": MetricInfo("pressure", "Pa", 1e-5, "bar abs",
                                      "peak cushion pressure, retracted end"),
    "E_absorbed_extended": MetricInfo("energy", "J", 1.0, "J",
                                      "energy absorbed by the cushion, extended end"),
    "E_absorbed_retracted": MetricInfo("energy", "J", 1.0, "J",
                                       "energy absorbed by the cushion, retracted end"),
    "rebound_extended": MetricInfo("length", "m", 1e3, "mm",
                                   "farthest turn back in the cushion, extended end"),
    "rebound_retracted": MetricInfo("length", "m", 1e3, "mm",
                                    "farthest turn back in the cushion, retracted end"),
    "rebound_turns_extended": MetricInfo(None, "", 1.0, "",
                                         "turns back in one pass of the cushion, extended end"),
    "rebound_turns_retracted": MetricInfo(None, "", 1.0, "", "turns back in one pass of "
                                          "the cushion, retracted end"),
    "pA_max": MetricInfo("pressure", "Pa", 1e-5, "bar abs", "peak pressure in chamber A"),
    "pB_max": MetricInfo("pressure", "Pa", 1e-5, "bar abs", "peak pressure in chamber B"),
    "p_regulator_min": MetricInfo("pressure", "Pa", 1e-5, "bar abs",
                                  "lowest regulator outlet"),
    "sse_mm": MetricInfo("length", "mm", 1.0, "mm", "steady-state error"),
    "overshoot_mm": MetricInfo("length", "mm", 1.0, "mm", "overshoot"),
    "settling_s": MetricInfo("time", "s", 1.0, "s", "settling time"),
    "rise_s": MetricInfo("time", "s", 1.0, "s", "rise time 10-90 %"),
    "max_following_error_mm": MetricInfo("length", "mm", 1.0, "mm",
                                         "largest following error"),
    "speed_error_pct": MetricInfo("ratio", "%", 1.0, "%", "worst speed deviation"),
    "force_error_pct": MetricInfo("ratio", "%", 1.0, "%", "worst force deviation"),
    "valve_switches": MetricInfo(None, "", 1.0, "", "valve switches"),
}


def parse_bound(metric: str, text: str) -> float:
    """A bound on ``metric`` as written (``"500 ms"``, ``"1 m/s"``, ``"0.5"``), in the
    metric's stored unit; a bare number is already in it.

    Raises :class:`pneumo.units.UnitError` for a unit of another dimension.

    >>> parse_bound("t_extend", "500 ms")
    0.5
    >>> parse_bound("sse_mm", "0.1 mm")
    0.1
    """
    try:
        return float(text)
    except ValueError:
        pass
    info = METRICS.get(metric)
    if info is None or info.dimension is None:
        raise UnitError(f"{metric} is a count: write a plain number")
    si = parse_quantity(text, info.dimension)
    if info.dimension == "ratio" and info.stored == "%":
        return si * 100.0
    return to_unit(si, info.dimension, info.stored) if info.stored else si
