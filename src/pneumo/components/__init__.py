"""Components: each knows its parameters, its ports and its physics, nothing else."""

from __future__ import annotations

from typing import Any

from pneumo.components.actuators import Cylinder, Load
from pneumo.components.base import Component, PortKind
from pneumo.components.sources import Ambient, Source, Tank
from pneumo.components.valves import Valve52, Valve53Closed

#: Every component type a scenario file may name, by its ``type`` key.
COMPONENT_TYPES: dict[str, type[Component[Any]]] = {
    c.type_name: c for c in (Source, Ambient, Tank, Valve52, Valve53Closed, Cylinder, Load)
}

__all__ = ["COMPONENT_TYPES", "Component", "PortKind"]
