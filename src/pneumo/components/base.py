"""What every component is: validated parameters, named ports, and how it enters a network."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from itertools import pairwise
from typing import ClassVar, Generic, Protocol, TypeVar

from pydantic import BaseModel, ConfigDict, PositiveInt

from pneumo.params.quantities import TimeOrZero

#: Opening breakpoints of a flow path: (time [s], opening [-]); equal times make a jump.
Breakpoints = list[tuple[float, float]]


def opening_at(bp: Breakpoints, t: float, left: bool) -> float:
    """Opening at ``t`` [s] from breakpoints [-]; ``left`` takes the limit from before ``t``."""
    if not bp:
        return 1.0
    if t < bp[0][0] or (left and t == bp[0][0]):
        return bp[0][1]
    for (ta, oa), (tb, ob) in pairwise(bp):
        inside = ta <= t < tb if not left else ta < t <= tb
        if inside:
            return oa if tb == ta else oa + (ob - oa) * (t - ta) / (tb - ta)
    return bp[-1][1]


@dataclass(frozen=True)
class PathSpec:
    """A flow path between nodes ``a`` and ``b`` whose opening follows ``opening``, as a
    component adds it (:meth:`Builder.add_restriction`).

    ``law`` is the flow law (``pneumo.physics.flow.LAW_*``) with its coefficients: the
    ISO 6358 conductance ``C`` [m^3/(s Pa)], critical ratio ``b_crit`` [-], subsonic
    index ``m`` [-], cracking pressure ``dpc`` [Pa], ``area`` [m^2] and the laminar
    ratio ``b_lam`` [-].  ``one_way`` lets gas pass only from a to b (a check valve);
    ``driver`` is a poppet whose lift over ``full_lift`` [m] scales the opening; ``spear``
    a row of :meth:`Builder.add_spear` whose piston position closes it; ``length``,
    ``diameter``, ``roughness`` [m] and ``gain`` [kg/(s Pa)] belong to the pipe and
    linear laws; ``inertia`` makes a pipe path's mass flow a state (the momentum of the
    gas in a segment of a distributed line); ``adiabatic`` gives a pipe path the Fanno
    law instead of the isothermal one; ``spool`` a row of :meth:`Builder.add_spool`
    whose position opens the path on its side ``spool_side`` (+1 or -1).
    """

    name: str
    a: int
    b: int
    law: int
    C: float
    b_crit: float
    m: float
    dpc: float
    area: float
    b_lam: float
    opening: Breakpoints
    one_way: bool = False
    driver: int = -1
    length: float = 0.0
    diameter: float = 0.0
    gain: float = 0.0
    full_lift: float = 0.0
    spear: int = -1
    roughness: float = 0.0
    inertia: bool = False
    adiabatic: bool = False
    spool: int = -1
    spool_side: int = 0


class Builder(Protocol):
    """What a component may add to the plant while it builds itself.

    :class:`pneumo.circuit.builder.NetworkBuilder` implements it; components know
    only this interface, not the circuit layer.
    """

    #: specific gas constant of the plant's gas [J/(kg K)]
    R: float

    def add_reservoir(self, name: str, p: float, T: float) -> int:
        """A node of fixed pressure [Pa] and temperature [K]; returns its index."""
        ...

    def add_volume(self, name: str, V: float, p: float, T: float, thermal: int, hA: float,
                   T_wall: float) -> int:
        """A rigid gas volume [m^3] at ``p`` [Pa], ``T`` [K]; returns its node."""
        ...

    def add_cylinder(self, name: str, bore: float, rod: float, stroke: float, x0: float,
                     p_ambient: float) -> int:
        """A piston [m] and its ambient [Pa]; returns the body's index."""
        ...

    def add_chamber(self, name: str, cyl: int, cap_side: bool, V_dead: float, p: float,
                    T: float, thermal: int, hA: float, T_wall: float) -> int:
        """A chamber of body ``cyl``: dead volume [m^3] plus the swept volume."""
        ...

    def attach_load(self, cyl: int, mass: float, coulomb: float, static: float,
                    viscous: float, force: float, v_stribeck: float = 0.0,
                    k_load: float = 0.0, s_load: float = 0.0) -> None:
        """Mass [kg], friction [N, N, N s/m], force [N] and load spring on a rod."""
        ...

    def add_return_spring(self, cyl: int, rate: float, preload: float) -> None:
        """A return spring [N/m] with ``preload`` [N] at x = 0."""
        ...

    def add_poppet(self, name: str, outlet: int, inlet: int, mass: float, damping: float,
                   diaphragm: float, F_set: float, rate: float, lift_max: float,
                   k_stop: float, c_stop: float, p_ambient: float, setpoint: int = -1) -> int:
        """A regulator's closing element as a moving body; returns its index."""
        ...

    def add_restriction(self, path: PathSpec) -> int:
        """A flow path (see :class:`PathSpec`); returns its index."""
        ...

    def add_spool(self, name: str, command: int, omega: float, zeta: float, overlap: float,
                  leak: float, s0: float = 0.0) -> int:
        """A proportional valve's spool commanded by path ``command``'s input opening, with
        natural frequency ``omega`` [rad/s], damping ratio ``zeta`` [-], ``overlap`` and
        ``leak`` [-]; returns its row, for :meth:`add_restriction`'s ``spool``."""
        ...

    def add_spear(self, cyl: int, x_open: float, x_shut: float) -> int:
        """An air cushion's spear on piston ``cyl``, open to ``x_open`` and shut beyond
        ``x_shut`` [m]; returns its row, for :meth:`add_restriction`'s ``spear``."""
        ...

    def add_bumper(self, cyl: int, extended: bool, thickness: float, stiffness: float,
                   damping: float) -> None:
        """An elastic bumper [m, N/m, N s/m] before one end stop of piston ``cyl``."""
        ...

    def node_index(self, i: int) -> int:
        """The node that node ``i`` was merged into (itself if it was not)."""
        ...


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

    def build_volumes(self, b: Builder, ctx: ScenarioContext) -> dict[str, int]:
        """Add the gas volumes this component owns; return the node of each GAS_VOLUME port."""
        return {}

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        """Add the flow paths between the nodes its GAS_PATH ports are joined to."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
