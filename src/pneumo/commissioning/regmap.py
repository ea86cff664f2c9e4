"""The Modbus register map of a plant, derived from its scenario.

Four tables, as a PLC's Modbus client sees them (protocol addresses from 0; the
PLC notation 00001, 10001, 30001, 40001 is the address plus one):

* **coils** (read/write bits): one per valve solenoid, 1 energised;
* **discrete inputs** (read-only bits): two reed switches per cylinder,
  ``CYL.retracted`` and ``CYL.extended``, on within :data:`REED_BAND` of the stop;
* **input registers** (read-only words): every sensor as raw counts of a 16-bit
  analog input card, ``value = offset + scale * count``: position 0 to the stroke,
  velocity signed, pressures 0 to a standard transducer range (absolute), gas
  temperatures; then the plant time in ms as two words (high word first) and
  ``plant.faults``, the solver failures the server recovered from (:data:`FAULTS`);
* **holding registers** (read/write words): the path openings (proportional set-points,
  0 to 10000 for 0 to 1), each cylinder's external load force (signed, N per count), a
  proportional valve's spool command (signed, -10000 to 10000 for -1 to 1) and a
  proportional regulator's command voltage (0 to 10000 for 0 to 10 V).

The register of an input is its one declared range, over Modbus and OPC UA alike
(:meth:`RegisterMap.input`, :attr:`Register.limits`): a value beyond it is refused
(the write is not applied).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass
from typing import Any

from pneumo.circuit import network as nw

COIL, DISCRETE, INPUT, HOLDING = "coil", "discrete input", "input register", "holding register"
TABLES = (COIL, DISCRETE, INPUT, HOLDING)
#: PLC-style reference of address 0 of each table
PLC_BASE = {COIL: 1, DISCRETE: 10001, INPUT: 30001, HOLDING: 40001}
#: a reed switch at an end of the stroke is on within this of the stop [m]
REED_BAND = 1e-3
#: standard pressure transducer ranges, absolute [Pa]
PRESSURE_RANGES = tuple(b * 1e5 for b in (6, 10, 16, 25, 40, 63, 100, 160, 250))
#: full scale of the velocity sensor [m/s]
V_FULL = 2.0
#: temperature sensor span [K]
T_LOW, T_HIGH = 200.0, 400.0
#: raw counts of an opening of 1
OPENING_FULL = 10_000
#: full scale of a poppet lift sensor [m]
LIFT_FULL = 0.01
#: raw counts of a proportional valve's spool command of 1 (signed: -1 to 1)
COMMAND_FULL = 10_000
#: raw counts of a proportional regulator's command of :data:`VOLTAGE_FULL`
VOLTAGE_COUNTS = 10_000
#: full scale of a proportional regulator's command [V]
VOLTAGE_FULL = 10.0
#: the last input register of every map: how many times the solver failed while serving
#: and the plant went back to its last good snapshot
FAULTS = "plant.faults"


@dataclass(frozen=True)
class Register:
    """One entry of the map: where it is, what it carries and how counts scale.

    The engineering value is ``offset + scale * raw``, with ``raw`` read as a signed
    16-bit integer when ``signed`` is set; ``raw_min`` to ``raw_max`` is the range a
    client may write (or the card's range, for a sensor).
    """

    table: str
    address: int
    name: str
    unit: str
    offset: float
    scale: float
    raw_min: int
    raw_max: int
    signed: bool
    doc: str

    @property
    def reference(self) -> int:
        """The PLC-style reference (00001, 10001, 30001 or 40001 based)."""
        return PLC_BASE[self.table] + self.address

    @property
    def is_bit(self) -> bool:
        """A coil or a discrete input."""
        return self.table in (COIL, DISCRETE)

    def to_raw(self, value: float) -> int:
        """The counts for an engineering value, clipped to the raw range."""
        if self.is_bit:
            return int(value >= 0.5)
        if not math.isfinite(value):
            return self.raw_min
        raw = round((value - self.offset) / self.scale)
        return max(self.raw_min, min(self.raw_max, raw))

    def to_value(self, raw: int) -> float:
        """The engineering value of raw counts."""
        return self.offset + self.scale * raw

    def word(self, raw: int) -> int:
        """The 16-bit word on the wire for raw counts (two's complement if signed)."""
        return raw & 0xFFFF

    def from_word(self, word: int) -> int:
        """Raw counts from a 16-bit word on the wire."""
        if self.signed and word >= 0x8000:
            return word - 0x10000
        return word

    @property
    def limits(self) -> tuple[float, float]:
        """The lowest and highest engineering value (a client's writes stay inside)."""
        if self.is_bit:
            return 0.0, 1.0
        return self.to_value(self.raw_min), self.to_value(self.raw_max)

    @property
    def range_text(self) -> str:
        """The engineering range, for the table."""
        if self.is_bit:
            return "0/1"
        lo, hi = self.to_value(self.raw_min), self.to_value(self.raw_max)
        unit = "" if self.unit == "-" else self.unit
        return f"{lo:.6g} to {hi:.6g} {unit}".rstrip()


class RegisterMap:
    """Every register of a plant, by table and by name."""

    def __init__(self, registers: list[Register], title: str):
        self.registers = registers
        self.title = title
        self.by_table: dict[str, list[Register]] = {t: [] for t in TABLES}
        for reg in registers:
            self.by_table[reg.table].append(reg)
        self.by_name = {(r.table, r.name): r for r in registers}

    def find(self, table: str, name: str) -> Register:
        """The register of ``table`` carrying ``name``."""
        return self.by_name[(table, name)]

    def input(self, name: str) -> Register | None:
        """The coil or holding register of the plant input ``name`` (None: not served)."""
        return self.by_name.get((COIL, name)) or self.by_name.get((HOLDING, name))

    def rows(self) -> list[dict[str, Any]]:
        """The map as rows (the CSV's columns)."""
        return [{"table": r.table, "address": r.address, "reference": f"{r.reference:05d}",
                 "name": r.name, "type": "BOOL" if r.is_bit else ("INT" if r.signed else "UINT"),
                 "unit": r.unit, "offset": f"{r.offset:.9g}", "scale": f"{r.scale:.9g}",
                 "raw_min": r.raw_min, "raw_max": r.raw_max, "range": r.range_text,
                 "doc": r.doc} for r in self.registers]

    def csv(self) -> str:
        """The map as CSV, one register a row."""
        out = io.StringIO()
        rows = self.rows()
        writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        return out.getvalue()

    def table(self) -> str:
        """The map as an aligned text table, grouped by table."""
        lines = [f"Modbus register map of {self.title} (address from 0; value = offset + "
                 "scale * count)"]
        cols = ("address", "reference", "name", "type", "unit", "scale", "offset", "range")
        for table in TABLES:
            regs = [r for r in self.rows() if r["table"] == table]
            if not regs:
                continue
            lines += ["", f"{table}s:"]
            widths = {c: max(len(c), *(len(str(r[c])) for r in regs)) for c in cols}
            lines.append(("  " + "  ".join(f"{c:<{widths[c]}}" for c in cols)).rstrip())
            for r in regs:
                lines.append("  " + "  ".join(f"{r[c]!s:<{widths[c]}}" for c in cols).rstrip())
        return "\n".join(lines)


def pressure_range(p_max: float) -> float:
    """The smallest standard transducer range above 1.1 ``p_max`` [Pa].

    >>> pressure_range(7e5) / 1e5
    10.0
    """
    for full in PRESSURE_RANGES:
        if full >= 1.1 * p_max:
            return full
    return PRESSURE_RANGES[-1]


def append_register(regs: list[Register], reg: Register) -> None:
    """Append ``reg`` to ``regs`` at the next free address of its table."""
    address = sum(1 for r in regs if r.table == reg.table)
    regs.append(dataclasses.replace(reg, address=address))


def build(plant: Any, title: str = "the plant") -> RegisterMap:
    """The register map of ``plant`` (a :class:`pneumo.plant.stepping.Plant`)."""
    net = plant.net
    out0 = plant.read()
    p_max = max([v for k, v in out0.items() if k.endswith(".p")]
                + [float(net.node_f[i, nw.NF_P]) for i in range(len(net.node_names))
                   if int(net.node_i[i, nw.NI_KIND]) == nw.RESERVOIR] + [1e5])
    p_full = pressure_range(p_max)
    regs: list[Register] = []

    def add(table: str, name: str, unit: str, offset: float, scale: float, raw_min: int,
            raw_max: int, signed: bool, doc: str) -> None:
        append_register(regs, Register(table, 0, name, unit, offset, scale, raw_min,
                                       raw_max, signed, doc))

    for name, ch in plant.inputs.items():
        if ch.unit == "-" and not name.endswith((".opening", ".command")):
            add(COIL, name, "-", 0.0, 1.0, 0, 1, False, ch.doc)
    for c, cyl in enumerate(net.cyl_names):
        add(DISCRETE, f"{cyl}.retracted", "-", 0.0, 1.0, 0, 1, False,
            f"reed switch: on within {REED_BAND * 1e3:g} mm of the retracted stop")
        add(DISCRETE, f"{cyl}.extended", "-", 0.0, 1.0, 0, 1, False,
            f"reed switch: on within {REED_BAND * 1e3:g} mm of the extended stop "
            f"({float(net.cyl_f[c, nw.CF_STROKE]) * 1e3:g} mm)")
    for name, ch in plant.outputs.items():
        if name.endswith(".x"):
            stroke = float(net.cyl_f[list(net.cyl_names).index(name[:-2]), nw.CF_STROKE])
            add(INPUT, name, "m", 0.0, stroke / 65535, 0, 65535, False,
                f"{ch.doc}, 0 to the stroke ({stroke * 1e3:g} mm)")
        elif name.endswith(".v"):
            add(INPUT, name, "m/s", 0.0, V_FULL / 32767, -32767, 32767, True,
                f"{ch.doc}, signed, +-{V_FULL:g} m/s full scale")
        elif name.endswith(".p"):
            add(INPUT, name, "Pa", 0.0, p_full / 65535, 0, 65535, False,
                f"{ch.doc}, 0 to {p_full / 1e5:g} bar abs")
        elif name.endswith(".T"):
            add(INPUT, name, "K", T_LOW, (T_HIGH - T_LOW) / 65535, 0, 65535, False,
                f"{ch.doc}, {T_LOW:g} to {T_HIGH:g} K")
        elif name.endswith(".lift"):
            add(INPUT, name, "m", 0.0, LIFT_FULL / 65535, 0, 65535, False,
                f"{ch.doc}, 0 to {LIFT_FULL * 1e3:g} mm")
    add(INPUT, "plant.t_ms.hi", "ms", 0.0, 65536.0, 0, 65535, False,
        "plant time in ms, high word (t = 65536 hi + lo)")
    add(INPUT, "plant.t_ms.lo", "ms", 0.0, 1.0, 0, 65535, False, "plant time in ms, low word")
    append_register(regs, faults_register())
    for name, ch in plant.inputs.items():
        if name.endswith(".opening"):
            add(HOLDING, name, "-", 0.0, 1.0 / OPENING_FULL, 0, OPENING_FULL, False,
                f"{ch.doc}; 0 to {OPENING_FULL} for 0 to 1")
    for name, ch in plant.inputs.items():
        if name.endswith(".F_load"):
            c = list(net.cyl_names).index(name.removesuffix(".F_load"))
            regs.append(force_register(net, c, name, ch.doc,
                                       sum(1 for r in regs if r.table == HOLDING), p_full))
    for name, ch in plant.inputs.items():
        if name.endswith(".command"):
            add(HOLDING, name, "-", 0.0, 1.0 / COMMAND_FULL, -COMMAND_FULL, COMMAND_FULL, True,
                f"{ch.doc}; signed, -{COMMAND_FULL} to {COMMAND_FULL} for -1 to 1")
        elif name.endswith(".voltage"):
            add(HOLDING, name, "V", 0.0, VOLTAGE_FULL / VOLTAGE_COUNTS, 0, VOLTAGE_COUNTS, False,
                f"{ch.doc}; 0 to {VOLTAGE_COUNTS} for 0 to {VOLTAGE_FULL:g} V")
    return RegisterMap(regs, title)


def faults_register() -> Register:
    """The input register :data:`FAULTS` (its address is set by :func:`append_register`)."""
    return Register(INPUT, 0, FAULTS, "-", 0.0, 1.0, 0, 65535, False,
                    "solver failures while serving (each time the plant went back to its "
                    "last good state and inputs; 65535 and more read 65535)")


def force_register(net: Any, c: int, name: str, doc: str, address: int,
                   p_full: float) -> Register:
    """The holding register of cylinder ``c``'s load force: signed, 1 N per count, or 10,
    100, 1000 N when twice the force of ``p_full`` [Pa] on the cap side needs it."""
    force = p_full * float(net.cyl_f[c, nw.CF_ACAP])
    scale = next(s for s in (1.0, 10.0, 100.0, 1000.0) if 2 * force < 32767 * s)
    return Register(HOLDING, address, name, "N", 0.0, scale, -32767, 32767, True,
                    f"{doc}; signed, {scale:g} N per count")
