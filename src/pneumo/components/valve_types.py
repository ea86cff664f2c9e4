"""The catalogue of directional valves: ports, paths and the open paths of each position.

Ports follow ISO 5599: ``P`` supply, ``A`` and ``B`` outlets, ``R`` the one
exhaust of a 3- or 4-port valve, ``RA`` and ``RB`` the exhausts of a 5-port
valve (``RA`` serves ``A``, ``RB`` serves ``B``).  A path ``X_Y`` joins ports X
and Y; gas flows through an open path either way, from the higher pressure to
the lower.  Three-position valves name their middle position ``centre``.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pneumo.components.base import PortKind
from pneumo.components.proportional import ProportionalValve53
from pneumo.components.valves import (
    VALVE_TYPES,
    SpringValve,
    TwoPositionValve,
    Valve,
    Valve32Params,
    ValveParams,
)

Positions = dict[str, frozenset[str]]


def _ports(*names: str) -> dict[str, PortKind]:
    return {name: PortKind.GAS_PATH for name in names}


def _with_centre(two: Positions, centre: frozenset[str]) -> Positions:
    return {"extend": two["extend"], "centre": centre, "retract": two["retract"]}


_THREE_PORTS = _ports("P", "A", "R")
_THREE_PATHS = {"P_A": ("P", "A"), "A_R": ("A", "R")}

_FOUR_PORTS = _ports("P", "A", "B", "R")
_FOUR_PATHS = {"P_A": ("P", "A"), "B_R": ("B", "R"), "P_B": ("P", "B"), "A_R": ("A", "R")}
_FOUR_TWO: Positions = {"extend": frozenset({"P_A", "B_R"}),
                        "retract": frozenset({"P_B", "A_R"})}

_FIVE_PORTS = _ports("P", "A", "B", "RA", "RB")
_FIVE_PATHS = {"P_A": ("P", "A"), "B_RB": ("B", "RB"), "P_B": ("P", "B"), "A_RA": ("A", "RA")}
_FIVE_TWO: Positions = {"extend": frozenset({"P_A", "B_RB"}),
                        "retract": frozenset({"P_B", "A_RA"})}

_CLOSED: frozenset[str] = frozenset()
_PRESSURE = frozenset({"P_A", "P_B"})


class Valve32(SpringValve[Valve32Params]):
    """3/2 valve: ``open`` connects P to A, ``closed`` blocks P and exhausts A to R.

    Always monostable: the rest position is ``normally`` (``closed`` by default);
    ``on`` is the other position.
    """

    type_name = "valve_3_2"
    params_model = Valve32Params
    ports = _THREE_PORTS
    paths = _THREE_PATHS
    positions: ClassVar[Positions] = {"open": frozenset({"P_A"}),
                                      "closed": frozenset({"A_R"})}

    def rest(self) -> str | None:
        return self.params.normally


class Valve33Closed(Valve[ValveParams]):
    """3/3 closed-centre valve: ``charge`` connects P to A, ``hold`` blocks every port,
    ``exhaust`` vents A to R.  One per chamber charges, locks or exhausts it (the seed's
    X/3 locked T-joint, its Fig. 13)."""

    type_name = "valve_3_3_closed"
    ports = _THREE_PORTS
    paths = _THREE_PATHS
    positions: ClassVar[Positions] = {"charge": frozenset({"P_A"}), "hold": _CLOSED,
                                      "exhaust": frozenset({"A_R"})}


class Valve42(TwoPositionValve):
    """4/2 valve: ``extend`` connects P to A and B to R; ``retract`` P to B and A to R."""

    type_name = "valve_4_2"
    ports = _FOUR_PORTS
    paths = _FOUR_PATHS
    positions: ClassVar[Positions] = _FOUR_TWO


class Valve52(TwoPositionValve):
    """5/2 valve: ``extend`` connects P to A and B to RB; ``retract`` P to B and A to RA."""

    type_name = "valve_5_2"
    ports = _FIVE_PORTS
    paths = _FIVE_PATHS
    positions: ClassVar[Positions] = _FIVE_TWO


class Valve43Closed(Valve[ValveParams]):
    """4/3 closed-centre valve: as the 4/2 plus ``centre`` with all ports blocked."""

    type_name = "valve_4_3_closed"
    ports = _FOUR_PORTS
    paths = _FOUR_PATHS
    positions: ClassVar[Positions] = _with_centre(_FOUR_TWO, _CLOSED)


class Valve43Exhaust(Valve[ValveParams]):
    """4/3 exhaust-centre valve: ``centre`` vents A and B to R and blocks P."""

    type_name = "valve_4_3_exhaust"
    ports = _FOUR_PORTS
    paths = _FOUR_PATHS
    positions: ClassVar[Positions] = _with_centre(_FOUR_TWO, frozenset({"A_R", "B_R"}))


class Valve43Pressure(Valve[ValveParams]):
    """4/3 pressure-centre valve: ``centre`` joins P to A and to B and blocks R."""

    type_name = "valve_4_3_pressure"
    ports = _FOUR_PORTS
    paths = _FOUR_PATHS
    positions: ClassVar[Positions] = _with_centre(_FOUR_TWO, _PRESSURE)


class Valve53Closed(Valve[ValveParams]):
    """5/3 closed-centre valve: as the 5/2 plus ``centre`` with all ports blocked."""

    type_name = "valve_5_3_closed"
    ports = _FIVE_PORTS
    paths = _FIVE_PATHS
    positions: ClassVar[Positions] = _with_centre(_FIVE_TWO, _CLOSED)


class Valve53Exhaust(Valve[ValveParams]):
    """5/3 exhaust-centre valve: ``centre`` vents A to RA and B to RB and blocks P."""

    type_name = "valve_5_3_exhaust"
    ports = _FIVE_PORTS
    paths = _FIVE_PATHS
    positions: ClassVar[Positions] = _with_centre(_FIVE_TWO, frozenset({"A_RA", "B_RB"}))


class Valve53Pressure(Valve[ValveParams]):
    """5/3 pressure-centre valve: ``centre`` joins P to A and to B and blocks RA and RB."""

    type_name = "valve_5_3_pressure"
    ports = _FIVE_PORTS
    paths = _FIVE_PATHS
    positions: ClassVar[Positions] = _with_centre(_FIVE_TWO, _PRESSURE)


_CHAMBER_A = {"charge": frozenset({"P_A"}), "hold": _CLOSED, "exhaust": frozenset({"A_RA"})}
_CHAMBER_B = {"charge": frozenset({"P_B"}), "hold": _CLOSED, "exhaust": frozenset({"B_RB"})}


class ValvePair52(Valve[ValveParams]):
    """Two monostable 5/2 valves, one per chamber: each chamber charged, held or exhausted.

    The seed paper drives chamber A and chamber B each from its own monostable
    5/2 valve, "which allows individually chamber A and B to be charged, locked,
    or exhausted".  A single 5/2 valve only charges or exhausts its outlet; the
    real circuit gets *hold* by using each valve with one outlet plugged, or with
    a second valve (a 2/2 shut-off) in series, so that the chamber line can be
    blocked.  This component models the result, not the plumbing: per chamber
    three states, ``charge`` (P to the chamber), ``hold`` (both of that chamber's
    paths closed) and ``exhaust`` (the chamber to its exhaust).  A position is
    ``<A state>-<B state>``, e.g. ``charge-exhaust`` or ``hold-hold``; every
    switch ramps over ``switching_time``.
    """

    type_name = "valve_pair_5_2"
    ports = _FIVE_PORTS
    paths: ClassVar[dict[str, tuple[str, str]]] = {
        "P_A": ("P", "A"), "A_RA": ("A", "RA"), "P_B": ("P", "B"), "B_RB": ("B", "RB"),
    }
    positions: ClassVar[Positions] = {
        f"{a}-{b}": _CHAMBER_A[a] | _CHAMBER_B[b] for a in _CHAMBER_A for b in _CHAMBER_B
    }

    def solenoids(self) -> dict[str, str]:
        """Two per chamber: ``solenoid_A_charge``, ``solenoid_A_exhaust``, and B's."""
        return {f"solenoid_{side}_{state}": f"{side}:{state}" for side in "AB"
                for state in ("charge", "exhaust")}

    def position_of(self, energised: set[str], current: str) -> str:
        """Each chamber charges or exhausts with its one solenoid on, and holds otherwise."""
        states = []
        for side in "AB":
            on = [state for state in ("charge", "exhaust")
                  if f"solenoid_{side}_{state}" in energised]
            states.append(on[0] if len(on) == 1 else "hold")
        return f"{states[0]}-{states[1]}"


#: Every directional valve, by its scenario ``type``.
VALVES: dict[str, type[Valve[Any]]] = {
    v.type_name: v
    for v in (Valve32, Valve33Closed, Valve42, Valve52, Valve43Closed, Valve43Exhaust,
              Valve43Pressure, Valve53Closed, Valve53Exhaust, Valve53Pressure, ValvePair52,
              ProportionalValve53)
}
VALVE_TYPES.update(VALVES)
