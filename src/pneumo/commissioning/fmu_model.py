"""What the FMU's model description says beyond pythonfmu: parameters and units.

:func:`parameter_of` reads a scenario value chosen with ``export-fmu --parameter``
(its SI value, dimension and unit); :func:`add_units` writes the FMI 2.0
``UnitDefinitions`` and every Real's ``unit`` into a built FMU's
``modelDescription.xml`` (pythonfmu 0.7 writes no units).
"""

from __future__ import annotations

import shutil
import tempfile
import types
import typing
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union, get_args, get_origin
from xml.etree import ElementTree as ET

from pneumo.errors import InputError
from pneumo.params.quantities import QuantityValidator
from pneumo.units import DIMENSIONS

#: SI units as exponents of the FMI base units (kg, m, s, K)
BASE_UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "Pa": {"kg": 1, "m": -1, "s": -2},
    "K": {"K": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "kg": {"kg": 1}, "s": {"s": 1},
    "m^2": {"m": 2}, "m^3": {"m": 3}, "N/m": {"kg": 1, "s": -2}, "N s/m": {"kg": 1, "s": -1},
    "kg/s": {"kg": 1, "s": -1}, "m^3/(s Pa)": {"kg": -1, "m": 4, "s": 1},
    "J": {"kg": 1, "m": 2, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3},
    "W/K": {"kg": 1, "m": 2, "s": -3, "K": -1}, "-": {},
}


@dataclass(frozen=True)
class Parameter:
    """A scenario value offered as an FMU parameter: ``key``, SI ``value``, ``unit``, and
    the ``suffix`` a value needs in ``--set`` (`` Pa abs`` for a pressure)."""

    key: str
    value: float
    unit: str
    suffix: str


def _quantity(field: Any) -> QuantityValidator | None:
    """The quantity validator of a pydantic field (in its metadata, or its annotation's
    through ``X | None``)."""
    found = next((m for m in field.metadata if isinstance(m, QuantityValidator)), None)
    if found is not None:
        return found
    annotation = field.annotation
    if get_origin(annotation) in (Union, types.UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        annotation = args[0] if len(args) == 1 else annotation
    if get_origin(annotation) is typing.Annotated:
        return next((m for m in get_args(annotation)[1:] if isinstance(m, QuantityValidator)),
                    None)
    return None


def si_unit(dimension: str) -> str:
    """The SI unit of a dimension as :mod:`pneumo.units` spells it (``-`` for a ratio)."""
    return next((u for u, f in DIMENSIONS.get(dimension, {}).items() if f == 1.0), "-")


def parameter_of(sim: Any, key: str) -> Parameter:
    """The scenario value ``key`` (``components.NAME.FIELD``) of the loaded ``sim``."""
    allowed = ("a number of a component, components.NAME.FIELD, such as "
               "components.load.mass")
    parts = key.split(".")
    components = sim.scenario.components
    if len(parts) != 3 or parts[0] != "components":
        raise InputError("--parameter", key, allowed)
    comp = components.get(parts[1])
    if comp is None:
        raise InputError("--parameter", key, "a component of the scenario: "
                         + ", ".join(components))
    params = comp.params
    field = type(params).model_fields.get(parts[2])
    quantity = _quantity(field) if field is not None else None
    value = getattr(params, parts[2], None)
    if field is None or quantity is None or not isinstance(value, float):
        numbers = [n for n, f in type(params).model_fields.items()
                   if _quantity(f) is not None
                   and isinstance(getattr(params, n), float)]
        raise InputError("--parameter", key, f"a number of {parts[1]}: "
                         + ", ".join(numbers))
    unit = si_unit(quantity.dimension)
    return Parameter(key, value, unit, " Pa abs" if quantity.dimension == "pressure" else "")


def add_units(fmu: Path, units: dict[str, str]) -> None:
    """Give every Real named in ``units`` its unit, defined in ``UnitDefinitions``."""
    with zipfile.ZipFile(fmu) as z:
        members = {name: z.read(name) for name in z.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    used: set[str] = set()
    for var in root.iter("ScalarVariable"):
        real = var.find("Real")
        unit = units.get(var.get("name", ""))
        if real is not None and unit in BASE_UNITS and unit != "-":
            real.set("unit", unit)
            used.add(unit)
    if used:
        defs = ET.Element("UnitDefinitions")
        for unit in sorted(used):
            ET.SubElement(ET.SubElement(defs, "Unit", name=unit), "BaseUnit",
                          {k: str(v) for k, v in BASE_UNITS[unit].items()})
        # the schema's order: after ModelExchange / CoSimulation
        children = list(root)
        at = max((k + 1 for k, c in enumerate(children)
                  if c.tag in ("ModelExchange", "CoSimulation")), default=0)
        root.insert(at, defs)
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / fmu.name
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            for name, data in members.items():
                z.writestr(name, data)
        shutil.move(str(out), fmu)
