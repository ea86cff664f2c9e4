"""The plant layout: every table the kernel holds, declared once.

Each kind of entity the kernel integrates (gas node, flow path with one parameter
block per law, piston, regulator poppet, the gas itself) is a :class:`Table` of
named fields, each with its dtype, unit and a one-line meaning.  Everything else
follows from these declarations:

* the column indices the kernel reads (``NODE.i.kind``, ``NODE.f.V0``: attributes
  of named tuples of ints, which numba freezes into literals);
* the builder's packing (:meth:`Table.pack_int`, :meth:`Table.pack_float` fill a row
  by field name and refuse an unknown or missing one);
* the runtime inputs (:data:`INPUTS`) and the layout page of ``docs/architecture.md``
  (:func:`layout_markdown`).

Adding a field is one line here; the kernel then reads it by name.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from pneumo.physics.gas import ADIABATIC as _ADIABATIC
from pneumo.physics.gas import ISOTHERMAL as _ISOTHERMAL
from pneumo.physics.gas import WALL as _WALL

Dtype = Literal["int", "float"]


@dataclass(frozen=True)
class Field:
    """One column of a table: name, dtype, unit (``-`` for a code or an index) and meaning."""

    name: str
    dtype: Dtype
    unit: str
    doc: str


class Table:
    """A table of the plant: an int array and a float array, one row per entity.

    Attributes
    ----------
    name : str
        Name of the entity (``node``, ``path``, ...).
    i, f : namedtuple
        Column index of every int and every float field, by field name.
    """

    def __init__(self, name: str, doc: str, fields: list[Field]):
        self.name = name
        self.doc = doc
        self.fields = tuple(fields)
        ints = [fl.name for fl in fields if fl.dtype == "int"]
        floats = [fl.name for fl in fields if fl.dtype == "float"]
        names = ints + floats
        if len(set(names)) != len(names):
            raise ValueError(f"table {name}: a field is declared twice")
        self.int_names = tuple(ints)
        self.float_names = tuple(floats)
        self.i: Any = namedtuple(f"{name.title()}Int", ints or ["none"])(*range(max(1, len(ints))))
        self.f: Any = namedtuple(f"{name.title()}Float", floats or ["none"])(
            *range(max(1, len(floats))))

    @property
    def n_int(self) -> int:
        """Number of int columns."""
        return len(self.int_names)

    @property
    def n_float(self) -> int:
        """Number of float columns."""
        return len(self.float_names)

    def empty(self, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """An int table filled with -1 and a float table filled with 0, ``rows`` long."""
        return (np.full((rows, self.n_int), -1, dtype=np.int64),
                np.zeros((rows, self.n_float)))

    def pack_int(self, row: np.ndarray, **values: int) -> None:
        """Fill an int row by field name; every int field must be given."""
        _pack(self.name, self.int_names, row, values)

    def pack_float(self, row: np.ndarray, **values: float) -> None:
        """Fill a float row by field name; every float field must be given."""
        _pack(self.name, self.float_names, row, values)

    def field(self, name: str) -> Field:
        """The declaration of field ``name``."""
        for fl in self.fields:
            if fl.name == name:
                return fl
        raise KeyError(f"table {self.name} has no field {name!r}")


def _pack(table: str, names: tuple[str, ...], row: np.ndarray, values: dict[str, Any]) -> None:
    unknown = set(values) - set(names)
    missing = set(names) - set(values)
    if unknown or missing:
        raise ValueError(f"table {table}: unknown fields {sorted(unknown)}, missing "
                         f"{sorted(missing)}")
    for k, name in enumerate(names):
        row[k] = values[name]


# node kinds
RESERVOIR = 0
VOLUME = 1
CHAMBER = 2

# thermal models of a volume: the codes of pneumo.physics.gas
ADIABATIC, ISOTHERMAL, WALL = _ADIABATIC, _ISOTHERMAL, _WALL


GAS = Table("gas", "the gas and the reference state of the flow laws (one row)", [
    Field("R", "float", "J/(kg K)", "specific gas constant"),
    Field("k", "float", "-", "ratio of specific heats cp/cv"),
    Field("rho0", "float", "kg/m^3", "reference density of the flow laws (ISO 6358)"),
    Field("T0", "float", "K", "reference temperature of the flow laws"),
])

NODE = Table("node", "a gas node: reservoir (fixed p, T), rigid volume or cylinder chamber", [
    Field("kind", "int", "-", "RESERVOIR, VOLUME or CHAMBER"),
    Field("thermal", "int", "-", "ADIABATIC, ISOTHERMAL or WALL"),
    Field("state", "int", "-", "index of the gas mass m in the state vector (U follows); "
          "-1 for a reservoir"),
    Field("piston", "int", "-", "piston that bounds a chamber, -1 otherwise"),
    Field("aux", "int", "-", "first bookkeeping state (delivered m, H; or Q_in, W_out)"),
    Field("p", "float", "Pa", "reservoir pressure, or initial pressure of a volume"),
    Field("T", "float", "K", "reservoir temperature, or initial temperature of a volume"),
    Field("V0", "float", "m^3", "fixed volume, or dead volume of a chamber"),
    Field("area", "float", "m^2", "piston area acting on a chamber"),
    Field("side", "float", "-", "+1: V grows with x (cap side); -1: V shrinks with x"),
    Field("hA", "float", "W/K", "wall heat conductance"),
    Field("T_wall", "float", "K", "wall temperature (isothermal: the held temperature)"),
])

PATH = Table("path", "a flow path between two nodes, with its law's parameter block", [
    Field("a", "int", "-", "node on side a (positive flow goes a to b)"),
    Field("b", "int", "-", "node on side b"),
    Field("law", "int", "-", "flow law: ISO 6358, nozzle, seed, pipe or linear"),
    Field("one_way", "int", "-", "1: flow only from a to b (check valve), 0: both ways"),
    Field("driver", "int", "-", "poppet whose lift scales the opening, -1 none"),
    Field("spear", "int", "-", "row of the spear table whose piston position closes the "
          "opening (an air cushion's bore), -1 none"),
    Field("block", "int", "-", "row of the path in its law's parameter block"),
    Field("state", "int", "-", "index of the path's mass flow in the state vector when the "
          "gas in it has inertia (a segment of a distributed pipe), -1: the flow follows "
          "the pressures at once"),
    Field("spool", "int", "-", "proportional spool whose position scales the opening "
          "through its characteristic, -1 none"),
    Field("spool_side", "int", "-", "+1: the path opens as the spool moves positive (P-A, "
          "B-R), -1: as it moves negative (P-B, A-R); 0 without a spool"),
])

#: parameter block of the ISO 6358 law
ISO6358 = Table("iso6358", "parameters of a restriction under ISO 6358", [
    Field("C", "float", "m^3/(s Pa)", "sonic conductance"),
    Field("b", "float", "-", "critical pressure ratio"),
    Field("m", "float", "-", "subsonic index"),
    Field("dpc", "float", "Pa", "cracking pressure"),
    Field("b_lam", "float", "-", "start of the laminar region"),
])

#: parameter block of the isentropic nozzle and the seed's law (the regulator's seat is one)
NOZZLE = Table("nozzle", "parameters of a restriction under the nozzle or the seed's law", [
    Field("area", "float", "m^2", "effective (nozzle) or flow (seed) area"),
    Field("b_lam", "float", "-", "start of the laminar region"),
    Field("full_lift", "float", "m", "lift of the driving poppet at full opening (0 when no "
          "poppet drives the path)"),
])

#: parameter block of the pipe laws (lumped and distributed segments)
PIPE = Table("pipe", "parameters of a pipe segment (compressible flow with friction)", [
    Field("length", "float", "m", "length"),
    Field("diameter", "float", "m", "inner diameter"),
    Field("roughness", "float", "m", "wall roughness (0: a smooth tube)"),
    Field("adiabatic", "float", "-", "1: adiabatic (Fanno) steady law, 0: isothermal"),
])

#: parameter block of the linearised resistance
LINEAR = Table("linear", "parameters of a linearised resistance", [
    Field("gain", "float", "kg/(s Pa)", "mass flow per pressure difference"),
    Field("dpc", "float", "Pa", "pressure difference below which nothing flows"),
])

PISTON = Table("piston", "a cylinder's piston with its load: hybrid stick/slip, end stops", [
    Field("node_a", "int", "-", "chamber A (cap side)"),
    Field("node_b", "int", "-", "chamber B (rod side); -1: the rod side vents to ambient"),
    Field("state", "int", "-", "index of the position x in the state vector (v follows)"),
    Field("aux", "int", "-", "first bookkeeping state (friction work, then load work)"),
    Field("A_cap", "float", "m^2", "cap-side piston area A_D"),
    Field("A_ann", "float", "m^2", "annulus area A_d"),
    Field("A_rod", "float", "m^2", "rod area, on which the atmosphere acts"),
    Field("stroke", "float", "m", "stroke"),
    Field("mass", "float", "kg", "moving mass"),
    Field("F_c", "float", "N", "Coulomb friction"),
    Field("F_s", "float", "N", "static (break-away) friction"),
    Field("f_v", "float", "N s/m", "viscous friction"),
    Field("p0", "float", "Pa", "ambient pressure on the rod end"),
    Field("v_s", "float", "m/s", "Stribeck velocity, 0 for none"),
    Field("k_spring", "float", "N/m", "return spring rate"),
    Field("F_spring", "float", "N", "return spring preload at x = 0"),
    Field("k_load", "float", "N/m", "load spring stiffness Cs"),
    Field("s_load", "float", "m", "load spring engagement position s_Cs"),
    Field("reverse", "float", "-", "1: the solver hands back control at an end stop"),
    Field("bump_s_ret", "float", "m", "thickness of the elastic bumper at the retracted "
          "end, 0 for none"),
    Field("bump_k_ret", "float", "N/m", "stiffness of the bumper at the retracted end"),
    Field("bump_c_ret", "float", "N s/m", "damping of the bumper at the retracted end"),
    Field("bump_s_ext", "float", "m", "thickness of the elastic bumper at the extended "
          "end, 0 for none"),
    Field("bump_k_ext", "float", "N/m", "stiffness of the bumper at the extended end"),
    Field("bump_c_ext", "float", "N s/m", "damping of the bumper at the extended end"),
])

#: the spear of an air cushion: the piston position closes a path (the cushion bore)
SPEAR = Table("spear", "an air cushion's spear: the piston's position closes the bore "
              "between a chamber and its port", [
    Field("piston", "int", "-", "the piston whose position drives the opening"),
    Field("x_open", "float", "m", "position at which the bore is still fully open (the "
          "cushion entry)"),
    Field("x_shut", "float", "m", "position beyond which the bore is shut (the spear's "
          "seal engaged); linear in between"),
])

POPPET = Table("poppet", "the closing element of a pressure reducing valve: smooth, stiff "
               "contacts at its stops", [
    Field("outlet", "int", "-", "the working chamber whose pressure closes it"),
    Field("inlet", "int", "-", "the inlet node"),
    Field("state", "int", "-", "index of the lift in the state vector (its velocity follows)"),
    Field("aux", "int", "-", "bookkeeping state of the damping work (an unused one follows)"),
    Field("A_diaphragm", "float", "m^2", "diaphragm area"),
    Field("lift_max", "float", "m", "lift limit"),
    Field("mass", "float", "kg", "moving mass"),
    Field("damping", "float", "N s/m", "viscous damping"),
    Field("p0", "float", "Pa", "ambient pressure on the diaphragm's dry side"),
    Field("rate", "float", "N/m", "spring rate"),
    Field("F_set", "float", "N", "set force of the spring"),
    Field("k_stop", "float", "N/m", "contact stiffness at the stops"),
    Field("c_stop", "float", "N s/m", "contact damping at the stops"),
    Field("setpoint", "int", "-", "row of the spool table whose position s sets the set "
          "force, F_set (s + 1)/2 (a proportional regulator), -1: F_set throughout"),
])

SPOOL = Table("spool", "a commanded element with a second-order response of its position "
              "to the command: the spool of a proportional directional valve (it sets the "
              "paths' openings) or the set point of a proportional regulator", [
    Field("state", "int", "-", "index of the spool position s (-1..1) in the state vector "
          "(its velocity follows)"),
    Field("command", "int", "-", "the valve's command channel: the path whose input opening "
          "o gives the command u = 2 o - 1 (o = U/10 V)"),
    Field("omega", "float", "rad/s", "natural frequency of the spool response"),
    Field("zeta", "float", "-", "damping ratio of the spool response"),
    Field("overlap", "float", "-", "overlap as a fraction of the spool travel (negative: "
          "underlap); a path opens once the spool passes it"),
    Field("leak", "float", "-", "leakage opening of a closed path (fraction of full "
          "opening)"),
])

#: the runtime inputs the kernel reads at every step (not tables of the plant: the
#: bundle :class:`pneumo.solvers.kernel.Inputs` carries them)
INPUTS = (
    Field("seg_t", "float", "s", "boundaries of the intervals in which every opening is "
          "linear (the valve commands, as ramps of the spool)"),
    Field("seg_open", "float", "-", "opening of every path at the start and end of every "
          "interval, 0 closed to 1 open"),
    Field("force", "float", "N", "external load force on every piston, against "
          "extension"),
)

TABLES = (GAS, NODE, PATH, ISO6358, NOZZLE, PIPE, LINEAR, PISTON, POPPET, SPEAR, SPOOL)

#: the plant's tables as the kernel takes them, one bundle
PlantArrays = namedtuple("PlantArrays", ["gas", "node_i", "node_f", "path_i", "iso_f",
                                         "nozzle_f", "pipe_f", "linear_f", "piston_i",
                                         "piston_f", "poppet_i", "poppet_f", "spear_i",
                                         "spear_f", "spool_i", "spool_f"])
#: the runtime inputs, one bundle: the fields of :data:`INPUTS`
Inputs = namedtuple("Inputs", ["seg_t", "seg_open", "force"])
assert Inputs._fields == tuple(fl.name for fl in INPUTS), "INPUTS and Inputs disagree"


def layout_markdown() -> str:
    """Every table and input of the layout as Markdown (for ``docs/architecture.md``)."""
    lines: list[str] = []
    for table in TABLES:
        lines += [f"### {table.name}", "", table.doc, "", "| field | dtype | unit | meaning |",
                  "|---|---|---|---|"]
        lines += [f"| `{fl.name}` | {fl.dtype} | {fl.unit} | {fl.doc} |" for fl in table.fields]
        lines.append("")
    lines += ["### inputs", "", "read by the kernel at every step", "",
              "| field | dtype | unit | meaning |", "|---|---|---|---|"]
    lines += [f"| `{fl.name}` | {fl.dtype} | {fl.unit} | {fl.doc} |" for fl in INPUTS]
    return "\n".join(lines) + "\n"
