"""The thermal assumption of a run: which model the chambers had, and whether a result
depends on it.

A chamber that exhausts without heat from its walls cools as its gas expands
isentropically, :math:`T = T_0 (p / p_0)^{(\\gamma - 1)/\\gamma}`: from 7 to 1 bar abs
a 293 K charge falls to 168 K.  A real cylinder's walls give heat back within tens of
milliseconds to seconds (Carneiro and de Almeida, "Heat transfer evaluation of
industrial pneumatic cylinders", Proc. IMechE I 221, 2007), so the truth lies between
the adiabatic and the isothermal model.  Where the two differ little the choice does
not matter; where they differ much the result is an assumption, and the summary and the
report say so.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pneumo.io.scenario import Scenario

#: a chamber colder than this [K] (-33 degC) makes a result depend on the thermal model
COLD_CHAMBER = 240.0
#: an impact speed that changes by more than this share between the two models does too
IMPACT_SPREAD = 0.30
#: the component types whose gas volumes have a thermal model of their own
_CYLINDERS = ("cylinder", "cylinder_single")


def thermal_model(scenario: Scenario) -> tuple[str, str]:
    """The thermal model of the first cylinder's chambers and where it was set: e.g.
    ``("adiabatic", "adiabatic chambers (gas.thermal, the default: no heat from the
    walls)")``."""
    default = scenario.gas.thermal
    cylinder = next((c for c in scenario.components.values() if c.type_name in _CYLINDERS),
                    None)
    own = getattr(cylinder.params, "thermal", None) if cylinder is not None else None
    name = own or default
    if own is not None and cylinder is not None:
        where = f"components.{cylinder.name}.thermal"
    else:
        chosen = "thermal" in scenario.gas.model_fields_set
        where = "gas.thermal" if chosen else "gas.thermal, the default"
    what = {"adiabatic": "no heat from the walls",
            "isothermal": "the gas held at its initial temperature",
            "wall": "heat through a conductance to the wall"}[name]
    return name, f"{name} chambers ({where}: {what})"


def other_model(name: str) -> str:
    """The model to compare with: isothermal against adiabatic or wall, and adiabatic
    against isothermal (the two bounds of the truth)."""
    return "adiabatic" if name == "isothermal" else "isothermal"


def model_overrides(scenario: Scenario, name: str) -> list[str]:
    """``--set`` overrides that run ``scenario`` with every gas volume in model ``name``:
    ``gas.thermal`` and every component that sets its own ``thermal``."""
    out = [f"gas.thermal={name}"]
    for comp in scenario.components.values():
        if getattr(comp.params, "thermal", None) is not None:
            out.append(f"components.{comp.name}.thermal={name}")
    return out


def cold_chambers(metrics: Mapping[str, Any]) -> list[tuple[str, float]]:
    """``(chamber, coldest temperature [K])`` of each chamber below :data:`COLD_CHAMBER`."""
    out = []
    for chamber in ("A", "B"):
        T = metrics.get(f"T{chamber}_min")
        if T is not None and T < COLD_CHAMBER:
            out.append((chamber, float(T)))
    return out


def impact_spread(metrics: Mapping[str, Any], other: Mapping[str, Any]
                  ) -> list[tuple[str, float | None, float | None, float | None]]:
    """``(end, impact speed in this run, in the other model [m/s], relative change)`` for
    each end either run reached; the change is ``|v_other - v| / v`` (None when one of
    them never reached that end, infinite when this run's speed is 0)."""
    out: list[tuple[str, float | None, float | None, float | None]] = []
    for end in ("extended", "retracted"):
        v, w = metrics.get(f"v_impact_{end}"), other.get(f"v_impact_{end}")
        if v is None and w is None:
            continue
        change = None
        if v is not None and w is not None:
            change = abs(w - v) / v if v > 0 else (0.0 if w == v else float("inf"))
        out.append((end, v, w, change))
    return out


def depends_on_model(spread: list[tuple[str, float | None, float | None, float | None]]
                     ) -> bool:
    """Whether an impact changes by more than :data:`IMPACT_SPREAD` between the models,
    or is reached in one model only."""
    return any(change is None or change > IMPACT_SPREAD for _, _, _, change in spread)
