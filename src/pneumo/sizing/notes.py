"""Lines a run's summary adds when something deserves a word: defaults taken silently,
a piston that never moved, a stroke that never happened, an impact above the allowable
(at the speed the piston reaches the stop with, after its cushion if it has one)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pneumo.io.scenario import Scenario
from pneumo.results.rebound import REBOUND_DISTANCE, rebounds
from pneumo.sizing.thermal import COLD_CHAMBER, cold_chambers, other_model, thermal_model

#: what a vendor tells the fitter when the piston bounces in its cushion
REBOUND_ADVICE = ("open the needle valve a little, lower the supply pressure, or take a "
                  "cylinder with a longer cushion")


def kinetic_energy(mass: float, v: float) -> float:
    r"""Kinetic energy of the moving mass at impact: :math:`E = m v^2 / 2`.

    Parameters
    ----------
    mass : float
        Moving mass (piston, rod and load) [kg]
    v : float
        Speed at the end stop [m/s]

    Returns
    -------
    float
        Kinetic energy [J]

    Examples
    --------
    >>> kinetic_energy(5.0, 2.0)
    10.0
    """
    return 0.5 * mass * v * v


def moving_mass(scenario: Scenario, cylinder: str) -> float | None:
    """The mass of the load joined to ``cylinder``'s rod [kg], or None."""
    for group in scenario.connections:
        if f"{cylinder}.rod" in group:
            for port in group:
                name = port.partition(".")[0]
                comp = scenario.components.get(name)
                if comp is not None and comp.type_name == "load":
                    return float(comp.params.mass)
    return None


def impact_energies(scenario: Scenario, metrics: Mapping[str, Any]
                    ) -> list[tuple[str, str, float, float, float | None]]:
    """``(cylinder, end, speed [m/s], energy [J], allowable [J] or None)`` of each end
    stop a run reached, for the cylinders with a load (the first actuator's metrics)."""
    out: list[tuple[str, str, float, float, float | None]] = []
    cylinders = [c for c in scenario.components.values()
                 if c.type_name in ("cylinder", "cylinder_single")]
    if not cylinders:
        return out
    cyl = cylinders[0]
    mass = moving_mass(scenario, cyl.name)
    if mass is None:
        return out
    allowable = getattr(cyl.params, "allowable_kinetic_energy", None)
    for end in ("extended", "retracted"):
        v = metrics.get(f"v_impact_{end}")
        if v is not None:
            out.append((cyl.name, end, float(v), kinetic_energy(mass, float(v)), allowable))
    return out


def rebound_text(metrics: Mapping[str, Any], end: str) -> str | None:
    """``turned back N times in its cushion, the farthest D mm`` when the run's piston
    rebounds at ``end`` (see :func:`pneumo.results.rebound.rebounds`), else None."""
    distance, turns = metrics.get(f"rebound_{end}"), metrics.get(f"rebound_turns_{end}")
    if distance is None or turns is None or not rebounds(distance, turns):
        return None
    return (f"turned back {turns:g} time{'s' if turns != 1 else ''} in its cushion before "
            f"the stop, the farthest {distance * 1e3:.3g} mm (more than "
            f"{REBOUND_DISTANCE * 1e3:g} mm, or more than once, is a rebound)")


def run_notes(scenario: Scenario, metrics: Mapping[str, Any]) -> list[str]:
    """The notes and warnings of one run, one line each."""
    notes = []
    p_amb = scenario.ambient.p
    for comp in scenario.components.values():
        if comp.type_name not in ("cylinder", "cylinder_single"):
            continue
        chambers = ("A", "B") if comp.type_name == "cylinder" else ("A",)
        missing = [c for c in chambers if getattr(comp.params, f"p{c}0") is None]
        if missing:
            keys = " and ".join(f"p{c}0" for c in missing)
            which = " and ".join(missing)
            verb = "start" if len(missing) > 1 else "starts"
            notes.append(f"note: cylinder '{comp.name}' has no {keys}: chamber "
                         f"{which} {verb} at the ambient {p_amb / 1e5:.4g} bar abs")
    if metrics.get("x_final") is not None and metrics.get("t_move") is None:
        notes.append("note: the piston never moved: the pneumatic force never overcame the "
                     "load and the static friction (or no valve opened to it)")
    elif metrics.get("t_move") is not None and scenario.control is None:
        # a controller holds a position, a speed or a force: no stroke is expected
        never = [name for name, key in (("extension", "t_extend"), ("retraction", "t_retract"))
                 if metrics.get(key) is None]
        if len(never) == 2:
            notes.append("note: the piston moved but no stroke reached the opposite end stop")
    cylinder = next((c.name for c in scenario.components.values()
                     if c.type_name in ("cylinder", "cylinder_single")), None)
    for end in ("extended", "retracted"):
        text = rebound_text(metrics, end)
        if text is not None:
            notes.append(f"warning: the piston of '{cylinder}' rebounds at the {end} end: "
                         f"{text}: the cushion is set too hard ({REBOUND_ADVICE})")
    cold = cold_chambers(metrics)
    if cold:
        model, _ = thermal_model(scenario)
        which = " and ".join(chamber for chamber, _ in cold)
        fell = " and ".join(f"{T:.4g} K ({T - 273.15:.3g} °C)" for _, T in cold)
        notes.append(f"warning: in the {model} model chamber{'s' if len(cold) > 1 else ''} "
                     f"{which} of '{cylinder}' fell to {fell}, below {COLD_CHAMBER:g} K: the "
                     "result "
                     "depends on the thermal assumption (real walls warm the air; compare "
                     f"with --set gas.thermal={other_model(model)}, or give the cylinder "
                     "thermal = 'wall' and a heat_conductance)")
    for cyl, end, v, energy, allowable in impact_energies(scenario, metrics):
        entry = metrics.get(f"E_cushion_{end}")
        if allowable is not None and energy > allowable:
            after = (f" after its cushion (entered at {entry:.3g} J)" if entry is not None
                     else "")
            remedy = ("a smaller needle valve setting, a slower speed or a larger cylinder"
                      if entry is not None else
                      "cushioning, a slower speed or a larger cylinder")
            notes.append(f"warning: impact at the {end} end of '{cyl}': {energy:.3g} J at "
                         f"{v:.3g} m/s{after}, above its allowable kinetic energy "
                         f"{allowable:.3g} J ({remedy})")
        elif allowable is not None and entry is not None and entry > allowable:
            notes.append(f"note: the cushion at the {end} end of '{cyl}' takes the "
                         f"{entry:.3g} J at its entry down to {energy:.3g} J at the stop "
                         f"({v:.3g} m/s), within the allowable {allowable:.3g} J")
    return notes
