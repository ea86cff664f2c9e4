"""Keeping a study's rows: a journal written as rows finish, and the final table written atomically.

The journal is a text file beside the output (``OUT.journal``): a first line
naming the study (a fingerprint of the scenario, the design and the metrics),
then one JSON object per finished row, flushed to disk as each chunk arrives.
An interrupted sweep (Ctrl-C, a killed process, a lost cluster worker) keeps
every row whose line was written; a line cut short by the interruption is
dropped when the journal is read again.  ``resume`` reads the journal back and
runs only the designs it lacks.  When every row is in, the table (Parquet or
CSV, from the output's suffix) is written atomically and the journal removed.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any

from pneumo.errors import InputError
from pneumo.io.output import write_atomic
from pneumo.io.paths import TEMPORARY_EXTRA, check_output
from pneumo.studies.runner import INDEX

FORMATS = ("parquet", "csv")
#: the suffix of a sweep's journal, added to the output's name
JOURNAL = ".journal"
_MAGIC = "pneumo-sweep-journal"


def table_format(path: str | Path, option: str = "-o") -> str:
    """``parquet`` or ``csv`` from the suffix of ``path``."""
    suffix = Path(path).suffix.lstrip(".").lower()
    if suffix not in FORMATS:
        raise InputError(option, str(path), "a file name ending in .parquet or .csv")
    if suffix == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise InputError(option, str(path), "pyarrow to write Parquet: pip install pyarrow, "
                             "or name a .csv file") from None
    return suffix


def check_writable(path: str | Path, option: str = "-o", journal: bool = False) -> None:
    """An InputError unless a file can be written at ``path`` (see :mod:`pneumo.io.paths`);
    with ``journal``, its journal (:func:`journal_path`) beside it too."""
    extra = TEMPORARY_EXTRA + (len(JOURNAL) if journal else 0)
    check_output(option, str(path), stdout=False, extra=extra)


def fingerprint(parts: object) -> str:
    """A short hash naming a study: same scenario, design and metrics, same fingerprint."""
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def journal_path(out: str | Path) -> Path:
    """The journal beside the output ``out``."""
    p = Path(out)
    return p.with_name(p.name + JOURNAL)


class Journal:
    """Finished rows of one study, appended line by line.

    Parameters
    ----------
    path : Path
        The journal file.
    study_id : str
        The study's :func:`fingerprint`.
    """

    def __init__(self, path: Path, study_id: str):
        self.path = path
        self.study_id = study_id
        self._fh: IO[str] | None = None

    def read(self) -> dict[int, dict[str, Any]]:
        """Rows already journaled, by design index; an error if the journal is another study's."""
        rows: dict[int, dict[str, Any]] = {}
        try:
            with open(self.path, encoding="utf-8") as fh:
                lines = fh.read().split("\n")
        except UnicodeDecodeError:
            raise InputError("--resume", str(self.path), "a journal written by pneumo sweep "
                             "(UTF-8 text); this file is not: remove it or run without "
                             "--resume") from None
        except OSError as exc:
            raise InputError("--resume", str(self.path), f"a readable journal ({exc.strerror})"
                             ) from None
        try:
            head = json.loads(lines[0])
        except json.JSONDecodeError:
            head = {}
        if not isinstance(head, dict) or head.get(_MAGIC) != self.study_id:
            raise InputError("--resume", str(self.path), "a journal of this same sweep (scenario, "
                             "--set, --vary, design and seed); this one is of another sweep: "
                             "remove it or run without --resume")
        for line in lines[1:]:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # the line being written when the sweep was stopped
            if isinstance(row, dict) and isinstance(row.get(INDEX), int):
                rows[row[INDEX]] = row
        return rows

    def open(self, resume: bool) -> dict[int, dict[str, Any]]:
        """Start the journal (or continue it when ``resume``); return the rows it holds."""
        rows: dict[int, dict[str, Any]] = {}
        if resume and self.path.exists():
            rows = self.read()
            # rewrite it whole, dropping any cut-short last line, then append
            self._rewrite(rows.values())
        else:
            self._rewrite(())
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - kept open to append
        return rows

    def _rewrite(self, rows: Iterable[Mapping[str, Any]]) -> None:
        buf = io.StringIO()
        buf.write(json.dumps({_MAGIC: self.study_id}) + "\n")
        for row in rows:
            buf.write(json.dumps(row) + "\n")
        data = buf.getvalue().encode()
        write_atomic(self.path, lambda fh: fh.write(data))

    def append(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Write ``rows`` and push them to disk."""
        assert self._fh is not None, "open() the journal first"
        self._fh.write("".join(json.dumps(row) + "\n" for row in rows))
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Close the file (the journal stays)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def remove(self) -> None:
        """Close and delete the journal (the table holds every row now)."""
        self.close()
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()


#: a CSV header with its unit: ``t_extend [s]``
_HEADER = re.compile(r"(?P<name>.+) \[(?P<unit>[^\]]+)\]")


def write_table(df: Any, path: str | Path, attrs: Mapping[str, Any] | None = None) -> None:
    """Write the DataFrame ``df`` as Parquet or CSV (from the suffix), atomically.

    ``attrs`` (units and such) go into the Parquet file's metadata under
    ``pneumo``.
    """
    kind = table_format(path)
    if kind == "csv":
        # units in the headers, as in a run's CSV: "t_extend [s]"
        units = (attrs or {}).get("units", {})
        named = df.rename(columns={c: f"{c} [{units[c]}]" for c in df.columns if c in units})
        data = named.to_csv(index=False).encode()
        write_atomic(path, lambda fh: fh.write(data))
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if attrs:
        meta = dict(table.schema.metadata or {})
        meta[b"pneumo"] = json.dumps(attrs).encode()
        table = table.replace_schema_metadata(meta)
    write_atomic(path, lambda fh: pq.write_table(table, fh))


def read_table(path: str | Path) -> Any:
    """Read a table written by :func:`write_table` back into a DataFrame (attrs restored)."""
    import pandas as pd

    if Path(path).suffix.lower() == ".csv":
        df = pd.read_csv(path, keep_default_na=False, na_values=[""])
        units = {}
        for header in df.columns:
            match = _HEADER.fullmatch(str(header))
            if match is not None:
                units[match["name"]] = match["unit"]
        df = df.rename(columns={h: m["name"] for h in df.columns
                                if (m := _HEADER.fullmatch(str(h))) is not None})
        if units:
            df.attrs["units"] = units
        return df
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    df = table.to_pandas()
    meta = (table.schema.metadata or {}).get(b"pneumo")
    if meta:
        df.attrs.update(json.loads(meta))
    return df
