"""A simulation result: every signal named, with its unit; metrics, tables and plots from it.

A result knows signals, events and which signals play which role (the
cylinder's position, its chamber pressures, ...); it knows nothing of the model
that produced them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class Signal:
    """One recorded quantity over time."""

    name: str
    unit: str
    values: np.ndarray
    description: str = ""


@dataclass(frozen=True)
class Event:
    """A hybrid event: break-away, stop of the motion, or an end stop reached."""

    t: float
    actuator: str
    kind: str
    mode_before: int
    mode_after: int
    energy_lost: float


@dataclass(frozen=True)
class Command:
    """A valve command: at ``t`` [s] ``valve`` was told to go to ``position``."""

    t: float
    valve: str
    position: str


@dataclass
class Result:
    """Signals over time from one run.

    Attributes
    ----------
    t : ndarray
        Time of every record [s]; an event appears twice (before and after).
    signals : dict
        Every signal by name.
    events : list of Event
        The hybrid events in time order.
    roles : dict
        Which signal plays which role for the metrics (``x``, ``v``, ``pA``, ...).
    info : dict
        Scenario name, solver, integration statistics.
    commands : list of Command
        Every valve command in time order (the initial positions at the start).
    """

    t: np.ndarray
    signals: dict[str, Signal]
    events: list[Event] = field(default_factory=list)
    roles: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    commands: list[Command] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self.signals[name].values
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.signals)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    @property
    def names(self) -> list[str]:
        """Names of all signals (time excluded)."""
        return list(self.signals)

    def unit(self, name: str) -> str:
        """Unit of a signal, e.g. ``'Pa'``."""
        return "s" if name == "t" else self.signals[name].unit

    def role(self, role: str) -> np.ndarray | None:
        """The signal playing ``role`` (``x``, ``v``, ``pA``, ...), or None."""
        name = self.roles.get(role)
        return None if name is None else self.signals[name].values

    def metrics(self) -> dict[str, float | None]:
        """The figures of ``--metrics-json`` (SI units; None where one does not apply)."""
        from pneumo.results.metrics import compute_metrics

        return compute_metrics(self)

    def to_pandas(self) -> pd.DataFrame:
        """A DataFrame indexed by time [s], one column per signal; units in ``df.attrs``."""
        import pandas as pd

        df = pd.DataFrame({name: s.values for name, s in self.signals.items()},
                          index=pd.Index(self.t, name="t"))
        df.attrs["units"] = {name: s.unit for name, s in self.signals.items()}
        return df

    def columns(self) -> Mapping[str, np.ndarray]:
        """Header (``name [unit]``) to values, time first: the CSV layout."""
        out = {"t [s]": self.t}
        out.update({f"{n} [{s.unit}]": s.values for n, s in self.signals.items()})
        return out

    def plot(self, title: str | None = None) -> Figure:
        """Chamber pressures [bar abs] and piston position [mm] over time; returns the figure."""
        from pneumo.results.plotting import plot_result

        return plot_result(self, title)
