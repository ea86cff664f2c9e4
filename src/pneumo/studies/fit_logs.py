"""Bench logs for ``pneumo fit``: CSV columns mapped to signals, in SI, cleaned.

A log is a CSV file with a header row, ``,`` or ``;`` between fields and ``.`` as the
decimal point.  ``--map "COL=SIGNAL [UNIT]"`` names a column, the signal it measures
(a name ``pneumo signals`` lists, or ``t`` for the time column, which is required)
and its unit (required for a dimensioned signal).  A gauge pressure is relative to
the scenario's ambient pressure.  Every value becomes SI once, here, by the unit's
factor and offset: ``si = a x + b``.

What real logs hold, and what happens to it: empty fields and ``nan`` are gaps,
dropped signal by signal; a repeated time stamp keeps its first row (counted in the
warnings); a time that runs backwards is refused, naming the row; a log longer than
the run is cut at ``t_end``.
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pneumo.errors import InputError

#: the SI unit of a recorded signal -> the dimension its --map unit is read in
DIMENSION_OF_UNIT = {"m": "length", "m/s": "velocity", "Pa": "pressure", "K": "temperature",
                     "N": "force", "s": "time", "kg": "mass", "m^3": "volume",
                     "J": "energy", "W": "power"}
_MAP = re.compile(r"^\s*(?P<col>[^=]+?)\s*=\s*(?P<signal>[^\s\[]+)\s*(?:\[(?P<unit>[^\]]*)\])?\s*$")
_FORM = "COLUMN=SIGNAL [UNIT], e.g. 'position_mm=cylinder.x [mm]' or 'time_ms=t [ms]'"


@dataclass(frozen=True)
class ColumnMap:
    """One ``--map``: a CSV column, the signal it measures and ``si = factor x + offset``."""

    column: str
    signal: str
    unit: str
    factor: float
    offset: float
    text: str


def parse_map(text: str, signal_units: Mapping[str, str], p_ambient: float) -> ColumnMap:
    """Read one ``--map`` against the signals a run records (name -> SI unit)."""
    from pneumo.units import UnitError, parse_quantity

    match = _MAP.match(text)
    if match is None:
        raise InputError("--map", text, _FORM)
    column, signal, unit = match["col"], match["signal"], (match["unit"] or "").strip()
    if signal == "t":
        dimension = "time"
    elif signal not in signal_units:
        close = [n for n in signal_units if n.split(".")[-1] == signal.split(".")[-1]][:6]
        hint = f" ({', '.join(close)}, ...)" if close else ""
        raise InputError("--map", text, f"a signal a run records{hint}: 'pneumo signals FILE' "
                         "lists them, or 't' for the time column")
    else:
        dimension = DIMENSION_OF_UNIT.get(signal_units[signal], "")
    if not dimension:
        if unit:
            raise InputError("--map", text, f"no unit: {signal} is dimensionless")
        return ColumnMap(column, signal, "", 1.0, 0.0, text)
    if not unit:
        raise InputError("--map", text, f"a unit in brackets: {signal} is {dimension}, e.g. "
                         f"'{column}={signal} [{_example(dimension)}]'")
    try:
        zero = parse_quantity(f"0 {unit}", dimension, p_ambient=p_ambient)
        one = parse_quantity(f"1 {unit}", dimension, p_ambient=p_ambient)
    except UnitError as exc:
        raise InputError("--map", text, f"a unit of {dimension} ({exc})") from None
    return ColumnMap(column, signal, unit, one - zero, zero, text)


def _example(dimension: str) -> str:
    return {"length": "mm", "time": "ms", "pressure": "bar gauge", "velocity": "m/s",
            "temperature": "degC", "force": "N"}.get(dimension, "SI unit")


@dataclass
class Log:
    """One log in SI: the time column and, per mapped signal, its samples without gaps."""

    path: Path
    sha256: str
    t: np.ndarray
    #: signal -> (times [s], values [SI]) with the gaps dropped
    signals: dict[str, tuple[np.ndarray, np.ndarray]]
    warnings: list[str] = field(default_factory=list)

    def cut(self, t_end: float) -> None:
        """Keep the samples at or before ``t_end`` [s] (a log longer than the run)."""
        if self.t.size and self.t[-1] > t_end:
            self.warnings.append(f"{self.path.name}: the log runs to {self.t[-1]:g} s, the "
                                 f"run to {t_end:g} s: the samples after it are not fitted")
        for name, (t, y) in list(self.signals.items()):
            keep = t <= t_end
            self.signals[name] = (t[keep], y[keep])


def _separator(header: str) -> str:
    if ";" in header and "," not in header:
        return ";"
    if "\t" in header and "," not in header:
        return "\t"
    return ","


def read_log(path: str | Path, maps: Sequence[ColumnMap]) -> Log:
    """Read a CSV log with its ``--map`` columns, in SI (see the module)."""
    path = Path(path)
    option = "--experiment"
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(option, str(path), f"a readable CSV file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(option, str(path), "a CSV file in UTF-8 text") from None
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise InputError(option, str(path), "a CSV file with a header row")
    sep = _separator(lines[0])
    rows = list(csv.reader(lines, delimiter=sep))
    header = [h.strip() for h in rows[0]]
    times = [m for m in maps if m.signal == "t"]
    if len(times) != 1:
        raise InputError("--map", None, f"exactly one column mapped to 't' (the time) for "
                         f"{path.name}, e.g. --map 'time_ms=t [ms]'")
    index = {}
    for m in maps:
        if m.column not in header:
            raise InputError("--map", m.text, f"a column of {path.name}: "
                             + ", ".join(h for h in header if h))
        index[m.signal] = header.index(m.column)
    data = {m.signal: np.full(len(rows) - 1, math.nan) for m in maps}
    for k, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            hint = (" (a decimal comma? write 1.5, not 1,5, or separate the fields by ';')"
                    if sep == "," and len(row) > len(header) else "")
            raise InputError(option, str(path), f"row {k} with {len(row)} fields like the "
                             f"header's {len(header)}{hint}")
        for m in maps:
            cell = row[index[m.signal]].strip()
            if not cell or cell.lower() in ("nan", "na", "n/a", "-"):
                continue
            try:
                value = float(cell)
            except ValueError:
                hint = (" (a decimal comma: write 1.5, not 1,5)"
                        if re.fullmatch(r"[+-]?\d+,\d+", cell) else "")
                raise InputError(option, str(path), f"a number in row {k}, column "
                                 f"'{m.column}', not {cell!r}{hint}") from None
            data[m.signal][k - 2] = m.factor * value + m.offset
    t_all = data.pop("t")
    warnings: list[str] = []
    present = np.isfinite(t_all)
    if not present.any():
        raise InputError(option, str(path), f"times in column '{times[0].column}'")
    backwards = np.flatnonzero(np.diff(t_all[present]) < 0)
    if backwards.size:
        at = int(np.flatnonzero(present)[backwards[0] + 1]) + 2
        raise InputError(option, str(path), f"times that never run backwards (row {at} "
                         "is earlier than the one before it)")
    rows_kept = present.copy()
    dup = np.zeros(t_all.size, dtype=bool)
    idx = np.flatnonzero(present)
    dup[idx[1:]] = np.diff(t_all[idx]) == 0
    if dup.any():
        warnings.append(f"{path.name}: {int(dup.sum())} repeated time stamps: the first "
                        "row of each is kept")
        rows_kept &= ~dup
    signals = {}
    for name, y in data.items():
        ok = rows_kept & np.isfinite(y)
        gaps = int((rows_kept & ~np.isfinite(y)).sum())
        if gaps:
            warnings.append(f"{path.name}: {gaps} gaps in {name} (empty or nan): dropped")
        if ok.sum() < 2:
            raise InputError(option, str(path), f"at least two values of {name} (column "
                             f"'{next(m.column for m in maps if m.signal == name)}')")
        signals[name] = (t_all[ok], y[ok])
    if not signals:
        raise InputError("--map", None, f"a measured signal for {path.name} besides the time")
    return Log(path, hashlib.sha256(raw).hexdigest(), t_all[rows_kept], signals, warnings)


def noise_of(y: np.ndarray) -> float:
    """The noise of a sampled signal from its second differences: a robust estimate
    (the median absolute deviation) of ``y[i+1] - 2 y[i] + y[i-1]``, whose standard
    deviation is ``sqrt(6) sigma`` for white noise of ``sigma`` on a smooth signal.

    >>> rng = np.random.default_rng(1)
    >>> t = np.linspace(0.0, 1.0, 2001)
    >>> round(noise_of(np.sin(3 * t) + rng.normal(0.0, 0.01, t.size)), 3)
    0.01
    """
    if y.size < 5:
        return 0.0
    d2 = y[2:] - 2.0 * y[1:-1] + y[:-2]
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0)
