"""The web form of a scenario, generated from the parameter models: fields with unit and range.

Every field is a ``--set`` key (``components.cylinder.bore``) with the value
the scenario file gives it (``"80 mm"``), its dimension and SI unit, the units
it accepts and its allowed range, all read from the pydantic models and the
:class:`~pneumo.params.quantities.QuantityValidator` of each quantity type.
The page sends changed fields back as ``KEY=VALUE`` overrides, so a value is
validated, and refused, exactly as on the command line.
"""

from __future__ import annotations

import types
import typing
from typing import Any, Literal, Union, get_args, get_origin

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from pneumo.io.scenario import AmbientSettings, Scenario, SimulationSettings
from pneumo.params.quantities import QuantityValidator
from pneumo.units import DIMENSIONS, si_unit

#: the unit a teacher reads each dimension in, where it is not the SI unit
DISPLAY_UNITS = {"length": "mm", "pressure": "bar abs", "pressure_difference": "bar",
                 "volume": "cm^3", "time": "s", "conductance": "dm^3/(s bar)", "area": "mm^2",
                 "standard_flow": "l/min"}


def _bounds(metadata: list[Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in metadata:
        for name in ("gt", "ge", "lt", "le"):
            if isinstance(item, annotated_types.BaseMetadata) and hasattr(item, name):
                out[name] = float(getattr(item, name))
        if isinstance(item, FieldInfo):
            out.update(_bounds(item.metadata))
    return out


def range_text(bounds: dict[str, float], ceiling: float | None, unit: str) -> str:
    """The allowed range in words, e.g. ``'> 0 m, at most 10 m'``.

    >>> range_text({"gt": 0.0}, 10.0, "m")
    '> 0 m, at most 10 m'
    >>> range_text({"ge": 0.0, "le": 1.0}, None, "-")
    '0 to 1'
    """
    u = "" if unit == "-" else f" {unit}"
    lo = ("gt", bounds["gt"]) if "gt" in bounds else ("ge", bounds.get("ge"))
    hi = ("lt", bounds["lt"]) if "lt" in bounds else ("le", bounds.get("le"))
    if ceiling is not None and (hi[1] is None or ceiling < hi[1]):
        hi = ("le", ceiling)
    if lo[1] is not None and hi[1] is not None and lo[0] == "ge" and hi[0] == "le":
        return f"{lo[1]:g} to {hi[1]:g}{u}"
    parts = []
    if lo[1] is not None:
        parts.append(f"{'>' if lo[0] == 'gt' else '>='} {lo[1]:g}{u}")
    if hi[1] is not None:
        parts.append(f"{'< ' if hi[0] == 'lt' else 'at most '}{hi[1]:g}{u}")
    return ", ".join(parts) or "any value"


def _unwrap(annotation: Any) -> tuple[Any, list[Any], bool]:
    """The inner type, its Annotated metadata and whether None is allowed."""
    optional = False
    origin = get_origin(annotation)
    if origin in (Union, types.UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        optional = len(args) < len(get_args(annotation))
        if len(args) != 1:
            return annotation, [], optional
        annotation = args[0]
    if get_origin(annotation) is typing.Annotated:
        base, *meta = get_args(annotation)
        return base, list(meta), optional
    return annotation, [], optional


def _field(key: str, name: str, info: FieldInfo, raw: Any) -> dict[str, Any] | None:
    base, meta, optional = _unwrap(info.annotation)
    meta = meta + list(info.metadata)
    field: dict[str, Any] = {"key": key, "name": name, "optional": optional,
                             "description": info.description or ""}
    default = None if info.is_required() else info.default
    quantity = next((m for m in meta if isinstance(m, QuantityValidator)), None)
    if quantity is not None:
        unit = si_unit(quantity.dimension)
        field.update(kind="quantity", dimension=quantity.dimension, si_unit=unit,
                     display_unit=DISPLAY_UNITS.get(quantity.dimension, unit),
                     units=list(DIMENSIONS.get(quantity.dimension, {})),
                     example=quantity.example, bounds=_bounds(meta),
                     range=range_text(_bounds(meta), quantity.ceiling, unit))
    elif get_origin(base) is Literal:
        if len(get_args(base)) < 2:
            return None  # the component's type: not editable
        field.update(kind="choice", choices=[str(c) for c in get_args(base)])
    elif base is bool:
        field.update(kind="bool")
    elif base is int:
        field.update(kind="integer", bounds=_bounds(meta),
                     range=range_text(_bounds(meta), None, "-"))
    elif base is float:
        field.update(kind="number", bounds=_bounds(meta),
                     range=range_text(_bounds(meta), None, "-"))
    else:
        return None
    value = raw if raw is not None else default
    if isinstance(value, bool):
        text = "true" if value else "false"
    else:
        text = "" if value is None else str(value)
    field.update(value=text, in_file=raw is not None)
    return field


def model_fields(model: type[BaseModel], prefix: str, raw: dict[str, Any]) -> list[dict[str, Any]]:
    """Form fields of ``model`` under the ``--set`` key ``prefix``, values from ``raw``."""
    out: list[dict[str, Any]] = []
    for name, info in model.model_fields.items():
        key = f"{prefix}.{name}"
        base, _, _ = _unwrap(info.annotation)
        if isinstance(base, type) and issubclass(base, BaseModel):
            sub = raw.get(name)
            out += model_fields(base, key, sub if isinstance(sub, dict) else {})
            continue
        field = _field(key, name, info, raw.get(name))
        if field is not None:
            out.append(field)
    return out


def form_schema(scenario: Scenario) -> dict[str, Any]:
    """The whole form of a scenario: groups of fields, one per section and per component."""
    doc = scenario.document
    groups = [
        {"title": "simulation", "type": "", "fields": [
            f for f in model_fields(SimulationSettings, "simulation", doc.get("simulation", {}))
            if f["name"] in ("t_end",)]},
        {"title": "ambient", "type": "", "fields": model_fields(
            AmbientSettings, "ambient", doc.get("ambient", {}))},
    ]
    raw_components = doc.get("components", {})
    control = control_group(scenario)
    if control is not None:
        groups.append(control)
    for name, comp in scenario.components.items():
        groups.append({"title": name, "type": comp.type_name, "fields": model_fields(
            comp.params_model, f"components.{name}", raw_components.get(name, {}))})
    limit_x0(groups, scenario)
    raw_control = doc.get("control") if isinstance(doc.get("control"), dict) else {}
    controlled = set()
    if raw_control:
        valves = raw_control.get("valves")
        controlled = ({str(v) for v in valves.values()} if isinstance(valves, dict)
                      else {str(raw_control.get("valve"))})
    groups += schedule_groups(scenario, controlled)
    return {"name": scenario.info.name, "description": scenario.info.description,
            "groups": groups}


def _timeline_text(items: Any, item: str) -> str:
    """A schedule's switches or a set-point list as the page edits it: ``0 s: extend; 1 s: ...``.

    >>> _timeline_text([{"t": "0 s", "position": "extend"}, {"t": 1, "position": "off"}],
    ...                "position")
    '0 s: extend; 1: off'
    """
    if not isinstance(items, list):
        return ""
    parts = []
    for entry in items:
        if isinstance(entry, dict):
            parts.append(f"{entry.get('t', '')}: {entry.get(item, '')}")
    return "; ".join(parts)


def _timeline(key: str, name: str, raw: Any, item: str, description: str,
              example: str) -> dict[str, Any]:
    return {"key": key, "name": name, "optional": True, "description": description,
            "kind": "timeline", "item": item, "example": example,
            "value": _timeline_text(raw, item), "in_file": raw is not None}


def schedule_groups(scenario: Scenario, controlled: set[str]) -> list[dict[str, Any]]:
    """One group per scheduled valve: its initial position and its switches."""
    out = []
    raw_all = scenario.document.get("schedule", {})
    for name, comp in scenario.components.items():
        if not hasattr(comp, "schedule_names") or name in controlled:
            continue
        raw = raw_all.get(name, {}) if isinstance(raw_all.get(name), dict) else {}
        names = list(comp.schedule_names())
        initial = str(raw.get("initial", ""))
        fields = [{"key": f"schedule.{name}.initial", "name": "initial", "optional": False,
                   "description": "the position before the first switch", "kind": "choice",
                   "choices": names, "value": initial, "in_file": "initial" in raw},
                  _timeline(f"schedule.{name}.switch", "switch", raw.get("switch"), "position",
                            "switches as 'time: position', separated by ';' (positions: "
                            + ", ".join(names) + ")", f"0 s: {names[0]}; 1 s: {names[-1]}")]
        out.append({"title": f"schedule of {name}", "type": "schedule", "fields": fields})
    return out


def control_group(scenario: Scenario) -> dict[str, Any] | None:
    """The ``[control]`` table's set-points, gains and scan as fields (None without one)."""
    from pneumo.control.config import ControlSettings

    raw = scenario.document.get("control")
    if not isinstance(raw, dict):
        return None
    # the validated table knows the controller, a built-in or one of the user's own files
    spec = scenario.control.spec if scenario.control is not None else None
    fields = [f for f in model_fields(ControlSettings, "control", raw)
              if f["name"] in ("scan",)]
    if spec is not None and spec.setpoint != "none":
        unit = {"length": "mm", "velocity": "m/s", "force": "N"}.get(spec.setpoint, "")
        fields.append(_timeline("control.setpoint", "set-point", raw.get("setpoint"), "value",
                                f"set-points as 'time: value' ({spec.setpoint}, e.g. in "
                                f"{unit}), separated by ';'", f"0 s: 100 {unit}"))
    gains = raw.get("gains", {}) if isinstance(raw.get("gains"), dict) else {}
    for name in spec.params if spec is not None else ():
        assert spec is not None
        default = spec.defaults.get(name)
        given = gains.get(name)
        if default is None and given is None:
            continue  # a property of the plant (areas, ambient pressure), not a gain
        need = "> 0" if name in spec.positive else ">= 0"
        fields.append({"key": f"control.gains.{name}", "name": name,
                       "optional": default is None,
                       "description": f"gain or parameter of {spec.name} (SI units)",
                       "kind": "number", "bounds": {"gt" if need == "> 0" else "ge": 0.0},
                       "range": f"a number {need} (SI units)" + (
                           "; empty: from the cylinder" if default is None else ""),
                       "value": str(given if given is not None else
                                    (default if default is not None else "")),
                       "in_file": given is not None})
    if "disturbance" in raw:
        fields.append(_timeline("control.disturbance", "disturbance", raw.get("disturbance"),
                                "value", "load force steps as 'time: force', separated by ';'",
                                "1 s: 200 N"))
    title = f"control ({spec.name})" if spec is not None else "control"
    return {"title": title, "type": "control", "fields": fields}


def limit_x0(groups: list[dict[str, Any]], scenario: Scenario) -> None:
    """A cylinder's ``x0`` may lie from 0 to its stroke: say so in its field."""
    for group in groups:
        comp = scenario.components.get(group["title"])
        stroke = getattr(getattr(comp, "params", None), "stroke", None)
        if stroke is None:
            continue
        for f in group["fields"]:
            if f["name"] == "x0":
                f["bounds"] = {"ge": 0.0, "le": float(stroke)}
                f["range"] = range_text(f["bounds"], None, f.get("si_unit", "m"))
