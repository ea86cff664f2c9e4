"""The sizing report's table of checks: each a value, what it is held against, pass or warn.

Computed from the validated scenario (cylinder, load, supply) and one run's
metrics, with the rules of :mod:`pneumo.physics.sizing`.  ``info`` marks a
figure with no criterion (air per minute, free air).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pneumo.io.scenario import Scenario
from pneumo.physics.constants import G_N
from pneumo.physics.mechanics import piston_areas
from pneumo.physics.sizing import (
    LOAD_RATIO_MOVING,
    air_per_stroke,
    free_air,
    load_ratio,
    lowest_supply_pressure,
    theoretical_force,
)
from pneumo.results.rebound import REBOUND_DISTANCE
from pneumo.sizing.notes import REBOUND_ADVICE, impact_energies, rebound_text
from pneumo.sizing.thermal import (
    COLD_CHAMBER,
    IMPACT_SPREAD,
    cold_chambers,
    depends_on_model,
    impact_spread,
    other_model,
    thermal_model,
)
from pneumo.units import format_quantity

#: the ids of the checks, in the report's order (the browser test looks for each)
CHECK_IDS = (
    "load_ratio_extend", "load_ratio_retract", "force_margin_extend", "force_margin_retract",
    "t_extend", "t_retract", "impact_extended", "impact_retracted", "rebound_extended",
    "rebound_retracted", "thermal_model", "thermal_sensitivity", "air_per_cycle",
    "air_per_minute", "free_air", "lowest_supply_pressure",
)


@dataclass(frozen=True)
class Check:
    """One row of the table of checks."""

    id: str
    name: str
    value: str
    criterion: str
    status: str  # "pass", "warn" or "info"


@dataclass(frozen=True)
class Design:
    """What the checks need from a scenario, in SI."""

    cylinder: str
    single_acting: bool
    A_D: float
    A_d: float
    stroke: float
    mass: float
    F_extend: float  # force the load opposes while extending [N]
    F_retract: float
    F_break_extend: float  # with static friction: what the supply must overcome to start
    F_break_retract: float
    p_supply: float
    supply: str  # what p_supply is: "regulator 'reg' set pressure" etc.
    p_amb: float
    T_amb: float
    allowable: float | None


def design_of(scenario: Scenario) -> Design:
    """The first cylinder, its load and the supply pressure of ``scenario``.

    Raises ValueError when the scenario has no cylinder with a load or no supply.
    """
    comps = scenario.components.values()
    cyl = next((c for c in comps if c.type_name in ("cylinder", "cylinder_single")), None)
    if cyl is None:
        raise ValueError("a sizing report needs a cylinder ('cylinder' or 'cylinder_single')")
    load = None
    for group in scenario.connections:
        if f"{cyl.name}.rod" in group:
            for port in group:
                comp = scenario.components.get(port.partition(".")[0])
                if comp is not None and comp.type_name == "load":
                    load = comp.params
    if load is None:
        raise ValueError(f"a sizing report needs a load on the rod of '{cyl.name}'")
    reg = next((c for c in comps if c.type_name == "regulator"), None)
    supplies = [c for c in comps if c.type_name in ("source", "bottle", "tank")
                and getattr(c.params, "p", None) is not None]
    if reg is not None:
        p_supply, supply = reg.params.p_set, f"set pressure of regulator '{reg.name}'"
    elif supplies:
        best = max(supplies, key=lambda c: c.params.p)
        p_supply, supply = best.params.p, f"pressure of {best.type_name} '{best.name}'"
    else:
        raise ValueError("a sizing report needs a supply (source, bottle or tank with p) "
                         "or a regulator")
    p = cyl.params
    A_D, A_d, _ = piston_areas(p.bore, getattr(p, "rod", 0.0))
    mech = load.mechanism_friction * load.mass * G_N
    static = load.static if load.static is not None else load.coulomb
    return Design(
        cylinder=cyl.name, single_acting=cyl.type_name == "cylinder_single", A_D=A_D,
        A_d=A_d, stroke=p.stroke, mass=load.mass,
        F_extend=load.force + load.coulomb + mech, F_retract=-load.force + load.coulomb + mech,
        F_break_extend=load.force + static + mech, F_break_retract=-load.force + static + mech,
        p_supply=p_supply, supply=supply, p_amb=scenario.ambient.p, T_amb=scenario.ambient.T,
        allowable=getattr(p, "allowable_kinetic_energy", None))


def _n(value: float, unit: str = "", digits: int = 4) -> str:
    return f"{value:.{digits}g} {unit}".strip()


def _bar(p: float) -> str:
    return format_quantity(p, "pressure", "bar", digits=4) + " abs"


def _flow(q: float) -> str:
    return (format_quantity(q, "standard_flow", "l/min", digits=4) + " ANR = "
            + format_quantity(q, "standard_flow", "SCFM", digits=3))


def sizing_checks(scenario: Scenario, metrics: Mapping[str, Any], cycles_per_minute: float,
                  targets: Mapping[str, float] | None = None,
                  other: Mapping[str, Any] | None = None) -> list[Check]:
    """Every check of the report, in the order of :data:`CHECK_IDS`.

    ``targets`` may hold ``t_extend`` and ``t_retract`` [s], the stroke times the
    design must meet; without one the check is that the stroke completes.  ``other``
    is the metrics of the same scenario run in the other thermal model
    (:func:`pneumo.sizing.thermal.other_model`); without it the impacts are not
    compared.
    """
    d = design_of(scenario)
    targets = targets or {}
    out: list[Check] = []
    rows = [("extend", "extending", d.A_D, d.F_extend)]
    rows.append(("retract", "retracting", d.A_d, d.F_retract))
    for key, word, area, F_load in rows:
        if key == "retract" and d.single_acting:
            out.append(Check(f"load_ratio_{key}", f"load ratio, {word}", "spring return",
                             "single-acting: no pneumatic retraction", "info"))
            continue
        F_th = theoretical_force(d.p_supply, d.p_amb, area)
        eta = load_ratio(F_load, F_th)
        out.append(Check(
            f"load_ratio_{key}", f"load ratio, {word}",
            f"{eta:.3g} ({_n(F_load, 'N')} of {_n(F_th, 'N')} theoretical)",
            f"≤ {LOAD_RATIO_MOVING:g} for a moving load (rule of thumb)",
            "pass" if eta <= LOAD_RATIO_MOVING else "warn"))
    for key, word, area, F_load in rows:
        if key == "retract" and d.single_acting:
            out.append(Check(f"force_margin_{key}", f"force margin, {word}", "spring return",
                             "single-acting: no pneumatic retraction", "info"))
            continue
        F_th = theoretical_force(d.p_supply, d.p_amb, area)
        margin = F_th - F_load
        share = margin / F_th if F_th > 0 else float("-inf")
        out.append(Check(
            f"force_margin_{key}", f"force margin, {word}",
            f"{_n(margin, 'N')} ({share:.0%} of the theoretical force) for acceleration",
            "> 0: the supply overcomes the load and friction",
            "pass" if margin > 0 else "warn"))
    for key, word in (("t_extend", "extension"), ("t_retract", "retraction")):
        t = metrics.get(key)
        target = targets.get(key)
        criterion = (f"≤ {_n(target * 1e3, 'ms')} (the target)" if target is not None
                     else "the stroke reaches the end stop in the run")
        if t is None:
            out.append(Check(key, f"{word} stroke time", "never reached the end stop",
                             criterion, "warn"))
        else:
            ok = target is None or t <= target
            out.append(Check(key, f"{word} stroke time", _n(t * 1e3, "ms"), criterion,
                             "pass" if ok else "warn"))
    energies = {end: (v, e) for _, end, v, e, _ in impact_energies(scenario, metrics)}
    for end in ("extended", "retracted"):
        hit = energies.get(end)
        if d.allowable is not None:
            criterion = (f"kinetic energy ≤ {_n(d.allowable, 'J', 3)}, the allowable of "
                         f"'{d.cylinder}'")
        else:
            criterion = ("no allowable kinetic energy stated (give the catalogue's "
                         "allowable_kinetic_energy)")
        if hit is None:
            out.append(Check(f"impact_{end}", f"impact at the {end} end",
                             "no impact in the run", criterion, "info"))
            continue
        v, energy = hit
        status = "info" if d.allowable is None else ("pass" if energy <= d.allowable else "warn")
        entry = metrics.get(f"v_cushion_{end}")
        cushion = (f"; it entered its cushion at {_n(entry, 'm/s', 3)}, "
                   f"{_n(metrics[f'E_cushion_{end}'], 'J', 3)}"
                   if entry is not None else "")
        out.append(Check(f"impact_{end}", f"impact at the {end} end",
                         f"{_n(v, 'm/s', 3)}, {_n(energy, 'J', 3)} with {_n(d.mass, 'kg')}"
                         + cushion, criterion, status))
    for end in ("extended", "retracted"):
        criterion = (f"the piston does not turn back in the cushion by more than "
                     f"{REBOUND_DISTANCE * 1e3:g} mm, nor more than once")
        if metrics.get(f"rebound_{end}") is None:
            out.append(Check(f"rebound_{end}", f"cushion rebound at the {end} end",
                             "no cushion entered at this end in the run", criterion, "info"))
            continue
        text = rebound_text(metrics, end)
        turns = metrics[f"rebound_turns_{end}"]
        quiet = ("none" if not turns else
                 f"turned back {turns:g} time(s), the farthest "
                 f"{metrics[f'rebound_{end}'] * 1e3:.3g} mm")
        out.append(Check(f"rebound_{end}", f"cushion rebound at the {end} end",
                         quiet if text is None else f"{text}: {REBOUND_ADVICE}", criterion,
                         "pass" if text is None else "warn"))
    out += _thermal_checks(scenario, metrics, other)
    # air: SMC's catalogue formula for both strokes, and the run's own bookkeeping
    strokes = [d.A_D] if d.single_acting else [d.A_D, d.A_d]
    catalogue = sum(air_per_stroke(a, d.stroke, d.p_supply) for a in strokes)  # m^3 ANR
    simulated = metrics.get("air_nl_per_cycle")
    run_text = (f"; simulated {_n(simulated, 'l ANR')} (chambers, dead volumes and lines)"
                if simulated is not None else
                (f"; this run (no full cycle) used {_n(metrics['air_nl'], 'l ANR')}"
                 if metrics.get("air_nl") is not None else ""))
    out.append(Check("air_per_cycle", "air per cycle",
                     f"{_n(catalogue * 1e3, 'l ANR')} by the catalogue formula{run_text}",
                     "catalogue: A L p_s / p_atm per stroke (SMC), the chamber's air at "
                     "ambient included; the run counts the air drawn from the supply; "
                     "information", "info"))
    per_cycle = simulated * 1e-3 if simulated is not None else catalogue
    per_minute = per_cycle * cycles_per_minute / 60.0  # m^3/s ANR
    basis = "the simulated cycle" if simulated is not None else "the catalogue formula"
    out.append(Check("air_per_minute", f"air at {cycles_per_minute:g} cycles/min",
                     _flow(per_minute), f"from {basis}; information", "info"))
    fad = free_air(per_minute, d.p_amb, d.T_amb)
    out.append(Check("free_air", "free air the compressor must deliver",
                     format_quantity(fad, "standard_flow", "l/min", digits=4)
                     + f" at {_bar(d.p_amb)}, {d.T_amb - 273.15:.3g} °C",
                     "for this axis alone, without leakage (plants lose 10 to 30 %)",
                     "info"))
    needs = [("extending", lowest_supply_pressure(d.F_break_extend, d.A_D, d.p_amb,
                                                  LOAD_RATIO_MOVING))]
    if not d.single_acting:
        needs.append(("retracting", lowest_supply_pressure(d.F_break_retract, d.A_d,
                                                           d.p_amb, LOAD_RATIO_MOVING)))
    word, p_min = max(needs, key=lambda n: n[1])
    low = metrics.get("p_regulator_min")
    seen = f"; the regulator's outlet fell to {_bar(low)} in the run" if low is not None else ""
    ok = d.p_supply >= p_min and (low is None or low >= p_min)
    out.append(Check("lowest_supply_pressure", "lowest supply pressure",
                     f"{_bar(p_min)} (load ratio {LOAD_RATIO_MOVING:g} with the break-away "
                     f"friction, {word}){seen}",
                     f"≤ the supply: {_bar(d.p_supply)}, the {d.supply}",
                     "pass" if ok else "warn"))
    return out


def _thermal_checks(scenario: Scenario, metrics: Mapping[str, Any],
                    other: Mapping[str, Any] | None) -> list[Check]:
    """Which thermal model ran and how cold its chambers got; the impacts in the other
    model."""
    model, text = thermal_model(scenario)
    cold = cold_chambers(metrics)
    coldest = [(c, metrics.get(f"T{c}_min")) for c in ("A", "B")]
    seen = ", ".join(f"chamber {c} down to {T:.4g} K" for c, T in coldest if T is not None)
    out = [Check("thermal_model", "thermal model", text + (f"; {seen}" if seen else ""),
                 f"no chamber below {COLD_CHAMBER:g} K ({COLD_CHAMBER - 273.15:.3g} °C): "
                 "colder, the walls' heat matters and the result depends on the model",
                 "warn" if cold else "pass")]
    name = f"impact speed, {model} against {other_model(model)}"
    criterion = (f"differs by at most {IMPACT_SPREAD:.0%} in the {other_model(model)} model")
    if other is None:
        out.append(Check("thermal_sensitivity", name, "not compared", criterion, "info"))
        return out
    spread = impact_spread(metrics, other)
    if not spread:
        out.append(Check("thermal_sensitivity", name, "no impact in either model",
                         criterion, "info"))
        return out
    parts = []
    for end, v, w, _ in spread:
        shown = [f"{x:.3g} m/s" if x is not None else "no impact" for x in (v, w)]
        relative = f" ({(w - v) / v:+.0%})" if v and w is not None else ""
        parts.append(f"{end}: {shown[0]} {model}, {shown[1]} {other_model(model)}{relative}")
    out.append(Check("thermal_sensitivity", name, "; ".join(parts), criterion,
                     "warn" if depends_on_model(spread) else "pass"))
    return out
