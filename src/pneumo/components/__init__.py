"""Components: each knows its parameters, its ports and its physics, nothing else."""

from __future__ import annotations

from typing import Any

from pneumo.components.actuators import Cylinder, Load, SingleActingCylinder
from pneumo.components.base import Component, PortKind
from pneumo.components.lines import CheckValve, FlowControl, Pipe, Tee
from pneumo.components.regulator import Regulator
from pneumo.components.sources import Ambient, Bottle, Source, Tank
from pneumo.components.valve_types import VALVES

#: Every component type a scenario file may name, by its ``type`` key.
_TYPES: tuple[type[Component[Any]], ...] = (
    Source, Ambient, Tank, Bottle, Regulator, Pipe, Tee, CheckValve, FlowControl,
    *VALVES.values(), Cylinder, SingleActingCylinder, Load,
)
COMPONENT_TYPES: dict[str, type[Component[Any]]] = {c.type_name: c for c in _TYPES}

__all__ = ["COMPONENT_TYPES", "Component", "PortKind"]
