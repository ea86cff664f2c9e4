"""Pipes, the seed's T-joint, check valves and one-way flow control valves."""

from __future__ import annotations

import math
from typing import ClassVar, Literal

from pydantic import Field, PositiveInt, model_validator

from pneumo.components.base import (
    Builder,
    Component,
    Params,
    PathSpec,
    PortKind,
    ScenarioContext,
    Schedule,
)
from pneumo.components.thermal import ThermalParams, thermal_of
from pneumo.components.valves import FlowPathParams, _check_complete, add_flow_path
from pneumo.params.quantities import (
    FlowGain,
    Length,
    LengthOrZero,
    LineLength,
    Pressure,
    PressureDrop,
    Volume,
)
from pneumo.physics.flow import LAW_LINEAR, LAW_PIPE

#: a distributed line's default segment length [m]: enough for the peak pressures of the
#: paper scenario (within 0.6 % of 4 segments per metre) at about twice a lumped pipe's
#: cost; a wave front's timing needs 20 segments or more (docs/physics.md, section 7.4)
SEGMENT_LENGTH = 1.0


def default_segments(model: str, length: float) -> int:
    """Number of segments of a pipe whose ``segments`` is not given.

    A lumped pipe is one segment (its steady law does not depend on the number);
    a distributed one a segment per :data:`SEGMENT_LENGTH` (rounded up), at most 50.
    """
    if model == "lumped":
        return 1
    return min(50, max(1, math.ceil(length / SEGMENT_LENGTH - 1e-9)))


class PipeParams(ThermalParams):
    """A straight pipe: inner ``diameter``, ``length`` and wall ``roughness`` [m].

    Cut in ``segments`` equal pieces: the gas volume goes to the nodes between them
    (half a piece at each end), the wall friction of each piece to a path between
    them with the isothermal compressible law
    (:func:`pneumo.physics.pipeflow.isothermal_pipe_flow`).  ``model`` is

    * ``"lumped"`` (default): the flow follows the pressures at once; one segment
      unless ``segments`` says more; ``flow = "adiabatic"`` takes the Fanno law
      (:func:`pneumo.physics.fanno.fanno_pipe_flow`) instead of the isothermal one;
    * ``"distributed"``: the mass flow of each segment is a state that the pressures
      accelerate (pressure waves at the speed of sound, reflected at closed ends); one
      segment per metre unless ``segments`` says (:func:`default_segments`).

    ``p_initial`` is the initial pressure (default: ambient).
    """

    type: Literal["pipe"]
    diameter: Length
    length: LineLength
    roughness: LengthOrZero = 0.0
    model: Literal["lumped", "distributed"] = "lumped"
    flow: Literal["isothermal", "adiabatic"] = "isothermal"
    segments: PositiveInt | None = Field(default=None, le=50)
    p_initial: Pressure | None = None

    @model_validator(mode="after")
    def _flow_of_a_lumped_pipe(self) -> PipeParams:
        if self.flow == "adiabatic" and self.model == "distributed":
            raise ValueError("flow = 'adiabatic' is a lumped pipe's steady law; a "
                             "distributed pipe's segments follow their momentum balance "
                             "(use model = 'lumped' or flow = 'isothermal')")
        return self

    @property
    def n_segments(self) -> int:
        """The number of segments, given or by default (:func:`default_segments`)."""
        if self.segments is not None:
            return self.segments
        return default_segments(self.model, self.length)


class Pipe(Component[PipeParams]):
    """A pipe between its ends ``a`` and ``b``; each end is a gas volume (half a segment)."""

    type_name = "pipe"
    params_model = PipeParams
    ports: ClassVar[dict[str, PortKind]] = {"a": PortKind.GAS_VOLUME, "b": PortKind.GAS_VOLUME}

    def build_volumes(self, b: Builder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        n = p.n_segments
        piece = 0.25 * math.pi * p.diameter**2 * p.length / n
        code, hA, T_wall = thermal_of(p, ctx, ctx.T_ambient)
        p_start = p.p_initial if p.p_initial is not None else ctx.p_ambient
        self._nodes = []
        for k in range(n + 1):
            share = 0.5 if k in (0, n) else 1.0
            label = "a" if k == 0 else "b" if k == n else str(k)
            self._nodes.append(b.add_volume(f"{self.name}.{label}", share * piece, p_start,
                                            ctx.T_ambient, code, hA * share / n, T_wall))
        return {"a": self._nodes[0], "b": self._nodes[-1]}

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        p = self.params
        n = p.n_segments
        nodes = [node_of["a"], *[b.node_index(i) for i in self._nodes[1:-1]], node_of["b"]]
        for k in range(n):
            b.add_restriction(PathSpec(
                f"{self.name}.friction{k + 1 if n > 1 else ''}", nodes[k], nodes[k + 1], LAW_PIPE,
                0.0, 0.0, 0.5, 0.0, 0.0, ctx.b_laminar, [], length=p.length / n,
                diameter=p.diameter, roughness=p.roughness, inertia=p.model == "distributed",
                adiabatic=p.flow == "adiabatic"))


class TeeParams(ThermalParams):
    """The seed's T-joint (Figs. 12 and 13): a small body volume at ``in`` feeding two
    branches, each a linearised resistance of ``gain`` [kg/(s Pa)] and, with ``check``,
    a check valve of ``cracking`` pressure [Pa] so that one branch cannot feed the other.
    """

    type: Literal["tee"]
    gain: FlowGain = 2e-6
    check: bool = True
    cracking: PressureDrop = 0.0
    volume: Volume = 2e-6
    p_initial: Pressure | None = None


class Tee(Component[TeeParams]):
    """T-joint: ``in`` (its body, a gas volume) to the branches ``a`` and ``b``."""

    type_name = "tee"
    params_model = TeeParams
    ports: ClassVar[dict[str, PortKind]] = {
        "in": PortKind.GAS_VOLUME, "a": PortKind.GAS_PATH, "b": PortKind.GAS_PATH,
    }

    def build_volumes(self, b: Builder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        code, hA, T_wall = thermal_of(p, ctx, ctx.T_ambient)
        p_start = p.p_initial if p.p_initial is not None else ctx.p_ambient
        return {"in": b.add_volume(self.name, p.volume, p_start, ctx.T_ambient, code, hA,
                                   T_wall)}

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        p = self.params
        for branch in ("a", "b"):
            b.add_restriction(PathSpec(
                f"{self.name}.{branch}", node_of["in"], node_of[branch], LAW_LINEAR, 0.0, 0.0, 0.5,
                p.cracking if p.check else 0.0, 0.0, ctx.b_laminar, [], one_way=p.check,
                gain=p.gain))


class CheckValveParams(Params):
    """Check valve: flow only from ``in`` to ``out``, once the pressure difference
    exceeds ``flow.cracking`` (ISO 6358-1:2013 form)."""

    type: Literal["check_valve"]
    flow: FlowPathParams

    @model_validator(mode="after")
    def _complete(self) -> CheckValveParams:
        _check_complete(self.flow, "flow")
        return self


class CheckValve(Component[CheckValveParams]):
    """Check (non-return) valve from ``in`` to ``out``."""

    type_name = "check_valve"
    params_model = CheckValveParams
    ports: ClassVar[dict[str, PortKind]] = {"in": PortKind.GAS_PATH, "out": PortKind.GAS_PATH}

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        add_flow_path(b, f"{self.name}.check", node_of["in"], node_of["out"],
                      self.params.flow, ctx, [], one_way=True,
                      key=f"components.{self.name}.flow")


class FlowControlParams(Params):
    """One-way flow control valve: a ``throttle`` both ways in parallel with a ``check``
    valve that passes freely from ``in`` to ``out``.

    Meter-out speed control: ``out`` towards the cylinder chamber, ``in`` towards
    the directional valve, so the chamber fills freely and exhausts through the
    throttle.  Meter-in: the other way round.
    """

    type: Literal["flow_control"]
    throttle: FlowPathParams
    check: FlowPathParams

    @model_validator(mode="after")
    def _complete(self) -> FlowControlParams:
        _check_complete(self.throttle, "throttle")
        _check_complete(self.check, "check")
        return self


class FlowControl(Component[FlowControlParams]):
    """One-way flow control (throttle + check) between ``in`` and ``out``."""

    type_name = "flow_control"
    params_model = FlowControlParams
    ports: ClassVar[dict[str, PortKind]] = {"in": PortKind.GAS_PATH, "out": PortKind.GAS_PATH}

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        p = self.params
        add_flow_path(b, f"{self.name}.throttle", node_of["in"], node_of["out"], p.throttle,
                      ctx, [], key=f"components.{self.name}.throttle")
        add_flow_path(b, f"{self.name}.check", node_of["in"], node_of["out"], p.check, ctx,
                      [], one_way=True, key=f"components.{self.name}.check")
