"""Boundaries of fixed state: an ideal pressure source, the ambient (exhaust) and a closed tank."""

from __future__ import annotations

from typing import ClassVar, Literal

from pneumo.circuit.builder import NetworkBuilder
from pneumo.components.base import Component, Params, PortKind, ScenarioContext
from pneumo.components.thermal import ThermalParams, thermal_of
from pneumo.params.quantities import Pressure, Temperature, Volume


class SourceParams(Params):
    """Ideal source: a reservoir of infinite capacity at ``p`` [Pa abs] and ``T`` [K]."""

    type: Literal["source"]
    p: Pressure
    T: Temperature | None = None


class Source(Component[SourceParams]):
    """Ideal pressure source (compressor line of infinite capacity)."""

    type_name = "source"
    params_model = SourceParams
    ports: ClassVar[dict[str, PortKind]] = {"port": PortKind.GAS_VOLUME}

    def build_volumes(self, b: NetworkBuilder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        T = p.T if p.T is not None else ctx.T_ambient
        return {"port": b.add_reservoir(self.name, p.p, T)}


class AmbientParams(Params):
    """The atmosphere a circuit exhausts to; pressure and temperature default to the scenario's."""

    type: Literal["ambient"]
    p: Pressure | None = None
    T: Temperature | None = None


class Ambient(Component[AmbientParams]):
    """Exhaust to the atmosphere (a reservoir at ambient pressure and temperature)."""

    type_name = "ambient"
    params_model = AmbientParams
    ports: ClassVar[dict[str, PortKind]] = {"port": PortKind.GAS_VOLUME}

    def build_volumes(self, b: NetworkBuilder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        return {
            "port": b.add_reservoir(
                self.name,
                p.p if p.p is not None else ctx.p_ambient,
                p.T if p.T is not None else ctx.T_ambient,
            )
        }


class TankParams(ThermalParams):
    """Closed rigid tank of volume ``V`` [m^3] starting at ``p`` [Pa abs] and ``T`` [K]."""

    type: Literal["tank"]
    V: Volume
    p: Pressure
    T: Temperature | None = None


class Tank(Component[TankParams]):
    """A closed, rigid gas volume (air receiver, bottle, buffer tank)."""

    type_name = "tank"
    params_model = TankParams
    ports: ClassVar[dict[str, PortKind]] = {"port": PortKind.GAS_VOLUME}

    def build_volumes(self, b: NetworkBuilder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        T = p.T if p.T is not None else ctx.T_ambient
        code, hA, T_wall = thermal_of(p, ctx, T)
        return {"port": b.add_volume(self.name, p.V, p.p, T, code, hA, T_wall)}
