"""What every component is: validated parameters, named ports, and how it enters a network."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import ClassVar, Generic, TypeVar

from pydantic import BaseModel, ConfigDict, PositiveInt

from pneumo.circuit.builder import NetworkBuilder
from pneumo.params.quantities import TimeOrZero


class PortKind(Enum):
    """What a port brings to the junction it is joined at."""

    #: the component owns the gas volume of the junction (source, ambient, tank, chamber)
    GAS_VOLUME = "gas volume"
    #: one end of a flow path inside the component (valve port)
    GAS_PATH = "gas path"
    #: the piston rod or the load it moves
    ROD = "rod"


class Params(BaseModel):
    """Base of every parameter model: frozen, unknown keys rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Switch(Params):
    """One valve command: at time ``t`` [s] the valve is told to go to ``position``."""

    t: TimeOrZero
    position: str


class Reverse(Params):
    """The seed's reversal at the stroke ends (continuous cycling).

    Whenever ``cylinder`` reaches its extended end stop the valve is switched to
    ``at_extended``; at the retracted stop to ``at_retracted``; ``count``
    reversals in all (unset: until the end of the run).
    """

    cylinder: str
    at_extended: str = "retract"
    at_retracted: str = "extend"
    count: PositiveInt | None = None


class Schedule(Params):
    """Valve positions over time: ``initial`` before the first switch, then each switch,
    and optionally a reversal at every stroke end."""

    initial: str
    switch: list[Switch] = []
    reverse: Reverse | None = None


@dataclass(frozen=True)
class ScenarioContext:
    """Scenario-wide values a component may need while it builds itself."""

    p_ambient: float
    T_ambient: float
    thermal: str
    b_laminar: float
    law: str = "iso6358"


P = TypeVar("P", bound=Params)


class Component(Generic[P]):
    """A named part of a circuit.

    Subclasses define ``type_name``, ``params_model`` and ``ports``.
    """

    type_name: ClassVar[str]
    params_model: ClassVar[type[Params]]
    ports: ClassVar[dict[str, PortKind]]

    def __init__(self, name: str, params: P):
        self.name = name
        self.params = params

    def build_volumes(self, b: NetworkBuilder, ctx: ScenarioContext) -> dict[str, int]:
        """Add the gas volumes this component owns; return the node of each GAS_VOLUME port."""
        return {}

    def build_paths(
        self, b: NetworkBuilder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        """Add the flow paths between the nodes its GAS_PATH ports are joined to."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
